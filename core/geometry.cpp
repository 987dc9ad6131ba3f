// Procedural geometry and mesh utilities (see geometry.h). Winding: counter-clockwise seen
// from outside, so cross(b - a, c - a) points outward. All arithmetic in double.
#include "geometry.h"

#include <glm/gtc/matrix_transform.hpp>

#include <algorithm>
#include <cmath>
#include <map>
#include <unordered_map>

namespace tegel {

namespace {

bool finite3(const Vec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

Vec3 safeNormalize(const Vec3& v) {
  const double len = glm::length(v);
  if (!(len > 0) || !std::isfinite(len)) return Vec3(0);
  return v / len;
}

// 32-bit integer hash (Chris Wellons' "lowbias32", https://nullprogram.com/blog/2018/07/31/):
// platform-independent, so the terrain is bit-identical everywhere for a given seed.
uint32_t hash32(uint32_t x) {
  x ^= x >> 16;
  x *= 0x7feb352dU;
  x ^= x >> 15;
  x *= 0x846ca68bU;
  x ^= x >> 16;
  return x;
}

// Lattice value in [-1, 1] for integer point (ix, iz) of octave `oct`.
double latticeValue(int64_t ix, int64_t iz, uint32_t seed, int oct) {
  uint32_t h = hash32(seed ^ hash32(uint32_t(oct) * 0x9e3779b9U));
  h = hash32(h ^ uint32_t(ix));
  h = hash32(h ^ uint32_t(iz) * 0x85ebca6bU);
  return double(h) / 2147483647.5 - 1.0;
}

// Smoothly interpolated value noise (quintic fade, Perlin 2002 "Improving noise").
double valueNoise(double x, double z, uint32_t seed, int oct) {
  const double fx = std::floor(x), fz = std::floor(z);
  const int64_t ix = int64_t(fx), iz = int64_t(fz);
  const double tx = x - fx, tz = z - fz;
  auto fade = [](double t) { return t * t * t * (t * (t * 6 - 15) + 10); };
  const double u = fade(tx), v = fade(tz);
  const double a = latticeValue(ix, iz, seed, oct), b = latticeValue(ix + 1, iz, seed, oct);
  const double c = latticeValue(ix, iz + 1, seed, oct), d = latticeValue(ix + 1, iz + 1, seed, oct);
  return (a + (b - a) * u) * (1 - v) + (c + (d - c) * u) * v;
}

}  // namespace

Mesh makeIcosphere(int subdivisions) {
  // Regular icosahedron from three orthogonal golden rectangles.
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  Mesh m;
  m.name = "icosphere";
  m.convex = true;
  m.positions = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0}, {0, -1, t}, {0, 1, t},
                 {0, -1, -t}, {0, 1, -t}, {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  for (Vec3& p : m.positions) p = glm::normalize(p);
  m.indices = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
               {11, 10, 2}, {10, 7, 6}, {7, 1, 8},  {3, 9, 4},  {3, 4, 2},   {3, 2, 6}, {3, 6, 8},
               {3, 8, 9},  {4, 9, 5},  {2, 4, 11}, {6, 2, 10}, {8, 6, 7},   {9, 8, 1}};
  for (int level = 0; level < subdivisions; ++level) {
    // One shared midpoint per edge, keyed by the ordered vertex pair: keeps it watertight.
    std::unordered_map<uint64_t, uint32_t> mid;
    mid.reserve(m.indices.size() * 2);
    auto midpoint = [&](uint32_t a, uint32_t b) {
      const uint64_t key = a < b ? (uint64_t(a) << 32 | b) : (uint64_t(b) << 32 | a);
      auto [it, inserted] = mid.try_emplace(key, uint32_t(m.positions.size()));
      if (inserted) m.positions.push_back(glm::normalize(m.positions[a] + m.positions[b]));
      return it->second;
    };
    std::vector<std::array<uint32_t, 3>> next;
    next.reserve(m.indices.size() * 4);
    for (const auto& tri : m.indices) {
      const uint32_t ab = midpoint(tri[0], tri[1]), bc = midpoint(tri[1], tri[2]),
                     ca = midpoint(tri[2], tri[0]);
      next.push_back({tri[0], ab, ca});
      next.push_back({tri[1], bc, ab});
      next.push_back({tri[2], ca, bc});
      next.push_back({ab, bc, ca});
    }
    m.indices = std::move(next);
  }
  m.normals = m.positions;  // unit sphere: the exact normal is the position
  return m;
}

Mesh makeBox(const Vec3& lo, const Vec3& hi) {
  Mesh m;
  m.name = "box";
  m.convex = true;
  // Vertex i has x from bit 0, y from bit 1, z from bit 2 (0 = lo, 1 = hi).
  for (uint32_t i = 0; i < 8; ++i) {
    m.positions.push_back({(i & 1) ? hi.x : lo.x, (i & 2) ? hi.y : lo.y, (i & 4) ? hi.z : lo.z});
    // Equal-weight average of the three face normals meeting at the corner.
    m.normals.push_back(glm::normalize(Vec3((i & 1) ? 1 : -1, (i & 2) ? 1 : -1, (i & 4) ? 1 : -1)));
  }
  m.indices = {
      {0, 4, 6}, {0, 6, 2},  // -x
      {1, 3, 7}, {1, 7, 5},  // +x
      {0, 1, 5}, {0, 5, 4},  // -y
      {2, 6, 7}, {2, 7, 3},  // +y
      {0, 2, 3}, {0, 3, 1},  // -z
      {4, 5, 7}, {4, 7, 6},  // +z
  };
  return m;
}

Mesh makeQuad(const std::array<Vec3, 4>& corners) {
  Mesh m;
  m.name = "quad";
  m.positions.assign(corners.begin(), corners.end());
  m.indices = {{0, 1, 2}, {0, 2, 3}};
  computeVertexNormals(m);
  // A planar quad cannot shadow itself; a folded (non-planar) one can, on its concave side.
  // Planar: corner 3 lies within a relative 1e-9 of the plane through corners 0, 1, 2
  // (far above double rounding, far below any fold one could see).
  const Vec3 n = safeNormalize(glm::cross(corners[1] - corners[0], corners[2] - corners[0]));
  double size = 0;
  for (const Vec3& c : corners) size = std::max(size, glm::length(c - corners[0]));
  m.convex = std::abs(glm::dot(n, corners[3] - corners[0])) <= 1e-9 * size;
  return m;
}

Mesh makeTerrain(int size, double extent, double height, uint32_t seed) {
  // Fractal Brownian motion of value noise: octave k has frequency 2^k and amplitude 2^-k
  // (the spectrum diamond-square midpoint displacement approximates), normalised so the
  // heights span about [0, height]. The base frequency puts ~4 hills across the grid.
  Mesh m;
  m.name = "terrain";
  const int n = size + 1;
  // Octave k has 4 * 2^k noise cells across the grid; stop before a noise cell is smaller
  // than 2 grid cells (finer octaves would only alias).
  const int octaves = std::max(1, int(std::floor(std::log2(size / 8.0))) + 1);
  double ampSum = 0;
  for (int k = 0; k < octaves; ++k) ampSum += std::ldexp(1.0, -k);
  m.positions.resize(size_t(n) * n);
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      const double u = double(i) / size, v = double(j) / size;  // 0..1 across the grid
      double h = 0;
      for (int k = 0; k < octaves; ++k) {
        const double f = 4.0 * std::ldexp(1.0, k);
        h += std::ldexp(1.0, -k) * valueNoise(u * f, v * f, seed, k);
      }
      h = 0.5 * (h / ampSum + 1.0);  // [-1, 1] -> [0, 1]
      m.positions[size_t(j) * n + i] = {-extent + 2 * extent * u, height * h, -extent + 2 * extent * v};
    }
  }
  m.indices.reserve(size_t(size) * size * 2);
  for (int j = 0; j < size; ++j) {
    for (int i = 0; i < size; ++i) {
      const uint32_t v00 = uint32_t(j * n + i), v10 = v00 + 1, v01 = v00 + uint32_t(n), v11 = v01 + 1;
      // counter-clockwise seen from +y
      m.indices.push_back({v00, v01, v10});
      m.indices.push_back({v10, v01, v11});
    }
  }
  computeVertexNormals(m);
  return m;
}

Mesh tessellateSphere(const Sphere& s, int level) {
  Mesh m = makeIcosphere(level);
  m.name = s.name.empty() ? "sphere" : s.name;
  m.material = s.material;
  for (Vec3& p : m.positions) p = s.center + s.radius * p;
  m.closed = isClosedOutward(m);
  return m;
}

bool isClosedOutward(const Mesh& m) {
  if (m.indices.size() < 4) return false;
  // weld by exact position
  std::map<std::array<double, 3>, uint32_t> ids;
  std::vector<uint32_t> weld(m.positions.size());
  for (size_t i = 0; i < m.positions.size(); ++i) {
    const Vec3& p = m.positions[i];
    weld[i] = ids.try_emplace({p.x, p.y, p.z}, uint32_t(ids.size())).first->second;
  }
  std::vector<uint64_t> edges;
  edges.reserve(3 * m.indices.size());
  // signed volume about a vertex of the mesh, not the world origin: a small mesh far from the
  // origin would lose the sign to cancellation (a 5e-4 tetrahedron at 5e6 did)
  const Vec3 o = m.positions[m.indices[0][0]];
  double volume = 0;
  for (const auto& t : m.indices) {
    const uint32_t a = weld[t[0]], b = weld[t[1]], c = weld[t[2]];
    if (a == b || b == c || c == a) return false;
    edges.push_back(uint64_t(a) << 32 | b);
    edges.push_back(uint64_t(b) << 32 | c);
    edges.push_back(uint64_t(c) << 32 | a);
    volume += glm::dot(m.positions[t[0]] - o, glm::cross(m.positions[t[1]] - o, m.positions[t[2]] - o));
  }
  std::sort(edges.begin(), edges.end());
  for (size_t i = 0; i < edges.size(); ++i) {
    if (i + 1 < edges.size() && edges[i + 1] == edges[i]) return false;  // a directed edge twice
    const uint64_t rev = (edges[i] & 0xffffffffull) << 32 | (edges[i] >> 32);
    if (!std::binary_search(edges.begin(), edges.end(), rev)) return false;  // a border edge
  }
  return volume > 0;
}

void computeVertexNormals(Mesh& m) {
  // The unnormalised cross product has length 2 * area, so summing it weights by area.
  std::vector<Vec3> acc(m.positions.size(), Vec3(0));
  for (const auto& t : m.indices) {
    const Vec3& a = m.positions[t[0]];
    const Vec3 c = glm::cross(m.positions[t[1]] - a, m.positions[t[2]] - a);
    if (!finite3(c)) continue;
    for (uint32_t k : t) acc[k] += c;
  }
  for (Vec3& n : acc) n = safeNormalize(n);
  m.normals = std::move(acc);
}

std::pair<size_t, size_t> dropBadTriangles(Mesh& m) {
  size_t degenerate = 0, invalid = 0, out = 0;
  for (size_t i = 0; i < m.indices.size(); ++i) {
    const auto& t = m.indices[i];
    const Vec3 &a = m.positions[t[0]], &b = m.positions[t[1]], &c = m.positions[t[2]];
    if (!finite3(a) || !finite3(b) || !finite3(c)) {
      ++invalid;
      continue;
    }
    const Vec3 cr = glm::cross(b - a, c - a);
    // Zero area in double: the cross product vanishes (collinear or repeated vertices).
    // A non-finite cross product (overflow of huge coordinates) also counts as invalid.
    if (!finite3(cr)) {
      ++invalid;
      continue;
    }
    if (cr.x == 0 && cr.y == 0 && cr.z == 0) {
      ++degenerate;
      continue;
    }
    m.indices[out++] = t;
  }
  m.indices.resize(out);
  if (invalid > 0) {
    // Remove the vertices no triangle uses, so that no non-finite position is left for
    // consumers that look at all positions (bounds, BVH builds).
    std::vector<uint32_t> remap(m.positions.size(), UINT32_MAX);
    std::vector<Vec3> positions, normals;
    for (auto& t : m.indices) {
      for (uint32_t& k : t) {
        if (remap[k] == UINT32_MAX) {
          remap[k] = uint32_t(positions.size());
          positions.push_back(m.positions[k]);
          if (k < m.normals.size()) normals.push_back(m.normals[k]);
        }
        k = remap[k];
      }
    }
    m.positions = std::move(positions);
    if (!m.normals.empty()) m.normals = std::move(normals);
  }
  return {degenerate, invalid};
}

Mat4 makeTransform(const Vec3& translate, const Vec3& rotateDeg, const Vec3& scale) {
  // Column vectors: p' = T * Rz * Ry * Rx * S * p, so S applies first.
  Mat4 xf = glm::translate(Mat4(1.0), translate);
  xf = glm::rotate(xf, glm::radians(rotateDeg.z), Vec3(0, 0, 1));
  xf = glm::rotate(xf, glm::radians(rotateDeg.y), Vec3(0, 1, 0));
  xf = glm::rotate(xf, glm::radians(rotateDeg.x), Vec3(1, 0, 0));
  return glm::scale(xf, scale);
}

void transformMesh(Mesh& m, const Mat4& xf) {
  const glm::dmat3 linear(xf);
  const glm::dmat3 normalXf = glm::transpose(glm::inverse(linear));  // inverse transpose
  for (Vec3& p : m.positions) p = Vec3(xf * glm::dvec4(p, 1.0));
  for (Vec3& n : m.normals) n = safeNormalize(normalXf * n);
  // A mirroring transform turns counter-clockwise into clockwise: restore the winding.
  if (glm::determinant(linear) < 0)
    for (auto& t : m.indices) std::swap(t[1], t[2]);
}

}  // namespace tegel

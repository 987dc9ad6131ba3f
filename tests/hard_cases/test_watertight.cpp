// H1 (docs/hard-cases.md): watertight ray/triangle intersection.
// Rays from inside closed meshes (a 200x200-segment sphere of radius 2, armadillo, dragon),
// also placed at Embree's offset (148376, 1234, -223423) in float, must all hit; rays aimed
// exactly at shared vertices, edge points lerp(v0, v1, k/16) and the teapot's 438
// position-shared seams must hit no later than the aimed-at point; the dragon rendered by
// the ray backend shows no background inside the rasterizer's (eroded) silhouette.
// Method under test: Woop, Benthin & Wald 2013 (raytrace/intersect.h) in the BVH8 single-ray
// and packet traversals, every SIMD target, 1 and 2 threads.
#include "hard_case_util.h"
#include "raytrace/reference_tracer.h"

#include <map>

namespace tegel {
namespace {

const Vec3 kEmbreeOffset(148376, 1234, -223423);

// UV sphere with `seg` x `seg` segments, shared vertices (one per pole, seam shared).
Mesh uvSphere(double radius, int seg) {
  Mesh m;
  m.positions.push_back(Vec3(0, radius, 0));
  for (int i = 1; i < seg; ++i) {
    const double th = M_PI * i / seg;
    for (int j = 0; j < seg; ++j) {
      const double ph = 2 * M_PI * j / seg;
      m.positions.push_back(radius * Vec3(std::sin(th) * std::cos(ph), std::cos(th), std::sin(th) * std::sin(ph)));
    }
  }
  m.positions.push_back(Vec3(0, -radius, 0));
  const uint32_t south = uint32_t(m.positions.size() - 1);
  auto at = [&](int ring, int j) { return uint32_t(1 + (ring - 1) * seg + (j % seg)); };
  for (int j = 0; j < seg; ++j) m.indices.push_back({0, at(1, j + 1), at(1, j)});
  for (int i = 1; i < seg - 1; ++i)
    for (int j = 0; j < seg; ++j) {
      m.indices.push_back({at(i, j), at(i, j + 1), at(i + 1, j + 1)});
      m.indices.push_back({at(i, j), at(i + 1, j + 1), at(i + 1, j)});
    }
  for (int j = 0; j < seg; ++j) m.indices.push_back({south, at(seg - 1, j), at(seg - 1, j + 1)});
  return m;
}

// Double-precision crossing parity along a ray (odd: inside a closed mesh).
int crossings(const BvhInput& in, const Vec3& o, const Vec3& d) {
  const ref::RefRay r = ref::RefRay::make(o, glm::normalize(d));
  int n = 0;
  for (size_t i = 0; i < in.triangles(); ++i) {
    const float* v = &in.triVerts[9 * i];
    ref::TriangleHit h;
    n += ref::intersectTriangle(r, Vec3(v[0], v[1], v[2]), Vec3(v[3], v[4], v[5]), Vec3(v[6], v[7], v[8]),
                                1e300, h) ? 1 : 0;
  }
  return n;
}

// Points just inside a closed, outward-wound mesh: triangle centroids moved inward by 1% of
// the triangle's size, kept when three double-precision parity rays agree they are inside.
std::vector<Vec3> insidePoints(const BvhInput& in, size_t count, uint32_t seed) {
  std::mt19937 rng(seed);
  std::vector<Vec3> out;
  std::uniform_int_distribution<size_t> pick(0, in.triangles() - 1);
  int tries = 0;
  while (out.size() < count && tries++ < 50 * int(count)) {
    const float* v = &in.triVerts[9 * pick(rng)];
    const Vec3 a(v[0], v[1], v[2]), b(v[3], v[4], v[5]), c(v[6], v[7], v[8]);
    const Vec3 n = glm::cross(b - a, c - a);
    const double len = glm::length(n);
    if (len == 0) continue;
    // inward by 1% of the triangle's size, at least 8 float spacings; then rounded to float
    // (the rays start at the float point), and kept only if the float point is inside
    const Vec3 c0 = (a + b + c) / 3.0;
    const double ulp = std::nextafter(float(glm::length(c0)) + 1.0f, INFINITY) - (float(glm::length(c0)) + 1.0f);
    const Vec3 q = c0 - (n / len) * std::max(0.01 * std::sqrt(0.5 * len), 8 * ulp);
    const Vec3 p(float(q.x), float(q.y), float(q.z));
    bool inside = true;
    for (int k = 0; k < 3 && inside; ++k) {
      float d[3];
      hc::randomUnit(rng, d);
      inside = crossings(in, p, Vec3(d[0], d[1], d[2])) % 2 == 1;
    }
    if (inside) out.push_back(p);
  }
  EXPECT_EQ(out.size(), count);
  return out;
}

// Rays from the given origins (or the unit cube around `cubeCentre`) in random directions.
std::vector<Ray1> raysFrom(const std::vector<Vec3>& origins, size_t n, uint32_t seed) {
  std::mt19937 rng(seed);
  std::vector<Ray1> rays(n);
  for (size_t i = 0; i < n; ++i) {
    const Vec3& o = origins[i % origins.size()];
    for (int a = 0; a < 3; ++a) rays[i].o[a] = float(o[a]);
    hc::randomUnit(rng, rays[i].d);
  }
  return rays;
}

struct Outcome {
  size_t misses = 0, packetMismatch = 0;
};

Outcome traceAll(const Bvh8& bvh, const std::vector<Ray1>& rays, int threads) {
  std::vector<Hit1> hits;
  Outcome o;
  hc::traceBoth(bvh, rays, hits, o.packetMismatch, threads);
  for (const Hit1& h : hits) o.misses += h.prim == kNoHit ? 1 : 0;
  return o;
}

void runClosed(const char* what, const BvhInput& in, const std::vector<Ray1>& rays) {
  Bvh8 bvh;
  bvh.build(in, 16, 2);
  hc::forEachConfig([&](const hc::Config& c) {
    const Outcome o = traceAll(bvh, rays, c.threads);
    EXPECT_EQ(o.misses, 0u) << what << ": " << o.misses << " misses of " << rays.size();
    EXPECT_EQ(o.packetMismatch, 0u) << what;
    std::printf("[measured] H1 %s %s: %zu misses / %zu rays\n", what, c.str().c_str(), o.misses, rays.size());
  });
}

TEST(H1Watertight, SphereFromInsideAtOriginAndEmbreeOffset) {
  const Mesh sphere = uvSphere(2.0, 200);
  const size_t n = hc::scaled(50000, 1000000);
  for (const Vec3& centre : {Vec3(0), kEmbreeOffset}) {
    const BvhInput in = hc::bvhInput(sphere, centre);
    std::mt19937 rng(1);
    std::uniform_real_distribution<double> u(-0.5, 0.5);
    std::vector<Vec3> origins(4096);
    for (Vec3& o : origins) o = centre + Vec3(u(rng), u(rng), u(rng));
    runClosed(centre == Vec3(0) ? "sphere" : "sphere@embree-offset", in, raysFrom(origins, n, 2));
  }
}

TEST(H1Watertight, ArmadilloAndDragonFromInside) {
  const size_t n = hc::scaled(50000, 1000000);
  for (const char* name : {"armadillo.obj", "dragon.obj"}) {
    const Mesh m = hc::loadObj(name);
    ASSERT_GT(m.indices.size(), 40000u);
    for (const Vec3& off : {Vec3(0), kEmbreeOffset}) {
      const BvhInput in = hc::bvhInput(m, off);
      const std::vector<Vec3> origins = insidePoints(in, hc::scaled(24, 64), 3);
      runClosed((std::string(name) + (off == Vec3(0) ? "" : "@embree-offset")).c_str(), in,
                raysFrom(origins, n, 4));
    }
  }
}

// Rays aimed exactly at float vertices and at float edge points lerp(v0, v1, k/16) (the
// direction is target - origin, so the target sits at t = 1). Where the ray crosses the
// surface there (every triangle around the vertex, or both triangles of the edge, face the
// ray the same way: not a silhouette), the first hit must come at t <= 1 (+ rounding); a
// ray slipping through the vertex or edge reaches the far side (t > 1, on a triangle outside
// the vertex stars of the aimed-at vertex or edge ends) or misses. Vertices
// are matched by position, so unwelded seams count as shared.
struct Aimed {
  std::array<float, 3> p;
  uint32_t a, b;  // welded position ids of the edge ends (a == b: a vertex)
};

struct Adjacency {
  std::vector<uint32_t> corner;                 // welded position id per triangle corner
  std::vector<std::vector<uint32_t>> fan;       // position id -> triangles
  std::vector<Vec3> pos;                        // position id -> position
  explicit Adjacency(const BvhInput& in) {
    std::map<std::array<float, 3>, uint32_t> ids;
    for (size_t i = 0; i < in.triangles() * 3; ++i) {
      const float* v = &in.triVerts[3 * i];
      const auto [it, added] = ids.emplace(std::array<float, 3>{v[0], v[1], v[2]}, uint32_t(ids.size()));
      if (added) pos.push_back(Vec3(v[0], v[1], v[2]));
      corner.push_back(it->second);
    }
    fan.resize(ids.size());
    for (size_t i = 0; i < corner.size(); ++i) fan[corner[i]].push_back(uint32_t(i / 3));
  }
};

void runAimed(const char* what, const BvhInput& in, const std::vector<Vec3>& origins,
              const std::vector<Aimed>& targets) {
  Bvh8 bvh;
  bvh.build(in, 16, 2);
  const Adjacency adj(in);
  std::vector<Ray1> rays(targets.size());
  std::vector<uint8_t> crossing(targets.size(), 0);
  size_t grazing = 0;  // edge rays too close to tangent to one of the edge's triangles (below)
  for (size_t i = 0; i < rays.size(); ++i) {
    const Vec3& o = origins[i % origins.size()];
    for (int a = 0; a < 3; ++a) {
      rays[i].o[a] = float(o[a]);
      rays[i].d[a] = targets[i].p[a] - rays[i].o[a];
    }
    int pos = 0, neg = 0;
    // An edge point rounded to float lies up to half an ulp (delta) off the edge line, so the
    // ray passes the edge at that distance; where it runs at a grazing angle (cosine c) to
    // one of the edge's triangles, it crosses that triangle's plane up to delta / c away from
    // the target, possibly beyond the triangle: the ray legitimately crosses the surface
    // elsewhere or passes a silhouette (the long run's 4 "slipped" teapot-seam rays of
    // 952,127, at c = 6e-7..2e-6, delta ~ 1e-7: the double-precision test misses those
    // triangles as well). Such rays are not judged: delta / c must stay below 1e-3 of the
    // edge length (the targets are at least 1/16 of it from the edge's ends).
    double minCos = 1.0;
    for (uint32_t t : adj.fan[targets[i].a]) {
      const float* v = &in.triVerts[9 * size_t(t)];
      const uint32_t* c = &adj.corner[3 * size_t(t)];
      if (targets[i].a != targets[i].b && c[0] != targets[i].b && c[1] != targets[i].b && c[2] != targets[i].b)
        continue;
      const Vec3 v0(v[0], v[1], v[2]), v1(v[3], v[4], v[5]), v2(v[6], v[7], v[8]);
      const Vec3 dir(rays[i].d[0], rays[i].d[1], rays[i].d[2]), ng = glm::cross(v1 - v0, v2 - v0);
      const double s = glm::dot(ng, dir);
      minCos = std::min(minCos, std::fabs(s) / (glm::length(ng) * glm::length(dir)));
      if (s > 0) {
        ++pos;
      } else if (s < 0) {
        ++neg;
      } else {  // edge-on: not judged
        ++pos;
        ++neg;
      }
    }
    crossing[i] = (pos == 0) != (neg == 0) ? 1 : 0;
    if (targets[i].a != targets[i].b && crossing[i]) {
      const Vec3 pa = adj.pos[targets[i].a], pb = adj.pos[targets[i].b];
      const Vec3 p(targets[i].p[0], targets[i].p[1], targets[i].p[2]);
      const double len = glm::length(pb - pa), delta = glm::length(glm::cross(p - pa, pb - pa)) / len;
      if (delta > 1e-3 * len * minCos) {
        crossing[i] = 0;
        ++grazing;
      }
    }
  }
  size_t crossingRays = 0;
  for (uint8_t c : crossing) crossingRays += c;
  hc::forEachConfig([&](const hc::Config& c) {
    std::vector<Hit1> hits;
    size_t mism = 0;
    hc::traceBoth(bvh, rays, hits, mism, c.threads);
    size_t bad = 0;
    for (size_t i = 0; i < hits.size(); ++i) {
      // the aimed-at point itself is rounded to float (edge points), so a hit just beyond
      // t = 1 on a triangle of the vertex stars of the edge's ends is the expected crossing
      auto inStar = [&](uint32_t v) {
        for (uint32_t t : adj.fan[v]) if (t == hits[i].prim) return true;
        return false;
      };
      const bool b = crossing[i] && (hits[i].prim == kNoHit ||
                                     (hits[i].t > 1.0f + 1e-4f && !inStar(targets[i].a) && !inStar(targets[i].b)));
      if (b && bad < 5 && getenv("HC_DEBUG"))
        std::printf("slip %zu: p %.9g %.9g %.9g a %u b %u t %.9g prim %u fan %zu\n", i, targets[i].p[0], targets[i].p[1],
                    targets[i].p[2], targets[i].a, targets[i].b, hits[i].t, hits[i].prim, adj.fan[targets[i].a].size());
      if (b && bad < 5 && getenv("HC_DEBUG"))
        for (uint32_t t : adj.fan[targets[i].a]) {
          const float* v = &in.triVerts[9 * size_t(t)];
          const Vec3 o(rays[i].o[0], rays[i].o[1], rays[i].o[2]), d(rays[i].d[0], rays[i].d[1], rays[i].d[2]);
          ref::TriangleHit h;
          const bool dh = ref::intersectTriangle(ref::RefRay::make(o, glm::normalize(d)), Vec3(v[0], v[1], v[2]),
                                                 Vec3(v[3], v[4], v[5]), Vec3(v[6], v[7], v[8]), 1e300, h);
          const Vec3 v0(v[0], v[1], v[2]), v1(v[3], v[4], v[5]), v2(v[6], v[7], v[8]);
          std::printf("   tri %u area %.3g double hit %d t/|d| %.9g b %.3g %.3g %.3g\n", t,
                      glm::length(glm::cross(v1 - v0, v2 - v0)), dh, dh ? h.t / glm::length(d) : 0.0, h.b0, h.b1, h.b2);
          // plane crossing in double: cosine of incidence and unclamped barycentrics
          const Vec3 ng = glm::cross(v1 - v0, v2 - v0);
          const double tp = glm::dot(v0 - o, ng) / glm::dot(d, ng);
          const Vec3 x = o + tp * d;
          const double A = glm::dot(ng, ng);
          const double b1 = glm::dot(glm::cross(v2 - x, v0 - x), ng) / A, b2 = glm::dot(glm::cross(v0 - x, v1 - x), ng) / A;
          const uint32_t* cc = &adj.corner[3 * size_t(t)];
          std::printf("      corners %u %u %u cos %.3g plane t %.9g bary %.3g %.3g %.3g\n", cc[0], cc[1], cc[2],
                      glm::dot(d, ng) / glm::length(d) / std::sqrt(A), tp, 1 - b1 - b2, b1, b2);
        }
      bad += b ? 1 : 0;
    }
    EXPECT_EQ(bad, 0u) << what << ": " << bad << " of " << crossingRays << " slipped through";
    EXPECT_EQ(mism, 0u) << what;
    std::printf("[measured] H1 aimed %s %s: %zu slipped / %zu crossing rays (%zu silhouette and %zu grazing rays not "
                "judged)\n", what, c.str().c_str(), bad, crossingRays, rays.size() - crossingRays - grazing, grazing);
  });
  EXPECT_GT(crossingRays, rays.size() / 2);
}

std::vector<Aimed> vertexAndEdgeTargets(const BvhInput& in, size_t n, uint32_t seed, bool vertexOnly = false) {
  const Adjacency adj(in);
  std::mt19937 rng(seed);
  std::uniform_int_distribution<size_t> pick(0, in.triangles() - 1);
  std::vector<Aimed> out;
  while (out.size() < n) {
    const size_t t = pick(rng);
    const float* v = &in.triVerts[9 * t];
    const int e = int(rng() % 3), f = (e + 1) % 3;
    const float* a = v + 3 * e;
    const float* b = v + 3 * f;
    const int k = vertexOnly ? 16 * int(rng() % 2) : int(rng() % 17);  // 0, 16: vertices; 8: midpoint
    Aimed m;
    for (int c = 0; c < 3; ++c) m.p[c] = k == 0 ? a[c] : k == 16 ? b[c] : a[c] + (b[c] - a[c]) * (float(k) / 16.0f);
    m.a = adj.corner[3 * t + (k == 16 ? f : e)];
    m.b = adj.corner[3 * t + (k == 0 ? e : f)];
    out.push_back(m);
  }
  return out;
}

TEST(H1Watertight, RaysAimedAtSharedVerticesAndEdges) {
  const size_t n = hc::scaled(50000, 1000000);
  // at Embree's offset the float grid (1/64) is coarser than the sphere's polar triangles,
  // so rounded edge points land on other triangles: aim at the (exact) vertices there
  for (const Vec3& centre : {Vec3(0), kEmbreeOffset}) {
    const BvhInput in = hc::bvhInput(uvSphere(2.0, 200), centre);
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> u(-0.5, 0.5);
    std::vector<Vec3> origins(1024);
    for (Vec3& o : origins) o = centre + Vec3(u(rng), u(rng), u(rng));
    runAimed(centre == Vec3(0) ? "sphere" : "sphere@embree-offset (vertices)", in, origins,
             vertexAndEdgeTargets(in, n, 6, centre != Vec3(0)));
  }
  for (const char* name : {"armadillo.obj", "dragon.obj"}) {
    const BvhInput in = hc::bvhInput(hc::loadObj(name));
    runAimed(name, in, insidePoints(in, 24, 7), vertexAndEdgeTargets(in, n, 8));
  }
}

// The teapot's patches are not welded: 438 edges are shared by bit-identical positions but
// not by index. Rays from outside aimed at interior points lerp(a, b, j/16) of those seams must
// hit at t <= 1 (or on the seam's triangles).
TEST(H1Watertight, TeapotPositionSharedSeams) {
  const Mesh m = hc::loadObj("teapot.obj");
  std::map<std::array<double, 3>, uint32_t> weld;
  std::vector<uint32_t> canon(m.positions.size());
  for (size_t i = 0; i < m.positions.size(); ++i)
    canon[i] = weld.emplace(std::array<double, 3>{m.positions[i].x, m.positions[i].y, m.positions[i].z},
                            uint32_t(weld.size())).first->second;
  // welded edge -> the original (index) edges using it
  std::map<std::pair<uint32_t, uint32_t>, std::vector<std::pair<uint32_t, uint32_t>>> edges;
  for (const auto& t : m.indices)
    for (int e = 0; e < 3; ++e) {
      const uint32_t a = t[e], b = t[(e + 1) % 3];
      edges[std::minmax(canon[a], canon[b])].push_back(std::minmax(a, b));
    }
  std::vector<std::pair<uint32_t, uint32_t>> seams;
  for (const auto& [k, users] : edges)
    if (users.size() == 2 && users[0] != users[1]) seams.push_back(users[0]);
  ASSERT_EQ(seams.size(), 438u) << "teapot.obj seam count (PROVENANCE.md)";
  const BvhInput in = hc::bvhInput(m);
  std::vector<Aimed> targets;
  std::vector<Vec3> origins;
  const Adjacency adj(in);
  std::map<std::array<float, 3>, uint32_t> posId;
  for (size_t i = 0; i < adj.corner.size(); ++i) {
    const float* v = &in.triVerts[3 * i];
    posId[{v[0], v[1], v[2]}] = adj.corner[i];
  }
  std::mt19937 rng(9);
  const size_t perSeam = hc::scaled(64, 2304);  // 438 * 64 = 28,032 rays; long: ~10^6
  for (const auto& [a, b] : seams) {
    const Vec3f pa(m.positions[a]), pb(m.positions[b]);
    for (size_t k = 0; k < perSeam; ++k) {
      // interior points of the seam only: its end vertices may lie on the open rims
      const int j = 1 + int(k % 15);
      const Vec3f p = pa + (pb - pa) * (float(j) / 16.0f);
      targets.push_back({{p.x, p.y, p.z}, posId.at({pa.x, pa.y, pa.z}), posId.at({pb.x, pb.y, pb.z})});
    }
  }
  // origins on a sphere of radius 12 around the teapot
  for (int i = 0; i < 1024; ++i) {
    float d[3];
    hc::randomUnit(rng, d);
    origins.push_back(Vec3(0.2, 1.5, 0) + 12.0 * Vec3(d[0], d[1], d[2]));
  }
  runAimed("teapot seams", in, origins, targets);
}

// Image form: the dragon from seeded views; the ray backend shows no background inside the
// rasterizer's silhouette eroded by 1 pixel.
TEST(H1Watertight, DragonImagesHaveNoPinholes) {
  const Scene scene = hc::sceneFromJson(R"({ "version": 1,
    "camera": { "eye": [0, 5, 20], "target": [0, 5, 0], "fov_y": 40 },
    "image": { "width": 96, "height": 72, "background": [1, 0, 1] },
    "render": { "shading": "flat", "cull_backfaces": false, "max_depth": 0 },
    "lights": [ { "type": "directional", "direction": [-1, -1, -1], "shadows": false } ],
    "materials": { "m": { "diffuse": [0.6, 0.6, 0.6] } },
    "objects": [ { "type": "mesh", "file": "dragon.obj", "material": "m" } ] })");
  const int views = int(hc::scaled(4, 100));
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1, 1);
  size_t total = 0;
  for (int v = 0; v < views; ++v) {
    Camera cam = scene.camera;
    float d[3];
    hc::randomUnit(rng, d);
    cam.target = Vec3(0, 5, 0) + Vec3(u(rng), u(rng), u(rng));
    cam.eye = cam.target + (14 + 4 * u(rng)) * Vec3(d[0], d[1], d[2]);
    if (std::fabs(d[1]) > 0.95) cam.up = Vec3(1, 0, 0);
    const hc::Rendered ras = hc::render(scene, "raster", 2, {}, &cam);
    hc::forEachConfig([&](const hc::Config& c) {
      const hc::Rendered ray = hc::render(scene, "ray", c.threads, {}, &cam);
      HC_EXPECT_FINITE(ray.fb);
      const int W = ray.fb.width, H = ray.fb.height;
      size_t holes = 0, inside = 0;
      for (int y = 1; y < H - 1; ++y)
        for (int x = 1; x < W - 1; ++x) {
          bool core = true;
          for (int dy = -1; dy <= 1; ++dy)
            for (int dx = -1; dx <= 1; ++dx)
              core = core && std::isfinite(ras.fb.depth[size_t(y + dy) * W + x + dx]);
          if (!core) continue;
          ++inside;
          holes += std::isinf(ray.fb.depth[size_t(y) * W + x]) ? 1 : 0;
        }
      EXPECT_EQ(holes, 0u) << "view " << v;
      EXPECT_GT(inside, 100u) << "view " << v;
      total += holes;
    }, /*simd=*/v == 0);
  }
  std::printf("[measured] H1 dragon images: %d views, %zu background pixels inside the silhouette\n", views, total);
}

}  // namespace
}  // namespace tegel

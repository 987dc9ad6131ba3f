// Tests for core/geometry: generators (closed, outward, counts), normals, transforms,
// dropping of degenerate and non-finite triangles.
#include "core/geometry.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <map>

namespace tegel {
namespace {

Vec3 faceCross(const Mesh& m, size_t t) {
  const auto& i = m.indices[t];
  return glm::cross(m.positions[i[1]] - m.positions[i[0]], m.positions[i[2]] - m.positions[i[0]]);
}

// Every undirected edge used by exactly two triangles, once in each direction (consistent winding).
void expectClosedByIndex(const Mesh& m) {
  std::map<std::pair<uint32_t, uint32_t>, int> directed;
  for (const auto& t : m.indices)
    for (int k = 0; k < 3; ++k) ++directed[{t[k], t[(k + 1) % 3]}];
  for (const auto& [e, n] : directed) {
    ASSERT_EQ(n, 1) << "edge " << e.first << "-" << e.second << " used twice in one direction";
    ASSERT_EQ(directed.count({e.second, e.first}), 1u) << "boundary edge " << e.first << "-" << e.second;
  }
}

// Signed volume by the divergence theorem: positive for outward (counter-clockwise) winding.
double signedVolume(const Mesh& m) {
  double v = 0;
  for (const auto& t : m.indices)
    v += glm::dot(m.positions[t[0]], glm::cross(m.positions[t[1]], m.positions[t[2]])) / 6.0;
  return v;
}

TEST(Geometry, IcosphereCountsClosedOutward) {
  for (int s = 0; s <= 4; ++s) {
    const Mesh m = makeIcosphere(s);
    const size_t tris = 20u << (2 * s);
    EXPECT_EQ(m.indices.size(), tris);
    EXPECT_EQ(m.positions.size(), tris / 2 + 2);  // Euler: V - E + F = 2, E = 3F/2
    EXPECT_TRUE(m.convex);
    expectClosedByIndex(m);
    for (size_t t = 0; t < m.indices.size(); ++t) {
      const Vec3 centroid = (m.positions[m.indices[t][0]] + m.positions[m.indices[t][1]] +
                             m.positions[m.indices[t][2]]) / 3.0;
      ASSERT_GT(glm::dot(faceCross(m, t), centroid), 0) << "inward triangle " << t << " at level " << s;
    }
    for (size_t i = 0; i < m.positions.size(); ++i) {
      ASSERT_NEAR(glm::length(m.positions[i]), 1.0, 1e-12);
      ASSERT_NEAR(glm::length(m.normals[i] - m.positions[i]), 0.0, 1e-12);
    }
    // Volume approaches 4/3 pi from below as the sphere is refined.
    EXPECT_GT(signedVolume(m), 0.6 * 4.0 / 3.0 * M_PI);
    EXPECT_LT(signedVolume(m), 4.0 / 3.0 * M_PI);
  }
}

TEST(Geometry, BoxClosedOutward) {
  const Mesh m = makeBox({-1, 0, -2}, {3, 1, 2});
  EXPECT_EQ(m.indices.size(), 12u);
  EXPECT_EQ(m.positions.size(), 8u);
  expectClosedByIndex(m);
  EXPECT_NEAR(signedVolume(m), 4.0 * 1.0 * 4.0, 1e-12);
  const Vec3 center(1, 0.5, 0);
  for (size_t t = 0; t < 12; ++t) {
    const Vec3 c = faceCross(m, t);
    const Vec3 p = m.positions[m.indices[t][0]];
    EXPECT_GT(glm::dot(c, p - center), 0) << "triangle " << t;
    // axis-aligned faces
    int nonzero = (c.x != 0) + (c.y != 0) + (c.z != 0);
    EXPECT_EQ(nonzero, 1);
  }
  for (const Vec3& n : m.normals) EXPECT_NEAR(glm::length(n), 1.0, 1e-12);
}

TEST(Geometry, QuadNormalsFollowWinding) {
  const Mesh m = makeQuad({Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(1, 1, 0), Vec3(0, 1, 0)});
  ASSERT_EQ(m.indices.size(), 2u);
  EXPECT_EQ(m.indices[0], (std::array<uint32_t, 3>{0, 1, 2}));
  EXPECT_EQ(m.indices[1], (std::array<uint32_t, 3>{0, 2, 3}));
  for (const Vec3& n : m.normals) EXPECT_NEAR(glm::length(n - Vec3(0, 0, 1)), 0.0, 1e-15);
  EXPECT_TRUE(m.convex);
  // A folded quad can shadow itself on its concave side: not convex.
  EXPECT_FALSE(makeQuad({Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(1, 1, 0), Vec3(0, 1, 0.5)}).convex);
  // planar but far from the origin, with rounding in the corners: still convex
  EXPECT_TRUE(makeQuad({Vec3(1e6 + 0.1, 0, 0), Vec3(1e6 + 1.1, 0, 0.3), Vec3(1e6 + 1.1, 1, 0.3),
                        Vec3(1e6 + 0.1, 1, 0)})
                  .convex);
}

TEST(Geometry, TerrainCountDeterminismAndRange) {
  const Mesh a = makeTerrain(16, 5.0, 2.0, 7);
  EXPECT_EQ(a.indices.size(), 2u * 16 * 16);
  EXPECT_EQ(a.positions.size(), 17u * 17);
  const Mesh b = makeTerrain(16, 5.0, 2.0, 7);
  EXPECT_EQ(a.positions, b.positions);
  const Mesh c = makeTerrain(16, 5.0, 2.0, 8);
  EXPECT_NE(a.positions, c.positions) << "seed must matter";
  double lo = 1e9, hi = -1e9;
  for (const Vec3& p : a.positions) {
    EXPECT_GE(p.x, -5.0);
    EXPECT_LE(p.x, 5.0);
    EXPECT_GE(p.z, -5.0);
    EXPECT_LE(p.z, 5.0);
    lo = std::min(lo, p.y);
    hi = std::max(hi, p.y);
  }
  EXPECT_GE(lo, 0.0);
  EXPECT_LE(hi, 2.0);
  EXPECT_GT(hi - lo, 0.2) << "terrain should not be flat";
  // every triangle faces up (a height field seen from +y)
  for (size_t t = 0; t < a.indices.size(); ++t) ASSERT_GT(faceCross(a, t).y, 0);
  for (const Vec3& n : a.normals) ASSERT_GT(n.y, 0);
  // 708 cells per side -> 1,002,528 triangles (the size used by scenes/terrain.json)
  EXPECT_EQ(makeTerrain(708, 10, 1, 1).indices.size(), 1002528u);
}

TEST(Geometry, TessellateSphereOnSurfaceWithExactNormals) {
  Sphere s;
  s.center = {1, 2, 3};
  s.radius = 0.5;
  s.material = 4;
  const Mesh m = tessellateSphere(s, 2);
  EXPECT_EQ(m.indices.size(), 320u);
  EXPECT_EQ(m.material, 4u);
  for (size_t i = 0; i < m.positions.size(); ++i) {
    const Vec3 d = m.positions[i] - s.center;
    EXPECT_NEAR(glm::length(d), 0.5, 1e-12);
    EXPECT_NEAR(glm::length(m.normals[i] - d / 0.5), 0.0, 1e-12);
  }
  expectClosedByIndex(m);
}

TEST(Geometry, VertexNormalsAreaWeighted) {
  // Two triangles sharing vertex 0: a big one in the xy plane (normal +z), a small one in the
  // xz plane (normal -y, area 1/100 of the first). The shared normal leans toward +z by area.
  Mesh m;
  m.positions = {{0, 0, 0}, {10, 0, 0}, {0, 10, 0}, {0, 0, -1}, {1, 0, 0}};
  m.indices = {{0, 1, 2}, {0, 3, 4}};
  computeVertexNormals(m);
  const Vec3 expect = glm::normalize(Vec3(0, -1, 100));
  EXPECT_NEAR(glm::length(m.normals[0] - expect), 0.0, 1e-12);
  EXPECT_NEAR(glm::length(m.normals[1] - Vec3(0, 0, 1)), 0.0, 1e-12);
  EXPECT_NEAR(glm::length(m.normals[3] - Vec3(0, -1, 0)), 0.0, 1e-12);
  // A vertex used by no triangle gets a zero normal.
  m.positions.push_back({5, 5, 5});
  computeVertexNormals(m);
  EXPECT_EQ(m.normals[5], Vec3(0));
}

TEST(Geometry, DropBadTriangles) {
  const double inf = std::numeric_limits<double>::infinity();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  Mesh m;
  m.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {2, 0, 0}, {inf, 0, 0}, {0, nan, 0}, {1e-200, 0, 0}, {0, 1e-200, 0}};
  m.indices = {{0, 1, 2},   // fine
               {0, 1, 3},   // collinear: zero area
               {0, 0, 2},   // repeated vertex
               {0, 4, 2},   // inf
               {5, 1, 2},   // NaN
               {0, 6, 7}};  // tiny, but its area 5e-401 underflows in double -> degenerate
  const auto [degenerate, invalid] = dropBadTriangles(m);
  EXPECT_EQ(degenerate, 3u);
  EXPECT_EQ(invalid, 2u);
  ASSERT_EQ(m.indices.size(), 1u);
  EXPECT_EQ(m.indices[0], (std::array<uint32_t, 3>{0, 1, 2}));
  // the non-finite (and all unused) vertices are gone
  EXPECT_EQ(m.positions, (std::vector<Vec3>{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}));
  // tiny but representable area is kept
  Mesh k;
  k.positions = {{0, 0, 0}, {1e-100, 0, 0}, {0, 1e-100, 0}};
  k.indices = {{0, 1, 2}};
  EXPECT_EQ(dropBadTriangles(k), (std::pair<size_t, size_t>{0, 0}));
}

TEST(Geometry, TransformOrderScaleRotateTranslate) {
  // scale 2, then 90 deg about X: (1,1,0)*2 = (2,2,0) -> X: y->z: (2,0,2); then 90 about Y:
  // (x,z) -> (z,-x): (2,0,-2); then translate (10,0,0): (12,0,-2).
  const Mat4 xf = makeTransform({10, 0, 0}, {90, 90, 0}, {2, 2, 2});
  const Vec3 p = Vec3(xf * glm::dvec4(1, 1, 0, 1));
  EXPECT_NEAR(glm::length(p - Vec3(12, 0, -2)), 0.0, 1e-12);
  // Z rotation comes after Y: rotate (1,0,0) by Y 90 -> (0,0,-1); then Z 90 leaves it.
  const Vec3 q = Vec3(makeTransform({0, 0, 0}, {0, 90, 90}, {1, 1, 1}) * glm::dvec4(1, 0, 0, 1));
  EXPECT_NEAR(glm::length(q - Vec3(0, 0, -1)), 0.0, 1e-12);
  // and Z alone: (1,0,0) -> (0,1,0)
  const Vec3 r = Vec3(makeTransform({0, 0, 0}, {0, 0, 90}, {1, 1, 1}) * glm::dvec4(1, 0, 0, 1));
  EXPECT_NEAR(glm::length(r - Vec3(0, 1, 0)), 0.0, 1e-12);
}

TEST(Geometry, TransformMeshNormalsInverseTranspose) {
  // A 45-degree slope x + y = 1 scaled by 2 in x: the normal must stay perpendicular.
  Mesh m;
  m.positions = {{1, 0, 0}, {0, 1, 0}, {1, 0, 1}};
  m.indices = {{0, 1, 2}};
  computeVertexNormals(m);
  transformMesh(m, makeTransform({0, 0, 0}, {0, 0, 0}, {2, 1, 1}));
  const Vec3 edge = m.positions[1] - m.positions[0];
  for (const Vec3& n : m.normals) {
    EXPECT_NEAR(glm::length(n), 1.0, 1e-12);
    EXPECT_NEAR(glm::dot(n, edge), 0.0, 1e-12);
    EXPECT_NEAR(glm::dot(n, glm::normalize(faceCross(m, 0))), 1.0, 1e-12);
  }
}

TEST(Geometry, AreaWeightedNormalsCommuteWithTransform) {
  // cross(Ma, Mb) = det(M) M^-T cross(a, b): normals computed then transformed equal normals
  // of the transformed mesh, even under non-uniform scale and rotation.
  Mesh a = makeTerrain(6, 2.0, 1.5, 11);
  Mesh b = a;
  const Mat4 xf = makeTransform({1, 2, 3}, {20, -35, 70}, {3, 0.5, 1.7});
  transformMesh(a, xf);
  transformMesh(b, xf);
  computeVertexNormals(b);
  for (size_t i = 0; i < a.normals.size(); ++i) ASSERT_NEAR(glm::length(a.normals[i] - b.normals[i]), 0.0, 1e-12);
}

TEST(Geometry, MirrorTransformKeepsOutwardWinding) {
  Mesh m = makeIcosphere(1);
  transformMesh(m, makeTransform({0, 0, 0}, {0, 0, 0}, {-1, 1, 1}));
  EXPECT_GT(signedVolume(m), 0);
  for (size_t i = 0; i < m.positions.size(); ++i)
    ASSERT_NEAR(glm::length(m.normals[i] - m.positions[i]), 0.0, 1e-12);
}

}  // namespace
}  // namespace tegel

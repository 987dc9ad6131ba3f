// The reference renderer's acceleration structure: a plain binary BVH in double precision
// over every mesh triangle (world space) and every analytic sphere of a scene.
// Build: object median split on the longest axis of the centroid bounds (ties broken by
// primitive id, so the tree is a pure function of the scene), leaves of at most
// kMaxLeafSize primitives. Traversal: stack based, near child first on the split axis,
// robust slab test (reference_tracer.h). Simple on purpose: no SAH, no SIMD, no
// compression; it only has to keep the reference from being quadratic.
#pragma once

#include "core/scene.h"
#include "core/stats.h"
#include "raytrace/reference_tracer.h"

#include <vector>

namespace tegel::ref {

struct RefTriangle {
  Vec3 v0, v1, v2;
  uint32_t mesh = 0, face = 0;  // scene.meshes[mesh].indices[face]
};

struct BvhHit {
  double t = 0;
  uint32_t prim = 0;          // < triangleCount(): triangle; else sphere prim - triangleCount()
  double b0 = 0, b1 = 0, b2 = 0;  // triangle barycentrics
};

class RefBvh {
 public:
  static constexpr int kMaxLeafSize = 4;

  void build(const Scene& scene);

  // Closest hit with t in (0, tMax].
  bool intersect(const RefRay& r, double tMax, BvhHit& hit, Counters& c) const;
  // Any hit with t in (0, tMax] (shadow rays).
  bool occluded(const RefRay& r, double tMax, Counters& c) const;

  size_t triangleCount() const { return tris_.size(); }
  const RefTriangle& triangle(uint32_t i) const { return tris_[i]; }
  const Sphere& sphere(uint32_t i) const { return spheres_[i]; }
  size_t nodeCount() const { return nodes_.size(); }
  size_t leafCount() const { return leaves_; }
  int depth() const { return depth_; }

 private:
  struct Node {
    Vec3 lo, hi;
    uint32_t offset = 0;  // leaf: first primitive in order_; interior: index of the right child
    uint16_t count = 0;   // primitives in a leaf; 0 = interior (left child = this + 1)
    uint8_t axis = 0;     // interior: split axis (traversal order)
  };
  uint32_t buildNode(uint32_t begin, uint32_t end, int level);
  // Tests primitive `p` against the ray, shrinking tMax on a hit.
  bool testPrim(uint32_t p, const RefRay& r, double& tMax, BvhHit& hit, Counters& c) const;

  std::vector<RefTriangle> tris_;
  std::vector<Sphere> spheres_;
  std::vector<Node> nodes_;
  std::vector<uint32_t> order_;  // primitive ids in leaf order
  // build scratch
  std::vector<Vec3> lo_, hi_, centroid_;
  size_t leaves_ = 0;
  int depth_ = 0;
};

}  // namespace tegel::ref

// Acceleration structure of the ray backend: a binned SAH BVH (Wald 2007, "On fast
// Construction of SAH-based Bounding Volume Hierarchies") built in parallel with oneTBB,
// then collapsed into an 8-wide BVH (Bvh8) whose child boxes are stored in SoA layout, so
// one 8-lane SIMD slab test covers all children of a node (Wald, Benthin and Boulos 2008,
// "Getting rid of packets"; Embree's BVH8).
//
// Conventions:
//  - "BVH space" = world space minus `centre` (the centre of the scene's bounding box, in
//    double). Geometry is converted to float only after that subtraction, so a scene placed
//    far from the origin (1e5 and beyond) keeps its float precision relative to its own
//    size; rays are translated into the same space in double before the float cast. The
//    structure is camera-independent and built once in prepare().
//  - Primitives carry a stable id: triangles 0..T-1 in scene order (meshes in order, their
//    triangles in order), then spheres T..T+S-1. Ties in the hit distance are resolved to
//    the smaller id, so the closest hit never depends on traversal order (packet vs single
//    ray, tile size, thread count).
//  - Node boxes are computed from the very float vertices the intersector uses, so a box
//    always contains its triangles exactly.
#pragma once

#include "core/memory.h"
#include "core/scene.h"

#include <cstddef>
#include <cstdint>
#include <vector>

namespace tegel {

// The BVH's big arrays live on transparent huge pages, not zero-filled (core/memory.h).
template <class T>
using BvhArray = std::vector<T, HugePageAllocator<T>>;

constexpr int kBvhWidth = 8;     // N: children per wide node (one 8-lane box test)
constexpr int kMaxLeafPrims = 8; // M: primitives per leaf at most

// One primitive in leaf order, ready for intersection: a triangle's three float vertices in
// BVH space, or (id >= triangleCount) a sphere with its centre in v0 and radius in v1[0].
struct PrimRef {
  float v0[3], v1[3], v2[3];
  uint32_t id;
};

// Wide node: 8 children, boxes as SoA. An unused slot has an empty box (lo = +inf,
// hi = -inf). The single-ray test with near/far planes picked by the direction signs
// relies on it (such a box enters at +inf and leaves at -inf); the tests that take the
// per-axis min/max of both planes (packets, rays with a zero direction component) mask
// slots >= numChildren, because for them such a box's slabs come out as (-inf, +inf). count[i] == 0:
// child[i] is an inner node index; otherwise child[i] is the first PrimRef of a leaf of
// count[i] primitives (and its SoA block is leafBlock(child[i])).
struct alignas(64) Bvh8Node {
  float loX[8], hiX[8], loY[8], hiY[8], loZ[8], hiZ[8];
  uint32_t child[8];
  uint8_t count[8];
  uint8_t numChildren;  // slots 0..numChildren-1 are used
};

// Traversal stack bound: the builder caps the binary depth (kMaxBinaryDepth SAH levels, then
// object-median splits, which halve the count each level), so a wide traversal pushes at
// most 7 entries per level of at most kMaxBinaryDepth + 32 levels.
constexpr int kMaxBinaryDepth = 48;
constexpr int kTraversalStack = 7 * (kMaxBinaryDepth + 32) + 8;

struct BvhBuildStats {
  double seconds = 0;
  // phases of `seconds`: primitive boxes and bounds, binary SAH build (parallel), collapse
  // into wide nodes (serial), leaf-ordered primitives and leaf blocks (parallel)
  double setupSeconds = 0, binarySeconds = 0, collapseSeconds = 0, leafSeconds = 0;
  size_t primitives = 0;
  size_t binaryNodes = 0;
  size_t nodes = 0;    // wide inner nodes
  size_t leaves = 0;
  double sahCost = 0;  // of the wide BVH, cost 1 per node visit and 1 per primitive test
  double avgLeafSize = 0;
  int maxDepth = 0;
};

struct BvhInput {
  // triangle vertices in BVH space (float), 3 per triangle, in id order
  std::vector<float> triVerts;  // 9 floats per triangle
  // spheres in BVH space
  std::vector<float> sphereCR;  // 4 floats per sphere: cx, cy, cz, r
  size_t triangles() const { return triVerts.size() / 9; }
  size_t spheres() const { return sphereCR.size() / 4; }
};

class Bvh8 {
 public:
  // Builds with `bins` SAH bins per axis and up to `threads` workers (<= 0: all cores).
  void build(const BvhInput& in, int bins, int threads);

  const BvhArray<Bvh8Node>& nodes() const { return nodes_; }
  const BvhArray<PrimRef>& prims() const { return prims_; }
  // The same primitives as one SoA block per leaf (Embree's triangle4/8 idea, with the
  // leaf's own width): the leaf [first, first + count) starts at leafBlock(first) =
  // 10 * first floats into one array and holds count floats per column, columns in the order
  // v0x v0y v0z v1x v1y v1z v2x v2y v2z id (id bit-cast to float; spheres: centre and
  // radius as in PrimRef). A leaf is 40 * count contiguous bytes, so a single ray tests it
  // with one 8-lane watertight test over a few adjacent cache lines. The array is padded
  // by kLeafPad floats of zeros: full-width loads past a leaf's end stay inside it (those
  // lanes are masked off).
  static constexpr int kLeafFloats = 10;
  static constexpr int kLeafPad = 16 * kLeafFloats;
  const float* leafBlock(uint32_t first) const { return leaf_.data() + size_t(kLeafFloats) * first; }
  uint32_t triangleCount() const { return triangleCount_; }
  const BvhBuildStats& stats() const { return stats_; }
  bool empty() const { return prims_.empty(); }
  // Scene bounds in BVH space.
  const float* boundsLo() const { return lo_; }
  const float* boundsHi() const { return hi_; }

 private:
  BvhArray<Bvh8Node> nodes_;  // nodes_[0] is the root (when non-empty)
  BvhArray<PrimRef> prims_;
  BvhArray<float> leaf_;
  uint32_t triangleCount_ = 0;
  BvhBuildStats stats_;
  float lo_[3] = {0, 0, 0}, hi_[3] = {0, 0, 0};
};

}  // namespace tegel

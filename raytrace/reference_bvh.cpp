// Median-split binary BVH of the reference renderer (see reference_bvh.h).
#include "raytrace/reference_bvh.h"

#include <algorithm>
#include <limits>

namespace tegel::ref {

namespace {
double axisOf(const Vec3& v, int k) { return k == 0 ? v.x : (k == 1 ? v.y : v.z); }
}  // namespace

void RefBvh::build(const Scene& scene) {
  tris_.clear();
  tris_.reserve(scene.triangleCount());
  for (uint32_t m = 0; m < scene.meshes.size(); ++m) {
    const Mesh& mesh = scene.meshes[m];
    for (uint32_t f = 0; f < mesh.indices.size(); ++f) {
      const auto& ix = mesh.indices[f];
      tris_.push_back({mesh.positions[ix[0]], mesh.positions[ix[1]], mesh.positions[ix[2]], m, f});
    }
  }
  spheres_ = scene.spheres;

  const size_t n = tris_.size() + spheres_.size();
  lo_.resize(n);
  hi_.resize(n);
  centroid_.resize(n);
  for (size_t i = 0; i < tris_.size(); ++i) {
    const RefTriangle& t = tris_[i];
    lo_[i] = glm::min(t.v0, glm::min(t.v1, t.v2));
    hi_[i] = glm::max(t.v0, glm::max(t.v1, t.v2));
  }
  for (size_t s = 0; s < spheres_.size(); ++s) {
    const size_t i = tris_.size() + s;
    const Vec3 r(spheres_[s].radius);
    lo_[i] = spheres_[s].center - r;
    hi_[i] = spheres_[s].center + r;
  }
  for (size_t i = 0; i < n; ++i) centroid_[i] = 0.5 * (lo_[i] + hi_[i]);

  order_.resize(n);
  for (size_t i = 0; i < n; ++i) order_[i] = uint32_t(i);
  nodes_.clear();
  nodes_.reserve(n > 0 ? 2 * (n / 2 + 1) : 1);
  leaves_ = 0;
  depth_ = 0;
  if (n > 0) buildNode(0, uint32_t(n), 1);

  lo_.clear(); lo_.shrink_to_fit();
  hi_.clear(); hi_.shrink_to_fit();
  centroid_.clear(); centroid_.shrink_to_fit();
}

uint32_t RefBvh::buildNode(uint32_t begin, uint32_t end, int level) {
  depth_ = std::max(depth_, level);
  const uint32_t index = uint32_t(nodes_.size());
  nodes_.emplace_back();
  Vec3 lo(std::numeric_limits<double>::infinity()), hi(-std::numeric_limits<double>::infinity());
  Vec3 clo = lo, chi = hi;
  for (uint32_t i = begin; i < end; ++i) {
    const uint32_t p = order_[i];
    lo = glm::min(lo, lo_[p]);
    hi = glm::max(hi, hi_[p]);
    clo = glm::min(clo, centroid_[p]);
    chi = glm::max(chi, centroid_[p]);
  }
  nodes_[index].lo = lo;
  nodes_[index].hi = hi;
  if (end - begin <= uint32_t(kMaxLeafSize)) {
    nodes_[index].offset = begin;
    nodes_[index].count = uint16_t(end - begin);
    ++leaves_;
    return index;
  }
  // median split on the longest centroid axis; equal keys fall back to the primitive id, so
  // even coincident centroids split (and the tree never depends on sort internals)
  const Vec3 ext = chi - clo;
  const int ax = (ext.x >= ext.y && ext.x >= ext.z) ? 0 : (ext.y >= ext.z ? 1 : 2);
  const uint32_t mid = begin + (end - begin) / 2;
  std::nth_element(order_.begin() + begin, order_.begin() + mid, order_.begin() + end,
                   [&](uint32_t a, uint32_t b) {
                     const double ka = axisOf(centroid_[a], ax), kb = axisOf(centroid_[b], ax);
                     return ka < kb || (ka == kb && a < b);
                   });
  nodes_[index].axis = uint8_t(ax);
  buildNode(begin, mid, level + 1);
  const uint32_t right = buildNode(mid, end, level + 1);
  nodes_[index].offset = right;
  return index;
}

bool RefBvh::testPrim(uint32_t p, const RefRay& r, double& tMax, BvhHit& hit, Counters& c) const {
  if (p < tris_.size()) {
    ++c.triangleTests;
    const RefTriangle& t = tris_[p];
    TriangleHit th;
    if (!intersectTriangle(r, t.v0, t.v1, t.v2, tMax, th)) return false;
    tMax = th.t;
    hit = {th.t, p, th.b0, th.b1, th.b2};
    return true;
  }
  ++c.sphereTests;
  const Sphere& s = spheres_[p - tris_.size()];
  double t;
  if (!intersectSphere(r, s.center, s.radius, tMax, t)) return false;
  tMax = t;
  hit = {t, p, 0, 0, 0};
  return true;
}

bool RefBvh::intersect(const RefRay& r, double tMax, BvhHit& hit, Counters& c) const {
  if (nodes_.empty()) return false;
  uint32_t stack[128];
  int sp = 0;
  stack[sp++] = 0;
  bool found = false;
  while (sp > 0) {
    const Node& node = nodes_[stack[--sp]];
    ++c.nodesVisited;
    if (!intersectBox(r, node.lo, node.hi, tMax)) continue;
    if (node.count > 0) {
      for (uint32_t i = node.offset; i < node.offset + node.count; ++i)
        found |= testPrim(order_[i], r, tMax, hit, c);
      continue;
    }
    // near child first: push the far one below it
    const uint32_t left = uint32_t(&node - nodes_.data()) + 1, right = node.offset;
    if (axisOf(r.d, node.axis) >= 0) {
      stack[sp++] = right;
      stack[sp++] = left;
    } else {
      stack[sp++] = left;
      stack[sp++] = right;
    }
  }
  return found;
}

bool RefBvh::occluded(const RefRay& r, double tMax, Counters& c) const {
  if (nodes_.empty()) return false;
  uint32_t stack[128];
  int sp = 0;
  stack[sp++] = 0;
  BvhHit hit;
  while (sp > 0) {
    const Node& node = nodes_[stack[--sp]];
    ++c.nodesVisited;
    if (!intersectBox(r, node.lo, node.hi, tMax)) continue;
    if (node.count > 0) {
      for (uint32_t i = node.offset; i < node.offset + node.count; ++i) {
        double t = tMax;
        if (testPrim(order_[i], r, t, hit, c)) return true;
      }
      continue;
    }
    stack[sp++] = node.offset;
    stack[sp++] = uint32_t(&node - nodes_.data()) + 1;
  }
  return false;
}

}  // namespace tegel::ref

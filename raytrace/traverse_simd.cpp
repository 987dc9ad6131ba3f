// SIMD traversal kernels (see traverse.h), compiled per target by Highway's foreach_target
// and dispatched at run time (HWY_DYNAMIC_DISPATCH), as core/shading_simd.cpp does. The
// kernels live in per-target headers by stage, in the way Embree separates its node
// intersector, traverser and per-width instantiation:
//   raytrace/intersector-inl.h       node slab test, stack entries, single-ray leaf test
//   raytrace/packet_traverse-inl.h   packets of kPacketSize rays (frustum traversal)
//   raytrace/single_traverse-inl.h   single rays and ray pairs
// This file instantiates them per target, exports them and dispatches (with the checks and
// fallbacks that do not depend on the target).
#include "core/hwy_policy.h"

#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "raytrace/traverse_simd.cpp"
#include <hwy/foreach_target.h>  // IWYU pragma: keep
#include <hwy/highway.h>

#include <atomic>

#include "raytrace/intersector-inl.h"
#include "raytrace/packet_traverse-inl.h"
#include "raytrace/single_traverse-inl.h"
#include "raytrace/traverse.h"

#include <algorithm>
#include <bit>
#include <climits>
#include <cmath>
#include <cstring>
#include <vector>

#if HWY_ONCE
namespace tegel {

HWY_EXPORT(IntersectPacketImpl);
HWY_EXPORT(OccludedPacketImpl);
HWY_EXPORT(PacketLanesImpl);
HWY_EXPORT(IntersectRaysImpl);
HWY_EXPORT(OccludedRaysImpl);

std::atomic<int> gRayPairing{int(RayPairing::Auto)};

void setRayPairing(RayPairing mode) { gRayPairing.store(int(mode), std::memory_order_relaxed); }

namespace {
// Only a BVH larger than a core's share of the last-level cache makes single-ray traversal
// wait on memory; below that a pair's bookkeeping (its state in memory instead of registers)
// costs more than the overlap saves (bench_ray against one ray at a time: the terrain's
// 55 MB of nodes and leaf blocks are faster paired, the bunny's 3.8 MB slower).
constexpr size_t kPairBvhBytes = size_t(16) << 20;

bool pairRays(const Bvh8& bvh) {
  const auto mode = RayPairing(gRayPairing.load(std::memory_order_relaxed));
  if (mode != RayPairing::Auto) return mode == RayPairing::Always;
  return bvh.nodes().size() * sizeof(Bvh8Node) + size_t(Bvh8::kLeafFloats) * sizeof(float) * bvh.prims().size() >=
         kPairBvhBytes;
}
}  // namespace

namespace {
// Packets with fewer live rays than this go ray by ray (packet overhead per node is fixed).
constexpr int kMinPacketRays = 4;

// A ray with a NaN/Inf origin or direction (or NaN tmax) misses everything; it is dropped
// before traversal, because NaN slab distances do not reject boxes and such a ray would
// visit the whole BVH (docs/hard-cases.md H8: orders of magnitude the time of a clean ray). Packets drop such
// lanes in PacketLanesImpl.
bool finiteRay(const float o[3], const float d[3], float tmax) {
  return std::isfinite(o[0]) && std::isfinite(o[1]) && std::isfinite(o[2]) && std::isfinite(d[0]) &&
         std::isfinite(d[1]) && std::isfinite(d[2]) && !std::isnan(tmax);
}

// finiteRay() by the floats' bits (exponent all ones: inf or NaN).
HWY_INLINE uint32_t nonFiniteBits(uint32_t b) { return uint32_t((b & 0x7f800000u) == 0x7f800000u); }

// finiteRay() of a whole batch by the floats' bits, branch-free (the early-exit loop of
// finiteRay() calls was 2% of a single-ray trace).
bool allFinite(const Ray1* rays, size_t n) {
  uint32_t bad = 0;
  for (size_t i = 0; i < n; ++i) {
    uint32_t b[7];
    std::memcpy(b, rays[i].o, 12);
    std::memcpy(b + 3, rays[i].d, 12);
    std::memcpy(b + 6, &rays[i].tmax, 4);
    for (int a = 0; a < 6; ++a) bad |= nonFiniteBits(b[a]);
    bad |= uint32_t((b[6] & 0x7fffffffu) > 0x7f800000u);
  }
  return bad == 0;
}

Ray1 laneRay(const RayPacket& rp, int i) {
  Ray1 r;
  for (int a = 0; a < 3; ++a) {
    r.o[a] = rp.o[a][i];
    r.d[a] = rp.d[a][i];
  }
  r.tmax = rp.tmax[i];
  return r;
}
}  // namespace

void intersectRays(const Bvh8& bvh, const Ray1* rays, Hit1* hits, size_t n, TraversalCounters& tc) {
  tc.singleRays += n;
  if (bvh.empty()) {
    for (size_t i = 0; i < n; ++i) hits[i] = Hit1();
    return;
  }
  if (!allFinite(rays, n)) {  // rare: trace the finite rays one by one
    for (size_t i = 0; i < n; ++i) {
      hits[i] = Hit1();
      if (finiteRay(rays[i].o, rays[i].d, rays[i].tmax))
        HWY_DYNAMIC_DISPATCH(IntersectRaysImpl)(bvh, &rays[i], &hits[i], 1, tc, false);
    }
    return;
  }
  HWY_DYNAMIC_DISPATCH(IntersectRaysImpl)(bvh, rays, hits, n, tc, pairRays(bvh));
}

void occludedRays(const Bvh8& bvh, const Ray1* rays, uint8_t* occluded, size_t n,
                  TraversalCounters& tc) {
  tc.singleRays += n;
  if (bvh.empty()) {
    for (size_t i = 0; i < n; ++i) occluded[i] = 0;
    return;
  }
  if (!allFinite(rays, n)) {  // rare: test the finite rays one by one
    for (size_t i = 0; i < n; ++i) {
      occluded[i] = 0;
      if (finiteRay(rays[i].o, rays[i].d, rays[i].tmax))
        HWY_DYNAMIC_DISPATCH(OccludedRaysImpl)(bvh, &rays[i], &occluded[i], 1, tc, false);
    }
    return;
  }
  HWY_DYNAMIC_DISPATCH(OccludedRaysImpl)(bvh, rays, occluded, n, tc, pairRays(bvh));
}

void intersectPacket(const Bvh8& bvh, const RayPacket& rp, uint32_t active, HitPacket& hp,
                     TraversalCounters& tc) {
  active &= (1u << kPacketSize) - 1u;
  for (int i = 0; i < kPacketSize; ++i) {
    hp.t[i] = kRayInf;
    hp.prim[i] = kNoHit;
  }
  if (bvh.empty()) return;
  const int kz = HWY_DYNAMIC_DISPATCH(PacketLanesImpl)(rp, active, kMinPacketRays);
  if (active == 0) return;
  if (kz < 0) {
    tc.singleRays += uint64_t(std::popcount(active));
    for (uint32_t m = active; m; m &= m - 1) {
      const int i = std::countr_zero(m);
      const Ray1 r = laneRay(rp, i);
      Hit1 h;
      HWY_DYNAMIC_DISPATCH(IntersectRaysImpl)(bvh, &r, &h, 1, tc, false);
      hp.t[i] = h.t;
      hp.prim[i] = h.prim;
    }
    return;
  }
  tc.packetRays += uint64_t(std::popcount(active));
  HWY_DYNAMIC_DISPATCH(IntersectPacketImpl)(bvh, rp, active, kz, hp, tc);
}

uint32_t occludedPacket(const Bvh8& bvh, const RayPacket& rp, uint32_t active,
                        TraversalCounters& tc) {
  active &= (1u << kPacketSize) - 1u;
  if (bvh.empty()) return 0;
  const int kz = HWY_DYNAMIC_DISPATCH(PacketLanesImpl)(rp, active, kMinPacketRays);
  if (active == 0) return 0;
  if (kz < 0) {
    // the lanes as one batch of single rays (which tests each ray first against the leaf
    // that occluded the previous one)
    tc.singleRays += uint64_t(std::popcount(active));
    Ray1 r[kPacketSize];
    uint8_t occ[kPacketSize];
    int n = 0;
    for (uint32_t m = active; m; m &= m - 1) r[n++] = laneRay(rp, std::countr_zero(m));
    HWY_DYNAMIC_DISPATCH(OccludedRaysImpl)(bvh, r, occ, size_t(n), tc, pairRays(bvh));
    uint32_t out = 0;
    n = 0;
    for (uint32_t m = active; m; m &= m - 1)
      if (occ[n++]) out |= 1u << std::countr_zero(m);
    return out;
  }
  tc.packetRays += uint64_t(std::popcount(active));
  return HWY_DYNAMIC_DISPATCH(OccludedPacketImpl)(bvh, rp, active, kz, tc);
}

namespace {
// A batch's rays in buckets of one dominant axis and direction octant (24 buckets; rays in
// batch order within each): buckets of at least kMinCoherentRays become packets of up to
// kPacketSize (`packet` is called with the packet's batch indices), the rest one batch of
// single rays (`single` with their indices).
template <class Packet, class Single>
void bucketCoherent(const Ray1* rays, size_t n, const Packet& packet, const Single& single) {
  thread_local std::vector<uint32_t> order, rest;
  thread_local std::vector<uint8_t> keys;
  uint32_t count[24] = {}, start[25];
  order.resize(n);
  keys.resize(n);
  for (size_t i = 0; i < n; ++i) {
    const float* d = rays[i].d;
    keys[i] = uint8_t(dominantAxis(d) * 8 + (d[0] < 0 ? 1 : 0) + (d[1] < 0 ? 2 : 0) + (d[2] < 0 ? 4 : 0));
    ++count[keys[i]];
  }
  start[0] = 0;
  for (int b = 0; b < 24; ++b) start[b + 1] = start[b] + count[b];
  uint32_t fill[24];
  std::copy(start, start + 24, fill);
  for (size_t i = 0; i < n; ++i) order[fill[keys[i]]++] = uint32_t(i);
  rest.clear();
  for (int b = 0; b < 24; ++b) {
    if (count[b] < uint32_t(kMinCoherentRays)) {
      rest.insert(rest.end(), order.begin() + start[b], order.begin() + start[b + 1]);
      continue;
    }
    for (uint32_t c = start[b]; c < start[b + 1]; c += kPacketSize)
      packet(&order[c], std::min<uint32_t>(kPacketSize, start[b + 1] - c));
  }
  if (!rest.empty()) single(rest);
}

// Rays idx[0..m) as a packet; unused lanes: a copy of the last ray.
void fillPacket(const Ray1* rays, const uint32_t* idx, uint32_t m, RayPacket& rp) {
  for (uint32_t i = 0; i < uint32_t(kPacketSize); ++i) {
    const Ray1& r = rays[idx[std::min(i, m - 1)]];
    for (int a = 0; a < 3; ++a) {
      rp.o[a][i] = r.o[a];
      rp.d[a][i] = r.d[a];
    }
    rp.tmax[i] = r.tmax;
  }
}
}  // namespace

void intersectRaysCoherent(const Bvh8& bvh, const Ray1* rays, Hit1* hits, size_t n, TraversalCounters& tc) {
  if (n < size_t(kMinCoherentRays) || bvh.empty()) {
    intersectRays(bvh, rays, hits, n, tc);
    return;
  }
  thread_local std::vector<Ray1> restRays;
  thread_local std::vector<Hit1> restHits;
  RayPacket rp;
  HitPacket hp;
  bucketCoherent(
      rays, n,
      [&](const uint32_t* idx, uint32_t m) {
        fillPacket(rays, idx, m, rp);
        intersectPacket(bvh, rp, (1u << m) - 1u, hp, tc);
        for (uint32_t i = 0; i < m; ++i) hits[idx[i]] = Hit1{hp.t[i], hp.prim[i]};
      },
      [&](const std::vector<uint32_t>& rest) {
        restRays.resize(rest.size());
        restHits.resize(rest.size());
        for (size_t i = 0; i < rest.size(); ++i) restRays[i] = rays[rest[i]];
        intersectRays(bvh, restRays.data(), restHits.data(), rest.size(), tc);
        for (size_t i = 0; i < rest.size(); ++i) hits[rest[i]] = restHits[i];
      });
}

void occludedRaysCoherent(const Bvh8& bvh, const Ray1* rays, uint8_t* occluded, size_t n, TraversalCounters& tc) {
  if (n < size_t(kMinCoherentRays) || bvh.empty()) {
    occludedRays(bvh, rays, occluded, n, tc);
    return;
  }
  thread_local std::vector<Ray1> restRays;
  thread_local std::vector<uint8_t> restOcc;
  RayPacket rp;
  bucketCoherent(
      rays, n,
      [&](const uint32_t* idx, uint32_t m) {
        fillPacket(rays, idx, m, rp);
        const uint32_t occ = occludedPacket(bvh, rp, (1u << m) - 1u, tc);
        for (uint32_t i = 0; i < m; ++i) occluded[idx[i]] = uint8_t((occ >> i) & 1u);
      },
      [&](const std::vector<uint32_t>& rest) {
        restRays.resize(rest.size());
        restOcc.resize(rest.size());
        for (size_t i = 0; i < rest.size(); ++i) restRays[i] = rays[rest[i]];
        occludedRays(bvh, restRays.data(), restOcc.data(), rest.size(), tc);
        for (size_t i = 0; i < rest.size(); ++i) occluded[rest[i]] = restOcc[i];
      });
}

}  // namespace tegel
#endif  // HWY_ONCE

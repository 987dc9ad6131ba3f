// The per-node and per-leaf steps shared by the traversal kernels (Embree's
// node_intersector and the primitive intersectors): the traversal stack entry, nearest-first
// descent, the slab test of one axis, and a single ray's watertight leaf test over the leaf's
// SoA block. Per-target header (Highway's -inl.h pattern): include it after hwy/highway.h
// inside a foreach_target translation unit (raytrace/traverse_simd.cpp).
#if defined(TEGEL_RAYTRACE_INTERSECTOR_INL_H_) == defined(HWY_TARGET_TOGGLE)
#ifdef TEGEL_RAYTRACE_INTERSECTOR_INL_H_
#undef TEGEL_RAYTRACE_INTERSECTOR_INL_H_
#else
#define TEGEL_RAYTRACE_INTERSECTOR_INL_H_
#endif

#ifndef TEGEL_CORE_HWY_POLICY_H_
#error "include core/hwy_policy.h first in the translation unit (the Highway target policy)"
#endif

#include <hwy/highway.h>

#include "raytrace/ray_simd-inl.h"
#include "raytrace/traverse.h"

#include <algorithm>
#include <bit>
#include <climits>
#include <cmath>
#include <cstdint>
#include <cstring>

HWY_BEFORE_NAMESPACE();
namespace tegel {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

// A leaf: first PrimRef and primitive count (0: none).
struct LeafRef {
  uint32_t first, count;
};

// One stack entry: a node or leaf reference and the smallest entry distance of any ray
// into its box when it was pushed (popped entries beyond every ray's best hit are skipped).
struct StackEntry {
  uint32_t ref;
  uint32_t count;  // 0: inner node
  float tnear;
};

// Prefetches a stack entry's node (256 bytes) or leaf block (40 bytes per primitive): it
// is visited after its nearer siblings, so its cache misses overlap their work.
HWY_INLINE void prefetchEntry(const Bvh8& bvh, uint32_t ref, uint32_t count) {
  const char* p = count == 0 ? reinterpret_cast<const char*>(bvh.nodes().data() + ref)
                             : reinterpret_cast<const char*>(bvh.leafBlock(ref));
  const uint32_t bytes = count == 0 ? uint32_t(sizeof(Bvh8Node)) : 4u * Bvh8::kLeafFloats * count;
  for (uint32_t off = 0; off < bytes; off += 64) __builtin_prefetch(p + off);
}

// Closest-hit descent: of the children of nd in `mask` (at least one), the nearest by entry
// distance becomes (cur, curCount) and the others are pushed far to near (and prefetched),
// so that the stack pops them near to far.
HWY_INLINE void descendNearest(const Bvh8& bvh, const Bvh8Node& nd, uint32_t mask, const float* tnear,
                               StackEntry* stack, int& sp, uint32_t& cur, uint32_t& curCount) {
  const int ch0 = std::countr_zero(mask);
  mask &= mask - 1;
  if (mask == 0) {  // one child hit: descend
    cur = nd.child[ch0];
    curCount = nd.count[ch0];
    return;
  }
  if ((mask & (mask - 1)) == 0) {  // two children hit (the common case): push the farther
    const int ch1 = std::countr_zero(mask);
    const bool firstNear = tnear[ch0] < tnear[ch1];  // ties: the later slot first, as below
    const int nearCh = firstNear ? ch0 : ch1, farCh = firstNear ? ch1 : ch0;
    prefetchEntry(bvh, nd.child[farCh], nd.count[farCh]);
    stack[sp++] = {nd.child[farCh], nd.count[farCh], tnear[farCh]};
    cur = nd.child[nearCh];
    curCount = nd.count[nearCh];
    return;
  }
  // insertion sort of the hit children by entry distance, descending
  StackEntry hitc[8];
  hitc[0] = {nd.child[ch0], nd.count[ch0], tnear[ch0]};
  int nh = 1;
  for (; mask; mask &= mask - 1) {
    const int ch = std::countr_zero(mask);
    const StackEntry x{nd.child[ch], nd.count[ch], tnear[ch]};
    int j = nh - 1;
    while (j >= 0 && hitc[j].tnear < x.tnear) {
      hitc[j + 1] = hitc[j];
      --j;
    }
    hitc[j + 1] = x;
    ++nh;
  }
  for (int i = 0; i < nh - 1; ++i) {
    prefetchEntry(bvh, hitc[i].ref, hitc[i].count);
    stack[sp++] = hitc[i];
  }
  cur = hitc[nh - 1].ref;
  curCount = hitc[nh - 1].count;
}

// Slab interval of one axis. A direction component of exactly +-0 leaves the ray in the
// slab for all t or for none, by whether the origin lies in [lo, hi]; the reciprocal trick
// alone gets that wrong when the origin lies exactly on lo or hi ((lo - o) * inv = 0 makes
// t = 0 the exit), so those lanes are replaced (hard case H2: rays inside node face planes).
template <bool kZero, class D, class V, class M>
HWY_INLINE void slabAxis(D d, V lo, V hi, V o, V inv, M zeroDir, V& tmin, V& tmax) {
  const V t0 = hn::Mul(hn::Sub(lo, o), inv), t1 = hn::Mul(hn::Sub(hi, o), inv);
  tmin = hn::Min(t0, t1);
  tmax = hn::Max(t0, t1);
  if constexpr (kZero) {
    const V inf = hn::Set(d, kRayInf), ninf = hn::Set(d, -kRayInf);
    const auto in = hn::And(lo <= o, o <= hi);
    tmin = hn::IfThenElse(zeroDir, hn::IfThenElse(in, ninf, inf), tmin);
    tmax = hn::IfThenElse(zeroDir, hn::IfThenElse(in, inf, ninf), tmax);
  }
}

// Single rays: one 8-lane slab test per node.

// The watertight test with the shear axis as a template constant (same operations as
// intersectTriangle(), which the packet kernel and the tests compare against).
template <int KZ>
HWY_INLINE float intersectTriangleKz(const float* o, const Shear& s, const float* v0, const float* v1,
                                     const float* v2) {
  constexpr int KX = KZ == 2 ? 0 : KZ + 1;
  constexpr int KY = KX == 2 ? 0 : KX + 1;
  const float az0 = v0[KZ] - o[KZ], bz0 = v1[KZ] - o[KZ], cz0 = v2[KZ] - o[KZ];
  const float ax = (v0[KX] - o[KX]) - s.sx * az0;
  const float ay = (v0[KY] - o[KY]) - s.sy * az0;
  const float bx = (v1[KX] - o[KX]) - s.sx * bz0;
  const float by = (v1[KY] - o[KY]) - s.sy * bz0;
  const float cx = (v2[KX] - o[KX]) - s.sx * cz0;
  const float cy = (v2[KY] - o[KY]) - s.sy * cz0;
  float u = cx * by - cy * bx;
  float v = ax * cy - ay * cx;
  float w = bx * ay - by * ax;
  if (HWY_UNLIKELY(u == 0.0f || v == 0.0f || w == 0.0f)) edgeFunctionsDouble(ax, ay, bx, by, cx, cy, u, v, w);
  if ((u < 0.0f || v < 0.0f || w < 0.0f) && (u > 0.0f || v > 0.0f || w > 0.0f)) return kRayInf;
  const float det = u + v + w;
  if (det == 0.0f) return kRayInf;
  const float tt = u * (s.sz * az0) + v * (s.sz * bz0) + w * (s.sz * cz0);
  const float t = tt / det;
  return t > 0.0f ? t : kRayInf;
}

// What a single ray's leaf test reads (the watertight test's per-ray constants) and updates.
template <class V>
struct LeafRay {
  V rox, roy, roz, rsx, rsy, rsz;
  const Ray1* ray;
  float tbest;
  uint32_t best;
  uint64_t tris = 0, spheres = 0;
};

// Intersects a leaf, all its triangles at once (8 lanes of the leaf's SoA block, the same
// operations per ray/triangle pair as the packet kernel). Any hit: true on the first hit in
// (0, tmax); closest: the best hit updated, false.
template <int KZ, bool kAnyHit, class V>
HWY_INLINE bool leafTest(const Bvh8& bvh, LeafRay<V>& L, uint32_t first, uint32_t count) {
  using D8 = hn::CappedTag<float, 8>;
  using DI8 = hn::RebindToSigned<D8>;
  const D8 d8;
  const DI8 di8;
  constexpr size_t N = hn::MaxLanes(d8);
  constexpr int KX = KZ == 2 ? 0 : KZ + 1;
  constexpr int KY = KX == 2 ? 0 : KX + 1;
  const uint32_t nTri = bvh.triangleCount();
  const auto zero = hn::Zero(d8);
  const float* blk = bvh.leafBlock(first);
  for (uint32_t c = 0; c < count; c += uint32_t(N)) {
    const float* b = blk + c;
    const auto idv = hn::BitCast(di8, hn::LoadU(d8, b + 9 * count));
    const auto liveI = hn::FirstN(di8, count - c);
    const auto triI = hn::And(liveI, idv < hn::Set(di8, int32_t(nTri)));
    if (HWY_UNLIKELY(!hn::AllTrue(di8, hn::Or(triI, hn::Not(liveI))))) {  // spheres
      const PrimRef* prims = bvh.prims().data();
      for (uint32_t k = c; k < std::min(count, c + uint32_t(N)); ++k) {
        const PrimRef& p = prims[first + k];
        if (p.id < nTri) continue;
        ++L.spheres;
        const float t = intersectSphere(L.ray->o, L.ray->d, p.v0, p.v1[0]);
        if (!(t < kRayInf)) continue;
        if (kAnyHit) {
          if (t < L.tbest) return true;
        } else if (t < L.tbest || (t == L.tbest && L.best != kNoHit && p.id < L.best)) {
          L.tbest = t;
          L.best = p.id;
        }
      }
    }
    if (hn::AllFalse(di8, triI)) continue;
    L.tris += hn::CountTrue(di8, triI);
    const auto v0x = hn::LoadU(d8, b + KX * count), v0y = hn::LoadU(d8, b + KY * count),
               v0z = hn::LoadU(d8, b + KZ * count);
    const auto v1x = hn::LoadU(d8, b + (3 + KX) * count), v1y = hn::LoadU(d8, b + (3 + KY) * count),
               v1z = hn::LoadU(d8, b + (3 + KZ) * count);
    const auto v2x = hn::LoadU(d8, b + (6 + KX) * count), v2y = hn::LoadU(d8, b + (6 + KY) * count),
               v2z = hn::LoadU(d8, b + (6 + KZ) * count);
    const auto az0 = hn::Sub(v0z, L.roz), bz0 = hn::Sub(v1z, L.roz), cz0 = hn::Sub(v2z, L.roz);
    const auto ax = hn::Sub(hn::Sub(v0x, L.rox), hn::Mul(L.rsx, az0));
    const auto ay = hn::Sub(hn::Sub(v0y, L.roy), hn::Mul(L.rsy, az0));
    const auto bx = hn::Sub(hn::Sub(v1x, L.rox), hn::Mul(L.rsx, bz0));
    const auto by = hn::Sub(hn::Sub(v1y, L.roy), hn::Mul(L.rsy, bz0));
    const auto cx = hn::Sub(hn::Sub(v2x, L.rox), hn::Mul(L.rsx, cz0));
    const auto cy = hn::Sub(hn::Sub(v2y, L.roy), hn::Mul(L.rsy, cz0));
    const auto tri = hn::RebindMask(d8, triI);
    hn::Vec<D8> u, v, w;
    edgeFunctions(d8, ax, ay, bx, by, cx, cy, tri, u, v, w);
    const auto neg = hn::Or(hn::Or(u < zero, v < zero), w < zero);
    const auto pos = hn::Or(hn::Or(u > zero, v > zero), w > zero);
    const auto det = hn::Add(hn::Add(u, v), w);
    const auto inside = hn::And(tri, hn::AndNot(hn::And(neg, pos), det != zero));
    if (hn::AllFalse(d8, inside)) continue;
    const auto tt = hn::Add(hn::Add(hn::Mul(u, hn::Mul(L.rsz, az0)), hn::Mul(v, hn::Mul(L.rsz, bz0))),
                            hn::Mul(w, hn::Mul(L.rsz, cz0)));
    const auto t = hn::Div(tt, det);
    const auto ok = hn::And(inside, t > zero);
    if (kAnyHit) {
      if (!hn::AllFalse(d8, hn::And(ok, t < hn::Set(d8, L.tbest)))) return true;
      continue;
    }
    if (hn::AllFalse(d8, hn::And(ok, t <= hn::Set(d8, L.tbest)))) continue;
    const auto tm = hn::IfThenElse(ok, t, hn::Set(d8, kRayInf));
    const auto tmin = hn::MinOfLanes(d8, tm);
    const auto cand = hn::RebindMask(di8, hn::And(ok, tm == tmin));
    const int32_t idmin = hn::GetLane(hn::MinOfLanes(di8, hn::IfThenElse(cand, idv, hn::Set(di8, INT32_MAX))));
    const float tminS = hn::GetLane(tmin);
    if (tminS < L.tbest || (tminS == L.tbest && L.best != kNoHit && uint32_t(idmin) < L.best)) {
      L.tbest = tminS;
      L.best = uint32_t(idmin);
    }
  }
  return false;
}

}  // namespace HWY_NAMESPACE
}  // namespace tegel
HWY_AFTER_NAMESPACE();

#endif  // TEGEL_RAYTRACE_INTERSECTOR_INL_H_

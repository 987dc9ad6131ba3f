// Single-ray traversal (traverse.h intersectRays / occludedRays): one 8-lane slab test per
// node, depth first; and ray pairs, two single rays interleaved node by node so that their
// dependent load chains overlap. Per-target header (Highway's -inl.h pattern): include it
// after hwy/highway.h inside a foreach_target translation unit (raytrace/traverse_simd.cpp),
#if defined(TEGEL_RAYTRACE_SINGLE_TRAVERSE_INL_H_) == defined(HWY_TARGET_TOGGLE)
#ifdef TEGEL_RAYTRACE_SINGLE_TRAVERSE_INL_H_
#undef TEGEL_RAYTRACE_SINGLE_TRAVERSE_INL_H_
#else
#define TEGEL_RAYTRACE_SINGLE_TRAVERSE_INL_H_
#endif

#ifndef TEGEL_CORE_HWY_POLICY_H_
#error "include core/hwy_policy.h first in the translation unit (the Highway target policy)"
#endif

#include <hwy/highway.h>

#include "raytrace/ray_simd-inl.h"
#include "raytrace/intersector-inl.h"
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

// A single ray's 8-wide node test: the ray's constants, set up once per ray.
// Rays without zero direction components take the near and far plane of each axis by the
// direction's sign (Embree's nearX/farX): for a valid box (lo <= hi) the near distance is
// bit for bit min((lo - o) inv, (hi - o) inv), and the far one is computed as
// (far - o) * fl(inv * kSlabWiden): the same four roundings and widening factor as
// fl(fl((far - o) * inv) * kSlabWiden), so it bounds the exact far distance as
// conservatively (Ize 2013), with one multiplication less on the node's critical path.
// Rays with a zero component (kZero) take slabAxis() per axis instead.
template <bool kZero>
struct SingleNodeTest {
  using D8 = hn::CappedTag<float, 8>;
  using V = hn::Vec<D8>;
  using M = hn::Mask<D8>;
  V ix, iy, iz, ox, oy, oz, iwx, iwy, iwz;
  M zx, zy, zz;
  int nearOff[3], farOff[3];

  explicit SingleNodeTest(const Ray1& ray) {
    const D8 d8;
    const float invS[3] = {slabInv(ray.d[0]), slabInv(ray.d[1]), slabInv(ray.d[2])};
    ix = hn::Set(d8, invS[0]);
    iy = hn::Set(d8, invS[1]);
    iz = hn::Set(d8, invS[2]);
    ox = hn::Set(d8, ray.o[0]);
    oy = hn::Set(d8, ray.o[1]);
    oz = hn::Set(d8, ray.o[2]);
    const auto zero = hn::Zero(d8);
    zx = hn::Set(d8, ray.d[0]) == zero;
    zy = hn::Set(d8, ray.d[1]) == zero;
    zz = hn::Set(d8, ray.d[2]) == zero;
    iwx = hn::Set(d8, invS[0] * kSlabWiden);
    iwy = hn::Set(d8, invS[1] * kSlabWiden);
    iwz = hn::Set(d8, invS[2] * kSlabWiden);
    for (int a = 0; a < 3; ++a) {
      nearOff[a] = 16 * a + (ray.d[a] >= 0.0f ? 0 : 8);
      farOff[a] = 16 * a + (ray.d[a] >= 0.0f ? 8 : 0);
    }
  }

  // The children of nd whose box the ray enters no later than `bound` (as bits), and every
  // child's entry distance in tnear.
  HWY_INLINE uint32_t hitMask(const Bvh8Node& nd, float bound, float* tnear) const {
    const D8 d8;
    constexpr size_t N = hn::MaxLanes(d8);
    const auto zero = hn::Zero(d8);
    const auto tb = hn::Set(d8, bound);
    uint32_t mask = 0;
    for (size_t c = 0; c < 8; c += N) {
      if (c >= nd.numChildren) break;
      V tn, tf;
      if constexpr (kZero) {
        auto a0 = zero, a1 = zero, b0 = zero, b1 = zero, c0 = zero, c1 = zero;
        slabAxis<kZero>(d8, hn::Load(d8, nd.loX + c), hn::Load(d8, nd.hiX + c), ox, ix, zx, a0, a1);
        slabAxis<kZero>(d8, hn::Load(d8, nd.loY + c), hn::Load(d8, nd.hiY + c), oy, iy, zy, b0, b1);
        slabAxis<kZero>(d8, hn::Load(d8, nd.loZ + c), hn::Load(d8, nd.hiZ + c), oz, iz, zz, c0, c1);
        tn = hn::Max(hn::Max(a0, b0), hn::Max(c0, zero));
        tf = hn::Min(hn::Mul(hn::Min(hn::Min(a1, b1), c1), hn::Set(d8, kSlabWiden)), tb);
      } else {
        const float* base = reinterpret_cast<const float*>(&nd) + c;  // Bvh8Node: loX hiX loY hiY loZ hiZ
        const auto nx = hn::Mul(hn::Sub(hn::Load(d8, base + nearOff[0]), ox), ix);
        const auto ny = hn::Mul(hn::Sub(hn::Load(d8, base + nearOff[1]), oy), iy);
        const auto nz = hn::Mul(hn::Sub(hn::Load(d8, base + nearOff[2]), oz), iz);
        const auto fx = hn::Mul(hn::Sub(hn::Load(d8, base + farOff[0]), ox), iwx);
        const auto fy = hn::Mul(hn::Sub(hn::Load(d8, base + farOff[1]), oy), iwy);
        const auto fz = hn::Mul(hn::Sub(hn::Load(d8, base + farOff[2]), oz), iwz);
        tn = hn::Max(hn::Max(nx, ny), hn::Max(nz, zero));
        tf = hn::Min(hn::Min(fx, fy), hn::Min(fz, tb));
      }
      // the sign-picked test rejects unused slots by their empty box (near +inf, far -inf,
      // see Bvh8Node); the per-axis min/max of slabAxis() does not, so it masks them
      const auto m = kZero ? hn::And(tn <= tf, hn::FirstN(d8, nd.numChildren - c)) : (tn <= tf);
      hn::Store(tn, d8, tnear + c);
      alignas(8) uint8_t bits[8] = {0};
      hn::StoreMaskBits(d8, m, bits);
      mask |= uint32_t(bits[0]) << c;
    }
    return mask;
  }
};

template <bool kAnyHit, int KZ, bool kZero>
bool traceSingle(const Bvh8& bvh, const Ray1& ray, Hit1& hit, TraversalCounters& tc, LeafRef* lastLeaf) {
  using D8 = hn::CappedTag<float, 8>;
  const D8 d8;
  constexpr int KX = KZ == 2 ? 0 : KZ + 1;
  constexpr int KY = KX == 2 ? 0 : KX + 1;
  const Bvh8Node* nodes = bvh.nodes().data();
  const Shear sh = makeShear(ray.d);
  const SingleNodeTest<kZero> nodeTest(ray);
  const auto rox = hn::Set(d8, ray.o[KX]), roy = hn::Set(d8, ray.o[KY]), roz = hn::Set(d8, ray.o[KZ]);
  const auto rsx = hn::Set(d8, sh.sx), rsy = hn::Set(d8, sh.sy), rsz = hn::Set(d8, sh.sz);
  uint64_t visits = 0;
  // The slack only matters against a finite bound: an any-hit ray with tmax = inf (toward a
  // directional light) culls nothing (inf * kSlabWiden + slack = inf), so it skips the setup.
  const float pad = kAnyHit && ray.tmax == kRayInf ? 0.0f : cullSlack(ray.o, ray.d, bvh.boundsLo(), bvh.boundsHi());
  LeafRay<hn::Vec<D8>> lr{rox, roy, roz, rsx, rsy, rsz, &ray, ray.tmax, kNoHit};

  // Any hit in a batch of rays (occludedRays()): the leaf that occluded the batch's previous
  // ray is tested first. Neighbouring shadow rays of a tile often end in the same leaf; the
  // test is exact like any other (a hit found is a real hit in (0, tmax)), and a miss clears
  // the entry and goes on with the full traversal from the root. The work counters depend
  // only on the batch's rays and their order, never on threads or tiles.
  if (kAnyHit && lastLeaf && lastLeaf->count > 0) {
    if (leafTest<KZ, kAnyHit>(bvh, lr, lastLeaf->first, lastLeaf->count)) {
      tc.triangles += lr.tris;
      tc.spheres += lr.spheres;
      return true;
    }
    lastLeaf->count = 0;
  }
  // Depth first with a small stack: the nearest hit child is visited next without a stack
  // round trip, the others are pushed far to near; popped entries that start beyond the
  // (widened) best hit are skipped.
  StackEntry stack[kTraversalStack];
  int sp = 0;
  uint32_t cur = 0, curCount = 0;  // nodes_[0]: the root, an inner node
  bool found = false;
  while (true) {
    if (curCount > 0) {
      if (leafTest<KZ, kAnyHit>(bvh, lr, cur, curCount)) {
        found = true;
        if (kAnyHit && lastLeaf) *lastLeaf = {cur, curCount};
        break;
      }
    } else {
      const Bvh8Node& nd = nodes[cur];
      ++visits;
      alignas(32) float tnear[8];
      // culling against the best hit is widened like the far distance: a box entered at the
      // best hit's distance may hold a tie with a lower id (the entry is not rounded down)
      uint32_t mask = nodeTest.hitMask(nd, lr.tbest * kSlabWiden + pad, tnear);
      // any hit: no order needed; leaves at once (no stack round trip). (Nearest first, as
      // for closest hits, was slower on shadow rays.)
      if (kAnyHit) {
        bool next = false;
        for (; mask && !found; mask &= mask - 1) {
          const int ch = std::countr_zero(mask);
          if (nd.count[ch] > 0) {
            found = leafTest<KZ, kAnyHit>(bvh, lr, nd.child[ch], nd.count[ch]);
            if (found && lastLeaf) *lastLeaf = {nd.child[ch], nd.count[ch]};
          } else if (!next) {
            cur = nd.child[ch];
            curCount = 0;
            next = true;
          } else {
            prefetchEntry(bvh, nd.child[ch], 0);
            stack[sp++] = {nd.child[ch], 0, 0.0f};
          }
        }
        if (found) break;
        if (next) continue;
      } else if (mask) {
        descendNearest(bvh, nd, mask, tnear, stack, sp, cur, curCount);
        continue;
      }
    }
    // pop the next entry that may still hold a closer hit
    bool popped = false;
    while (sp > 0) {
      const StackEntry e = stack[--sp];
      if (e.tnear > lr.tbest * kSlabWiden + pad) continue;
      cur = e.ref;
      curCount = e.count;
      popped = true;
      break;
    }
    if (!popped) break;
  }
  tc.nodes += visits;
  tc.triangles += lr.tris;
  tc.spheres += lr.spheres;
  if (!kAnyHit) {
    hit.t = lr.best == kNoHit ? kRayInf : lr.tbest;
    hit.prim = lr.best;
  }
  return found;
}

// Two single rays at once, interleaved node by node: each ray's traversal is one long chain
// of dependent loads (node -> slab test -> child index -> next node) and branches, so one
// ray leaves most of the core idle; two independent chains overlap their cache misses.
// Both rays have dominant axis KZ and no zero direction component. Per ray, the operations,
// visits, order and results are those of traceSingle<kAnyHit, KZ, false>; any hit keeps a
// last-occluding-leaf cache per lane (traceSingle's lastLeaf).
template <int KZ, bool kAnyHit>
struct SingleLane : LeafRay<hn::Vec<hn::CappedTag<float, 8>>> {
  using D8 = hn::CappedTag<float, 8>;
  using V = hn::Vec<D8>;
  V ox, oy, oz, ix, iy, iz, iwx, iwy, iwz;
  int nearOff[3], farOff[3];
  float pad;
  uint32_t cur, curCount;  // set by init()
  int sp;
  bool done, found;
  uint64_t visits = 0;  // counters: added to the caller's and cleared by tracePair
  LeafRef last{0, 0};   // any hit: the leaf that occluded the lane's previous ray
  StackEntry stack[kTraversalStack];

  void init(const Bvh8& bvh, const Ray1& r) {
    constexpr int KX = KZ == 2 ? 0 : KZ + 1;
    constexpr int KY = KX == 2 ? 0 : KX + 1;
    const D8 d8;
    ray = &r;
    const Shear sh = makeShear(r.d);
    const float invS[3] = {slabInv(r.d[0]), slabInv(r.d[1]), slabInv(r.d[2])};
    ix = hn::Set(d8, invS[0]); iy = hn::Set(d8, invS[1]); iz = hn::Set(d8, invS[2]);
    ox = hn::Set(d8, r.o[0]); oy = hn::Set(d8, r.o[1]); oz = hn::Set(d8, r.o[2]);
    iwx = hn::Set(d8, invS[0] * kSlabWiden); iwy = hn::Set(d8, invS[1] * kSlabWiden);
    iwz = hn::Set(d8, invS[2] * kSlabWiden);
    rox = hn::Set(d8, r.o[KX]); roy = hn::Set(d8, r.o[KY]); roz = hn::Set(d8, r.o[KZ]);
    rsx = hn::Set(d8, sh.sx); rsy = hn::Set(d8, sh.sy); rsz = hn::Set(d8, sh.sz);
    pad = kAnyHit && r.tmax == kRayInf ? 0.0f : cullSlack(r.o, r.d, bvh.boundsLo(), bvh.boundsHi());
    tbest = r.tmax;
    best = kNoHit;
    for (int a = 0; a < 3; ++a) {
      nearOff[a] = 16 * a + (r.d[a] >= 0.0f ? 0 : 8);
      farOff[a] = 16 * a + (r.d[a] >= 0.0f ? 8 : 0);
    }
    cur = 0;
    curCount = 0;
    sp = 0;
    done = found = false;
  }
};


// One step of a lane: a leaf, or a node (any hit: and its hit leaves); then the next entry
// (closest: the nearest hit child, else the next stack entry that may hold a closer hit).
// Sets done.
// A leaf test that ends the lane on a (any-hit) hit; the leaf becomes the lane's cache.
template <int KZ, bool kAnyHit>
HWY_INLINE bool laneLeafEnds(const Bvh8& bvh, SingleLane<KZ, kAnyHit>& L, uint32_t first, uint32_t count) {
  if (!leafTest<KZ, kAnyHit>(bvh, L, first, count)) return false;
  L.found = L.done = true;
  L.last = {first, count};
  return true;
}

template <int KZ, bool kAnyHit>
HWY_INLINE void laneStep(const Bvh8& bvh, SingleLane<KZ, kAnyHit>& L) {
  using D8 = hn::CappedTag<float, 8>;
  const D8 d8;
  const auto zero = hn::Zero(d8);
  if (L.curCount > 0) {
    if (laneLeafEnds(bvh, L, L.cur, L.curCount)) return;
  } else {
    const Bvh8Node& nd = bvh.nodes()[L.cur];
    ++L.visits;
    const float* base = reinterpret_cast<const float*>(&nd);
    const auto tb = hn::Set(d8, L.tbest * kSlabWiden + L.pad);
    const auto nx = hn::Mul(hn::Sub(hn::Load(d8, base + L.nearOff[0]), L.ox), L.ix);
    const auto ny = hn::Mul(hn::Sub(hn::Load(d8, base + L.nearOff[1]), L.oy), L.iy);
    const auto nz = hn::Mul(hn::Sub(hn::Load(d8, base + L.nearOff[2]), L.oz), L.iz);
    const auto fx = hn::Mul(hn::Sub(hn::Load(d8, base + L.farOff[0]), L.ox), L.iwx);
    const auto fy = hn::Mul(hn::Sub(hn::Load(d8, base + L.farOff[1]), L.oy), L.iwy);
    const auto fz = hn::Mul(hn::Sub(hn::Load(d8, base + L.farOff[2]), L.oz), L.iwz);
    const auto tn = hn::Max(hn::Max(nx, ny), hn::Max(nz, zero));
    const auto tf = hn::Min(hn::Min(fx, fy), hn::Min(fz, tb));
    alignas(8) uint8_t bits[8] = {0};
    hn::StoreMaskBits(d8, tn <= tf, bits);
    uint32_t mask = bits[0];
    if constexpr (kAnyHit) {
      bool next = false;
      for (; mask; mask &= mask - 1) {
        const int ch = std::countr_zero(mask);
        if (nd.count[ch] > 0) {
          if (laneLeafEnds(bvh, L, nd.child[ch], nd.count[ch])) return;
        } else if (!next) {
          L.cur = nd.child[ch];
          next = true;
        } else {
          prefetchEntry(bvh, nd.child[ch], 0);
          L.stack[L.sp++] = {nd.child[ch], 0, 0.0f};
        }
      }
      if (next) {
        L.curCount = 0;
        return;
      }
    } else if (mask) {
      alignas(32) float tnear[8];
      hn::Store(tn, d8, tnear);
      descendNearest(bvh, nd, mask, tnear, L.stack, L.sp, L.cur, L.curCount);
      return;
    }
  }
  while (L.sp > 0) {
    const StackEntry e = L.stack[--L.sp];
    if (!kAnyHit && e.tnear > L.tbest * kSlabWiden + L.pad) continue;
    L.cur = e.ref;
    L.curCount = e.count;
    return;
  }
  L.done = true;
}

template <int KZ, bool kAnyHit>
HWY_INLINE void traceLastLeaf(const Bvh8& bvh, SingleLane<KZ, kAnyHit>& l) {
  if (!kAnyHit || l.last.count == 0) return;
  if (!laneLeafEnds(bvh, l, l.last.first, l.last.count)) l.last.count = 0;
}

// Rays i and j of a batch: any hit writes occ[i] and occ[j], closest hit hits[i] and hits[j].
template <int KZ, bool kAnyHit>
HWY_INLINE void tracePair(const Bvh8& bvh, const Ray1* rays, size_t i, size_t j, uint8_t* occ, Hit1* hits,
                          TraversalCounters& tc, SingleLane<KZ, kAnyHit>* lanes) {
  SingleLane<KZ, kAnyHit>& a = lanes[0];
  SingleLane<KZ, kAnyHit>& b = lanes[1];
  a.init(bvh, rays[i]);
  b.init(bvh, rays[j]);
  traceLastLeaf(bvh, a);
  traceLastLeaf(bvh, b);
  // one step each while both are live (against 3, 4 and 6 lanes stepped in a loop, two
  // explicit lanes were the fastest), then the one left alone
  while (!a.done && !b.done) {
    laneStep(bvh, a);
    laneStep(bvh, b);
  }
  while (!a.done) laneStep(bvh, a);
  while (!b.done) laneStep(bvh, b);
  for (int k = 0; k < 2; ++k) {
    SingleLane<KZ, kAnyHit>& l = lanes[k];
    const size_t at = k == 0 ? i : j;
    if (kAnyHit) {
      occ[at] = l.found ? 1 : 0;
    } else {
      hits[at].t = l.best == kNoHit ? kRayInf : l.tbest;
      hits[at].prim = l.best;
    }
    tc.nodes += l.visits;
    tc.triangles += l.tris;
    tc.spheres += l.spheres;
    l.visits = l.tris = l.spheres = 0;
  }
}

template <bool kAnyHit>
HWY_INLINE bool traceSingleAxis(const Bvh8& bvh, const Ray1& ray, Hit1& hit, TraversalCounters& tc,
                                LeafRef* lastLeaf = nullptr) {
  const int kz = dominantAxis(ray.d);
  // a direction component of exactly +-0 takes the slab variant that handles it
  if (HWY_UNLIKELY(ray.d[0] == 0.0f || ray.d[1] == 0.0f || ray.d[2] == 0.0f)) {
    if (kz == 0) return traceSingle<kAnyHit, 0, true>(bvh, ray, hit, tc, lastLeaf);
    if (kz == 1) return traceSingle<kAnyHit, 1, true>(bvh, ray, hit, tc, lastLeaf);
    return traceSingle<kAnyHit, 2, true>(bvh, ray, hit, tc, lastLeaf);
  }
  if (kz == 0) return traceSingle<kAnyHit, 0, false>(bvh, ray, hit, tc, lastLeaf);
  if (kz == 1) return traceSingle<kAnyHit, 1, false>(bvh, ray, hit, tc, lastLeaf);
  return traceSingle<kAnyHit, 2, false>(bvh, ray, hit, tc, lastLeaf);
}

// A batch two rays at a time where both suit tracePair (8-lane node tests, no zero
// direction component, the same dominant axis): each such ray waits for the next one of its
// axis (neighbouring coherent rays pair at once; incoherent ones, as reflections, still find
// partners), the others go one by one. Returns false (nothing traced) on targets with
// narrower node tests. Results do not depend on the pairing; the counters depend only on
// the batch.
template <bool kAnyHit>
HWY_INLINE bool tracePairs(const Bvh8& bvh, const Ray1* rays, uint8_t* occ, Hit1* hits, size_t n,
                           TraversalCounters& tc, bool pair) {
  if constexpr (hn::MaxLanes(hn::CappedTag<float, 8>()) != 8) {
    return false;
  } else {
    if (!pair) return false;
    SingleLane<0, kAnyHit> l0[2];
    SingleLane<1, kAnyHit> l1[2];
    SingleLane<2, kAnyHit> l2[2];
    Hit1 unused;
    const auto one = [&](size_t i) {
      if (kAnyHit) occ[i] = traceSingleAxis<true>(bvh, rays[i], unused, tc) ? 1 : 0;
      else traceSingleAxis<false>(bvh, rays[i], hits[i], tc);
    };
    constexpr size_t kNone = ~size_t(0);
    size_t waiting[3] = {kNone, kNone, kNone};
    for (size_t i = 0; i < n; ++i) {
      const float* d = rays[i].d;
      if (d[0] == 0.0f || d[1] == 0.0f || d[2] == 0.0f) {
        one(i);
        continue;
      }
      const int kz = dominantAxis(d);
      if (waiting[kz] == kNone) {
        waiting[kz] = i;
        continue;
      }
      if (kz == 0) tracePair(bvh, rays, waiting[kz], i, occ, hits, tc, l0);
      else if (kz == 1) tracePair(bvh, rays, waiting[kz], i, occ, hits, tc, l1);
      else tracePair(bvh, rays, waiting[kz], i, occ, hits, tc, l2);
      waiting[kz] = kNone;
    }
    for (size_t w : waiting)
      if (w != kNone) one(w);
    return true;
  }
}

void IntersectRaysImpl(const Bvh8& bvh, const Ray1* rays, Hit1* hits, size_t n,
                       TraversalCounters& tc, bool pair) {
  if (tracePairs<false>(bvh, rays, nullptr, hits, n, tc, pair)) return;
  for (size_t i = 0; i < n; ++i) traceSingleAxis<false>(bvh, rays[i], hits[i], tc);
}

void OccludedRaysImpl(const Bvh8& bvh, const Ray1* rays, uint8_t* occluded, size_t n,
                      TraversalCounters& tc, bool pair) {
  if (tracePairs<true>(bvh, rays, occluded, nullptr, n, tc, pair)) return;
  Hit1 unused;
  LeafRef last{0, 0};
  for (size_t i = 0; i < n; ++i) occluded[i] = traceSingleAxis<true>(bvh, rays[i], unused, tc, &last) ? 1 : 0;
}

}  // namespace HWY_NAMESPACE
}  // namespace tegel
HWY_AFTER_NAMESPACE();

#endif  // TEGEL_RAYTRACE_SINGLE_TRAVERSE_INL_H_

// SIMD traversal kernels (see traverse.h), compiled per target by Highway's foreach_target
// and dispatched at run time (HWY_DYNAMIC_DISPATCH), as core/shading_simd.cpp does.
// AVX3_DL would compile the same float code again as AVX3: skip it (as the lighting kernel).
#ifndef HWY_DISABLED_TARGETS
#define HWY_DISABLED_TARGETS HWY_AVX3_DL
#endif

#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "raytrace/traverse_simd.cpp"
#include <hwy/foreach_target.h>  // IWYU pragma: keep
#include <hwy/highway.h>

#include <atomic>

#include "raytrace/ray_simd-inl.h"
#include "raytrace/traverse.h"

#include <algorithm>
#include <bit>
#include <climits>
#include <cmath>
#include <cstring>
#include <vector>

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

// ---------------------------------------------------------------------------------------
// Packets: kPacketSize rays across lanes.

// Frustum traversal tests a leaf lane by lane (one packet slab test) before its triangles.
// (Testing inner children lane by lane as well made no measurable difference.)
constexpr bool kLaneLeafTest = true;
constexpr bool kLaneInnerTest = false;

template <int KZ, bool kAnyHit>
struct PacketTraverser {
  static constexpr int KX = KZ == 2 ? 0 : KZ + 1;
  static constexpr int KY = KX == 2 ? 0 : KX + 1;
  using DF = hn::CappedTag<float, kPacketSize>;
  using DI = hn::RebindToSigned<DF>;

  const Bvh8& bvh;
  const RayPacket& rp;
  uint32_t nTri;
  // per-lane state
  alignas(64) float inv[3][kPacketSize];
  alignas(64) float sx[kPacketSize], sy[kPacketSize], sz[kPacketSize];
  alignas(64) float tbest[kPacketSize];  // closest: best t so far; any hit: tmax; dead: -1
  alignas(64) float tcull[kPacketSize];  // tbest * kSlabWiden + tpad: boxes beyond are skipped
  alignas(64) float tpad[kPacketSize];   // cullSlack() per lane
  alignas(64) int32_t best[kPacketSize];
  uint32_t occluded = 0;
  uint32_t live = 0;
  TraversalCounters& tc;

  PacketTraverser(const Bvh8& b, const RayPacket& r, uint32_t active, TraversalCounters& c)
      : bvh(b), rp(r), nTri(b.triangleCount()), live(active), tc(c) {
    const DF df;
    const DI di;
    constexpr size_t N = hn::MaxLanes(df);
    const auto one = hn::Set(df, 1.0f), minDir = hn::Set(df, kMinDir);
    for (size_t c = 0; c < size_t(kPacketSize); c += N) {  // cullSlack() per lane, vectorised
      auto r = hn::Zero(df), dm = hn::Zero(df);
      for (int a = 0; a < 3; ++a) {
        const auto o = hn::Load(df, &rp.o[a][c]);
        r = hn::Max(r, hn::Max(hn::Abs(hn::Sub(hn::Set(df, b.boundsLo()[a]), o)),
                               hn::Abs(hn::Sub(hn::Set(df, b.boundsHi()[a]), o))));
        dm = hn::Max(dm, hn::Abs(hn::Load(df, &rp.d[a][c])));
      }
      const auto sl = hn::Div(hn::Mul(hn::Set(df, kCullSlackScale), r), dm);
      hn::Store(hn::IfThenElseZero(hn::And(laneMask(active, c), sl < hn::Set(df, kRayInf)), sl), df, &tpad[c]);
    }
    for (size_t c = 0; c < size_t(kPacketSize); c += N) {
      const auto on = laneMask(active, c);
      // slabInv() per axis: the same IEEE operations, so the same bits
      for (int a = 0; a < 3; ++a) {
        const auto d = hn::Load(df, &rp.d[a][c]);
        const auto dd = hn::IfThenElse(hn::Abs(d) < minDir, hn::CopySign(minDir, d), d);
        hn::Store(hn::Div(one, dd), df, &inv[a][c]);
      }
      // the same divisions as makeShear()
      const auto dz = hn::IfThenElse(on, hn::Load(df, &rp.d[KZ][c]), one);
      hn::Store(hn::IfThenElseZero(on, hn::Div(hn::Load(df, &rp.d[KX][c]), dz)), df, &sx[c]);
      hn::Store(hn::IfThenElseZero(on, hn::Div(hn::Load(df, &rp.d[KY][c]), dz)), df, &sy[c]);
      hn::Store(hn::Div(one, dz), df, &sz[c]);
      const auto tb = hn::IfThenElse(on, hn::Load(df, &rp.tmax[c]), hn::Set(df, -1.0f));
      hn::Store(tb, df, &tbest[c]);
      hn::Store(hn::IfThenElse(on, hn::Add(hn::Mul(tb, hn::Set(df, kSlabWiden)), hn::Load(df, &tpad[c])), tb), df,
                &tcull[c]);
      hn::Store(hn::Set(di, -1), di, &best[c]);
    }
  }

  // Lanes c.. of a bit mask as a vector mask.
  static HWY_INLINE hn::Mask<DF> laneMask(uint32_t bits, size_t c) {
    const DI di;
    alignas(64) static constexpr int32_t kBit[kPacketSize] = {1, 2, 4, 8, 16, 32, 64, 128, 256, 512, 1024,
                                                               2048, 4096, 8192, 16384, 32768};
    const auto b = hn::And(hn::Set(di, int32_t(bits >> c)), hn::Load(di, kBit));
    return hn::RebindMask(DF(), b != hn::Zero(di));
  }


  float maxCullBound() const {
    float m = -1.0f;
    for (int i = 0; i < kPacketSize; ++i) m = std::max(m, tcull[i]);
    return m;
  }

  void killLane(int lane) {
    tbest[lane] = -1.0f;
    tcull[lane] = -1.0f;
    live &= ~(1u << lane);
  }

  // Sphere against every live lane: intersectSphere() in double lanes, the same IEEE
  // operations in the same order, so every lane's t is the single-ray t bit for bit (the
  // scalar loop over the lanes was most of a sphere scene's packet time).
  void sphere(const PrimRef& p) {
    tc.spheres += std::popcount(live);
    using DD = hn::Repartition<double, DF>;
    const DD dd;
    const hn::Rebind<float, DD> dh;  // the floats of one double vector
    constexpr size_t ND = hn::MaxLanes(dd);
    const auto cx = hn::Set(dd, double(p.v0[0])), cy = hn::Set(dd, double(p.v0[1])), cz = hn::Set(dd, double(p.v0[2]));
    const auto rr = hn::Set(dd, double(p.v1[0]) * double(p.v1[0]));
    const auto zero = hn::Zero(dd);
    const auto fzero = hn::Zero(dh), finf = hn::Set(dh, kRayInf);
    alignas(64) float tl[kPacketSize];
    for (size_t c = 0; c < size_t(kPacketSize); c += ND) {
      if (((live >> c) & ((1u << ND) - 1u)) == 0) {
        hn::Store(finf, dh, tl + c);
        continue;
      }
      const auto fx = hn::Sub(hn::PromoteTo(dd, hn::Load(dh, &rp.o[0][c])), cx);
      const auto fy = hn::Sub(hn::PromoteTo(dd, hn::Load(dh, &rp.o[1][c])), cy);
      const auto fz = hn::Sub(hn::PromoteTo(dd, hn::Load(dh, &rp.o[2][c])), cz);
      const auto dx = hn::PromoteTo(dd, hn::Load(dh, &rp.d[0][c]));
      const auto dy = hn::PromoteTo(dd, hn::Load(dh, &rp.d[1][c]));
      const auto dz = hn::PromoteTo(dd, hn::Load(dh, &rp.d[2][c]));
      const auto a = hn::Add(hn::Add(hn::Mul(dx, dx), hn::Mul(dy, dy)), hn::Mul(dz, dz));
      const auto b = hn::Neg(hn::Add(hn::Add(hn::Mul(fx, dx), hn::Mul(fy, dy)), hn::Mul(fz, dz)));
      const auto k = hn::Div(b, a);
      const auto lx = hn::Add(fx, hn::Mul(k, dx)), ly = hn::Add(fy, hn::Mul(k, dy)), lz = hn::Add(fz, hn::Mul(k, dz));
      const auto disc = hn::Sub(rr, hn::Add(hn::Add(hn::Mul(lx, lx), hn::Mul(ly, ly)), hn::Mul(lz, lz)));
      const auto reach = hn::Not(hn::Lt(disc, zero));  // disc >= 0, or NaN as the scalar test
      if (hn::AllFalse(dd, reach)) {
        hn::Store(finf, dh, tl + c);
        continue;
      }
      const auto cc = hn::Sub(hn::Add(hn::Add(hn::Mul(fx, fx), hn::Mul(fy, fy)), hn::Mul(fz, fz)), rr);
      const auto q = hn::Add(b, hn::CopySign(hn::Sqrt(hn::Mul(a, disc)), b));
      const auto t0a = hn::IfThenElse(hn::Ne(q, zero), hn::Div(cc, q), zero), t1a = hn::Div(q, a);
      const auto swap = hn::Gt(t0a, t1a);
      // lanes that miss, and roots beyond float range or NaN (intersectSphere's narrowing;
      // Highway's DemoteTo saturates on some targets instead of giving inf): no t > 0
      const auto none = hn::Set(dd, -1.0), limit = hn::Set(dd, kSphereRootLimit);
      const auto r0 = hn::IfThenElse(swap, t1a, t0a), r1 = hn::IfThenElse(swap, t0a, t1a);
      const auto t0 = hn::DemoteTo(dh, hn::IfThenElse(hn::And(reach, hn::Lt(hn::Abs(r0), limit)), r0, none));
      const auto t1 = hn::DemoteTo(dh, hn::IfThenElse(hn::And(reach, hn::Lt(hn::Abs(r1), limit)), r1, none));
      hn::Store(hn::IfThenElse(hn::Gt(t0, fzero), t0, hn::IfThenElse(hn::Gt(t1, fzero), t1, finf)), dh, tl + c);
    }
    for (uint32_t m = live; m; m &= m - 1) {
      const int i = std::countr_zero(m);
      const float t = tl[i];
      if (!(t < kRayInf)) continue;
      if (kAnyHit) {
        if (t < tbest[i]) {
          occluded |= 1u << i;
          killLane(i);
        }
      } else if (t < tbest[i] || (t == tbest[i] && int32_t(p.id) < best[i])) {
        tbest[i] = t;
        tcull[i] = t * kSlabWiden + tpad[i];
        best[i] = int32_t(p.id);
      }
    }
  }

  // Triangle k of a leaf block of `cnt` primitives (see Bvh8::leafBlock) against every
  // live lane.
  HWY_INLINE void triangle(const float* blk, uint32_t cnt, uint32_t k, uint32_t primId) {
    const DF df;
    const DI di;
    constexpr size_t N = hn::MaxLanes(df);
    tc.triangles += std::popcount(live);
    const float* b = blk + k;
    const auto v0x = hn::Set(df, b[KX * cnt]), v0y = hn::Set(df, b[KY * cnt]), v0z = hn::Set(df, b[KZ * cnt]);
    const auto v1x = hn::Set(df, b[(3 + KX) * cnt]), v1y = hn::Set(df, b[(3 + KY) * cnt]),
               v1z = hn::Set(df, b[(3 + KZ) * cnt]);
    const auto v2x = hn::Set(df, b[(6 + KX) * cnt]), v2y = hn::Set(df, b[(6 + KY) * cnt]),
               v2z = hn::Set(df, b[(6 + KZ) * cnt]);
    const auto zero = hn::Zero(df);
    const auto id = hn::Set(di, int32_t(primId));
    for (size_t c = 0; c < size_t(kPacketSize); c += N) {
      if (((live >> c) & ((1u << N) - 1u)) == 0 && N < 32) continue;
      const auto ox = hn::Load(df, &rp.o[KX][c]), oy = hn::Load(df, &rp.o[KY][c]),
                 oz = hn::Load(df, &rp.o[KZ][c]);
      const auto vsx = hn::Load(df, &sx[c]), vsy = hn::Load(df, &sy[c]), vsz = hn::Load(df, &sz[c]);
      // vertices relative to the origin, sheared
      const auto az0 = hn::Sub(v0z, oz), bz0 = hn::Sub(v1z, oz), cz0 = hn::Sub(v2z, oz);
      const auto ax = hn::Sub(hn::Sub(v0x, ox), hn::Mul(vsx, az0));
      const auto ay = hn::Sub(hn::Sub(v0y, oy), hn::Mul(vsy, az0));
      const auto bx = hn::Sub(hn::Sub(v1x, ox), hn::Mul(vsx, bz0));
      const auto by = hn::Sub(hn::Sub(v1y, oy), hn::Mul(vsy, bz0));
      const auto cx = hn::Sub(hn::Sub(v2x, ox), hn::Mul(vsx, cz0));
      const auto cy = hn::Sub(hn::Sub(v2y, oy), hn::Mul(vsy, cz0));
      hn::Vec<DF> u, v, w;
      edgeFunctions(df, ax, ay, bx, by, cx, cy, hn::FirstN(df, N), u, v, w);
      const auto neg = hn::Or(hn::Or(u < zero, v < zero), w < zero);
      const auto pos = hn::Or(hn::Or(u > zero, v > zero), w > zero);
      const auto det = hn::Add(hn::Add(u, v), w);
      // most tests fail on the edge functions: skip the division then
      const auto inside = hn::AndNot(hn::And(neg, pos), det != zero);
      if (hn::AllFalse(df, inside)) continue;
      const auto tt = hn::Add(hn::Add(hn::Mul(u, hn::Mul(vsz, az0)), hn::Mul(v, hn::Mul(vsz, bz0))),
                              hn::Mul(w, hn::Mul(vsz, cz0)));
      const auto t = hn::Div(tt, det);
      const auto tb = hn::Load(df, &tbest[c]);
      auto ok = hn::And(inside, t > zero);
      if (kAnyHit) {
        ok = hn::And(ok, t < tb);
        if (hn::AllFalse(df, ok)) continue;
        for (uint32_t m = laneBits(df, ok); m; m &= m - 1) {
          const int lane = int(c) + std::countr_zero(m);
          occluded |= 1u << lane;
          killLane(lane);
        }
      } else {
        const auto bi = hn::Load(di, &best[c]);
        const auto better = hn::Or(t < tb, hn::And(t == tb, hn::RebindMask(df, id < bi)));
        ok = hn::And(ok, better);
        const auto nb = hn::IfThenElse(ok, t, tb);
        hn::Store(nb, df, &tbest[c]);
        hn::Store(hn::Add(hn::Mul(nb, hn::Set(df, kSlabWiden)), hn::Load(df, &tpad[c])), df, &tcull[c]);
        hn::Store(hn::IfThenElse(hn::RebindMask(di, ok), id, bi), di, &best[c]);
      }
    }
  }

  void leaf(uint32_t first, uint32_t count) {
    const float* blk = bvh.leafBlock(first);
    for (uint32_t k = 0; k < count; ++k) {
      uint32_t id;
      std::memcpy(&id, blk + 9 * count + k, sizeof(id));
      if (id >= nTri) sphere(bvh.prims()[first + k]);
      else triangle(blk, count, k, id);
      if (kAnyHit && live == 0) return;
    }
  }

  // Packet frustum: per axis the range of the live lanes' reciprocal directions and origins
  // (Reshetov, Soupikov and Hurley 2005, "Multi-level ray tracing algorithm"; Embree's
  // intersectCoherent). When every live lane's direction has the same sign on an axis, the
  // near and far planes of a box are the same for all of them, and interval bounds of the
  // lanes' slab distances follow from the corners: float subtraction and multiplication
  // are monotone in each argument (round to nearest is monotone), so
  //   min over lanes of fl(fl(near - o) * inv) >= min(fl(fl(near - oE) * invLo), fl(... * invHi))
  // with oE the origin bound that makes (near - o) smallest, and likewise for the far
  // plane. A box that any lane's own (Ize-widened) slab test accepts therefore passes the
  // frustum test computed in the same float operations: the frustum never culls a box a
  // lane would visit, and leaves test each live lane exactly, so hits do not change.
  float fInvLo[3], fInvHi[3], fOE[3], fOX[3];
  int nearOff[3], farOff[3];
  float maxCull = -1.0f;  // largest tcull of any live lane

  // false when some axis has directions of both signs (the per-lane path handles those)
  bool makeFrustum() {
    const DF df;
    constexpr size_t N = hn::MaxLanes(df);
    const auto inf = hn::Set(df, kRayInf), ninf = hn::Set(df, -kRayInf);
    for (int a = 0; a < 3; ++a) {
      auto ilo = inf, ihi = ninf, olo = inf, ohi = ninf;
      for (size_t c = 0; c < size_t(kPacketSize); c += N) {
        const auto on = laneMask(live, c);
        const auto iv = hn::Load(df, &inv[a][c]), o = hn::Load(df, &rp.o[a][c]);
        ilo = hn::Min(ilo, hn::IfThenElse(on, iv, inf));
        ihi = hn::Max(ihi, hn::IfThenElse(on, iv, ninf));
        olo = hn::Min(olo, hn::IfThenElse(on, o, inf));
        ohi = hn::Max(ohi, hn::IfThenElse(on, o, ninf));
      }
      const float lo = hn::GetLane(hn::MinOfLanes(df, ilo)), hi = hn::GetLane(hn::MaxOfLanes(df, ihi));
      if (!(lo > 0.0f) && !(hi < 0.0f)) return false;
      const bool pos = lo > 0.0f;
      const float omin = hn::GetLane(hn::MinOfLanes(df, olo)), omax = hn::GetLane(hn::MaxOfLanes(df, ohi));
      fInvLo[a] = lo;
      fInvHi[a] = hi;
      fOE[a] = pos ? omax : omin;
      fOX[a] = pos ? omin : omax;
      nearOff[a] = (2 * a + (pos ? 0 : 1)) * 8;  // Bvh8Node: loX, hiX, loY, hiY, loZ, hiZ
      farOff[a] = (2 * a + (pos ? 1 : 0)) * 8;
    }
    return true;
  }


  // Whether any live lane's own slab test (as in run()) accepts child ch of nd: the
  // frustum admits boxes between the rays, so a leaf is tested lane by lane first.
  HWY_INLINE bool lanesHitChild(const Bvh8Node& nd, int ch) const {
    const DF df;
    constexpr size_t N = hn::MaxLanes(df);
    const auto lox = hn::Set(df, nd.loX[ch]), hix = hn::Set(df, nd.hiX[ch]);
    const auto loy = hn::Set(df, nd.loY[ch]), hiy = hn::Set(df, nd.hiY[ch]);
    const auto loz = hn::Set(df, nd.loZ[ch]), hiz = hn::Set(df, nd.hiZ[ch]);
    const auto zero = hn::Zero(df);
    const auto widen = hn::Set(df, kSlabWiden);
    for (size_t c = 0; c < size_t(kPacketSize); c += N) {
      const auto ix = hn::Load(df, &inv[0][c]), iy = hn::Load(df, &inv[1][c]), iz = hn::Load(df, &inv[2][c]);
      const auto ox = hn::Load(df, &rp.o[0][c]), oy = hn::Load(df, &rp.o[1][c]), oz = hn::Load(df, &rp.o[2][c]);
      const auto t0x = hn::Mul(hn::Sub(lox, ox), ix), t1x = hn::Mul(hn::Sub(hix, ox), ix);
      const auto t0y = hn::Mul(hn::Sub(loy, oy), iy), t1y = hn::Mul(hn::Sub(hiy, oy), iy);
      const auto t0z = hn::Mul(hn::Sub(loz, oz), iz), t1z = hn::Mul(hn::Sub(hiz, oz), iz);
      const auto tn = hn::Max(hn::Max(hn::Min(t0x, t1x), hn::Min(t0y, t1y)), hn::Max(hn::Min(t0z, t1z), zero));
      const auto tfBox =
          hn::Mul(hn::Min(hn::Min(hn::Max(t0x, t1x), hn::Max(t0y, t1y)), hn::Max(t0z, t1z)), widen);
      const auto tf = hn::Min(tfBox, hn::Load(df, &tcull[c]));
      if (!hn::AllFalse(df, tn <= tf)) return true;
    }
    return false;
  }

  void updateMaxCull() {
    const DF df;
    constexpr size_t N = hn::MaxLanes(df);
    auto m = hn::Set(df, -1.0f);
    for (size_t c = 0; c < size_t(kPacketSize); c += N) m = hn::Max(m, hn::Load(df, &tcull[c]));
    maxCull = hn::GetLane(hn::MaxOfLanes(df, m));
  }


  // Frustum traversal: one 8-lane interval test per node (all children at once), nearest
  // child next, the others pushed far to near; leaves test every live lane.
  void runFrustum() {
    using D8 = hn::CappedTag<float, 8>;
    const D8 d8;
    constexpr size_t N8 = hn::MaxLanes(d8);
    const Bvh8Node* nodes = bvh.nodes().data();
    StackEntry stack[kTraversalStack];
    int sp = 0;
    const auto zero = hn::Zero(d8);
    const auto widen = hn::Set(d8, kSlabWiden);
    uint64_t visits = 0;
    updateMaxCull();
    uint32_t cur = 0, curCount = 0;
    while (true) {
      if (curCount > 0) {
        const uint32_t before = live;
        leaf(cur, curCount);
        if (kAnyHit) {
          if (live == 0) break;
          if (live != before) makeFrustum();
        }
        updateMaxCull();
      } else {
        const Bvh8Node& nd = nodes[cur];
        const float* base = reinterpret_cast<const float*>(&nd);
        visits += std::popcount(live);
        alignas(32) float tnear[8];
        uint32_t mask = 0;
        const auto tc8 = hn::Set(d8, maxCull);
        for (size_t c = 0; c < 8; c += N8) {
          if (c >= nd.numChildren) break;
          auto tn = zero, tf = hn::Set(d8, kRayInf);
          for (int a = 0; a < 3; ++a) {
            const auto ilo = hn::Set(d8, fInvLo[a]), ihi = hn::Set(d8, fInvHi[a]);
            const auto xn = hn::Sub(hn::Load(d8, base + nearOff[a] + c), hn::Set(d8, fOE[a]));
            const auto xf = hn::Sub(hn::Load(d8, base + farOff[a] + c), hn::Set(d8, fOX[a]));
            tn = hn::Max(tn, hn::Min(hn::Mul(xn, ilo), hn::Mul(xn, ihi)));
            tf = hn::Min(tf, hn::Max(hn::Mul(xf, ilo), hn::Mul(xf, ihi)));
          }
          tf = hn::Min(hn::Mul(tf, widen), tc8);
          const auto m = hn::And(tn <= tf, hn::FirstN(d8, nd.numChildren - c));
          hn::Store(tn, d8, tnear + c);
          alignas(8) uint8_t bits[8] = {0};
          hn::StoreMaskBits(d8, m, bits);
          mask |= uint32_t(bits[0]) << c;
        }
        if (kAnyHit) {  // no order needed; leaves at once
          bool next = false;
          for (; mask; mask &= mask - 1) {
            const int ch = std::countr_zero(mask);
            if (nd.count[ch] > 0) {
              if (kLaneLeafTest && !lanesHitChild(nd, ch)) continue;
              const uint32_t before = live;
              leaf(nd.child[ch], nd.count[ch]);
              if (live == 0) break;
              if (live != before) makeFrustum();
            } else if (kLaneInnerTest && !lanesHitChild(nd, ch)) {
              continue;
            } else if (!next) {
              cur = nd.child[ch];
              curCount = 0;
              next = true;
            } else {
              prefetchEntry(bvh, nd.child[ch], 0);
              stack[sp++] = {nd.child[ch], 0, 0.0f};
            }
          }
          if (live == 0) break;
          if (next) continue;
        } else {
          if (kLaneLeafTest)
            for (uint32_t m = mask; m; m &= m - 1) {
              const int ch = std::countr_zero(m);
              if ((kLaneInnerTest || nd.count[ch] > 0) && !lanesHitChild(nd, ch)) mask &= ~(1u << ch);
            }
        }
        if (!kAnyHit && mask) {
          descendNearest(bvh, nd, mask, tnear, stack, sp, cur, curCount);
          continue;
        }
      }
      bool popped = false;
      while (sp > 0) {
        const StackEntry e = stack[--sp];
        if (e.tnear > maxCull) continue;
        cur = e.ref;
        curCount = e.count;
        popped = true;
        break;
      }
      if (!popped) break;
    }
    tc.nodes += visits;
  }

  void trace() {
    if (makeFrustum()) runFrustum();
    else run();
  }

  void run() {
    const DF df;
    constexpr size_t N = hn::MaxLanes(df);
    const Bvh8Node* nodes = bvh.nodes().data();
    StackEntry stack[kTraversalStack];
    int sp = 0;
    stack[sp++] = {0, 0, 0.0f};
    const auto zero = hn::Zero(df);
    const auto widen = hn::Set(df, kSlabWiden);
    const auto inf = hn::Set(df, kRayInf);
    uint64_t visits = 0;
    while (sp > 0) {
      const StackEntry e = stack[--sp];
      if (e.tnear > maxCullBound()) continue;  // every ray already has a closer hit
      if (e.count > 0) {
        leaf(e.ref, e.count);
        if (kAnyHit && live == 0) break;
        continue;
      }
      const Bvh8Node& nd = nodes[e.ref];
      visits += std::popcount(live);  // ray-node visits, as single rays count them
      // box test of every child against every live ray
      StackEntry hit[8];
      int nh = 0;
      for (int ch = 0; ch < nd.numChildren; ++ch) {
        const auto lox = hn::Set(df, nd.loX[ch]), hix = hn::Set(df, nd.hiX[ch]);
        const auto loy = hn::Set(df, nd.loY[ch]), hiy = hn::Set(df, nd.hiY[ch]);
        const auto loz = hn::Set(df, nd.loZ[ch]), hiz = hn::Set(df, nd.hiZ[ch]);
        auto nearest = inf;
        bool any = false;
        for (size_t c = 0; c < size_t(kPacketSize); c += N) {
          const auto ix = hn::Load(df, &inv[0][c]), iy = hn::Load(df, &inv[1][c]),
                     iz = hn::Load(df, &inv[2][c]);
          const auto ox = hn::Load(df, &rp.o[0][c]), oy = hn::Load(df, &rp.o[1][c]),
                     oz = hn::Load(df, &rp.o[2][c]);
          // (no +-0 direction components here: such packets go ray by ray, see packetAxis)
          const auto t0x = hn::Mul(hn::Sub(lox, ox), ix), t1x = hn::Mul(hn::Sub(hix, ox), ix);
          const auto t0y = hn::Mul(hn::Sub(loy, oy), iy), t1y = hn::Mul(hn::Sub(hiy, oy), iy);
          const auto t0z = hn::Mul(hn::Sub(loz, oz), iz), t1z = hn::Mul(hn::Sub(hiz, oz), iz);
          const auto tn = hn::Max(hn::Max(hn::Min(t0x, t1x), hn::Min(t0y, t1y)),
                                  hn::Max(hn::Min(t0z, t1z), zero));
          const auto tfBox = hn::Mul(hn::Min(hn::Min(hn::Max(t0x, t1x), hn::Max(t0y, t1y)),
                                             hn::Max(t0z, t1z)),
                                     widen);
          const auto tf = hn::Min(tfBox, hn::Load(df, &tcull[c]));
          const auto m = tn <= tf;
          if (!hn::AllFalse(df, m)) {
            any = true;
            if (kAnyHit) break;  // any ray is enough to visit; no order needed
            nearest = hn::Min(nearest, hn::IfThenElse(m, tn, inf));
          }
        }
        if (!any) continue;
        if (kAnyHit && nd.count[ch] > 0) {  // leaves at once (no stack round trip)
          leaf(nd.child[ch], nd.count[ch]);
          if (live == 0) break;
          continue;
        }
        hit[nh++] = {nd.child[ch], nd.count[ch], kAnyHit ? 0.0f : hn::GetLane(hn::MinOfLanes(df, nearest))};
      }
      if (kAnyHit && live == 0) break;
      // closest hit: push far to near (insertion sort by entry distance, descending); any
      // hit: in node order (Embree's traverseAnyHit does not sort either)
      for (int i = 1; i < nh && !kAnyHit; ++i) {
        const StackEntry x = hit[i];
        int j = i - 1;
        while (j >= 0 && hit[j].tnear < x.tnear) {
          hit[j + 1] = hit[j];
          --j;
        }
        hit[j + 1] = x;
      }
      for (int i = 0; i < nh; ++i) stack[sp++] = hit[i];
    }
    tc.nodes += visits;
  }
};

template <int KZ>
void intersectPacketKz(const Bvh8& bvh, const RayPacket& rp, uint32_t active, HitPacket& hp,
                       TraversalCounters& tc) {
  PacketTraverser<KZ, false> tr(bvh, rp, active, tc);
  tr.trace();
  for (int i = 0; i < kPacketSize; ++i) {
    const bool hit = ((active >> i) & 1) && tr.best[i] >= 0;
    hp.t[i] = hit ? tr.tbest[i] : kRayInf;
    hp.prim[i] = hit ? uint32_t(tr.best[i]) : kNoHit;
  }
}

template <int KZ>
uint32_t occludedPacketKz(const Bvh8& bvh, const RayPacket& rp, uint32_t active,
                          TraversalCounters& tc) {
  PacketTraverser<KZ, true> tr(bvh, rp, active, tc);
  tr.trace();
  return tr.occluded;
}

// A packet's lanes before traversal, in SIMD over the 16 lanes (the scalar loops over the
// lanes were 4% of a terrain shadow packet's time): `active` loses the lanes with a NaN/Inf
// origin or direction or a NaN tmax (finiteRay() by the floats' bits); the result is the
// live lanes' common dominant axis (dominantAxis()'s comparisons), or -1 when they
// disagree, when some live ray has a direction component of exactly +-0 (the single-ray
// slab test handles those), or when fewer than kMinPacketRays lanes are live: such
// packets go ray by ray.
int PacketLanesImpl(const RayPacket& rp, uint32_t& active, int minRays) {
  using DF = hn::CappedTag<float, kPacketSize>;
  const DF df;
  const hn::RebindToSigned<DF> di;
  constexpr size_t N = hn::MaxLanes(df);
  const auto expBits = hn::Set(di, 0x7f800000), absBits = hn::Set(di, 0x7fffffff);
  const auto zero = hn::Zero(df);
  uint32_t bad = 0, zeroDir = 0, axisX = 0, axisY = 0;
  for (size_t c = 0; c < size_t(kPacketSize); c += N) {
    auto nonFinite = hn::Gt(hn::And(hn::BitCast(di, hn::Load(df, &rp.tmax[c])), absBits), expBits);  // NaN
    for (int a = 0; a < 3; ++a) {
      nonFinite = hn::Or(nonFinite, hn::Eq(hn::And(hn::BitCast(di, hn::Load(df, &rp.o[a][c])), expBits), expBits));
      nonFinite = hn::Or(nonFinite, hn::Eq(hn::And(hn::BitCast(di, hn::Load(df, &rp.d[a][c])), expBits), expBits));
    }
    const auto dx = hn::Load(df, &rp.d[0][c]), dy = hn::Load(df, &rp.d[1][c]), dz = hn::Load(df, &rp.d[2][c]);
    const auto ax = hn::Abs(dx), ay = hn::Abs(dy), az = hn::Abs(dz);
    const auto isX = hn::And(hn::Ge(ax, ay), hn::Ge(ax, az));
    const auto isY = hn::AndNot(isX, hn::Ge(ay, az));
    bad |= laneBits(di, nonFinite) << c;
    zeroDir |= laneBits(df, hn::Or(hn::Or(hn::Eq(dx, zero), hn::Eq(dy, zero)), hn::Eq(dz, zero))) << c;
    axisX |= laneBits(df, isX) << c;
    axisY |= laneBits(df, isY) << c;
  }
  active &= ~bad;
  if ((active & zeroDir) || hwy::PopCount(active) < uint64_t(minRays)) return -1;
  const uint32_t inX = active & axisX, inY = active & axisY, inZ = active & ~(axisX | axisY);
  const int seen = int(inX != 0) + int(inY != 0) + int(inZ != 0);
  if (seen != 1) return -1;
  return inX ? 0 : (inY ? 1 : 2);
}

void IntersectPacketImpl(const Bvh8& bvh, const RayPacket& rp, uint32_t active, int kz,
                         HitPacket& hp, TraversalCounters& tc) {
  if (kz == 0) intersectPacketKz<0>(bvh, rp, active, hp, tc);
  else if (kz == 1) intersectPacketKz<1>(bvh, rp, active, hp, tc);
  else intersectPacketKz<2>(bvh, rp, active, hp, tc);
}

uint32_t OccludedPacketImpl(const Bvh8& bvh, const RayPacket& rp, uint32_t active, int kz,
                            TraversalCounters& tc) {
  if (kz == 0) return occludedPacketKz<0>(bvh, rp, active, tc);
  if (kz == 1) return occludedPacketKz<1>(bvh, rp, active, tc);
  return occludedPacketKz<2>(bvh, rp, active, tc);
}

// ---------------------------------------------------------------------------------------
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

template <bool kAnyHit, int KZ, bool kZero>
bool traceSingle(const Bvh8& bvh, const Ray1& ray, Hit1& hit, TraversalCounters& tc, LeafRef* lastLeaf) {
  using D8 = hn::CappedTag<float, 8>;
  const D8 d8;
  constexpr size_t N = hn::MaxLanes(d8);
  constexpr int KX = KZ == 2 ? 0 : KZ + 1;
  constexpr int KY = KX == 2 ? 0 : KX + 1;
  const Bvh8Node* nodes = bvh.nodes().data();
  const Shear sh = makeShear(ray.d);
  const float invS[3] = {slabInv(ray.d[0]), slabInv(ray.d[1]), slabInv(ray.d[2])};
  const auto ix = hn::Set(d8, invS[0]), iy = hn::Set(d8, invS[1]), iz = hn::Set(d8, invS[2]);
  const auto ox = hn::Set(d8, ray.o[0]), oy = hn::Set(d8, ray.o[1]), oz = hn::Set(d8, ray.o[2]);
  const auto zero = hn::Zero(d8);
  const auto widen = hn::Set(d8, kSlabWiden);
  const auto zx = hn::Set(d8, ray.d[0]) == zero, zy = hn::Set(d8, ray.d[1]) == zero,
             zz = hn::Set(d8, ray.d[2]) == zero;
  const auto rox = hn::Set(d8, ray.o[KX]), roy = hn::Set(d8, ray.o[KY]), roz = hn::Set(d8, ray.o[KZ]);
  const auto rsx = hn::Set(d8, sh.sx), rsy = hn::Set(d8, sh.sy), rsz = hn::Set(d8, sh.sz);
  uint64_t visits = 0;
  // The slack only matters against a finite bound: an any-hit ray with tmax = inf (toward a
  // directional light) culls nothing (inf * kSlabWiden + slack = inf), so it skips the setup.
  const float pad = kAnyHit && ray.tmax == kRayInf ? 0.0f : cullSlack(ray.o, ray.d, bvh.boundsLo(), bvh.boundsHi());
  // Rays without zero direction components take the near and far plane of each axis by the
  // direction's sign (Embree's nearX/farX): for a valid box (lo <= hi) the near distance is
  // bit for bit min((lo - o) inv, (hi - o) inv), and the far one is computed as
  // (far - o) * fl(inv * kSlabWiden): the same four roundings and widening factor as
  // fl(fl((far - o) * inv) * kSlabWiden), so it bounds the exact far distance as
  // conservatively (Ize 2013), with one multiplication less on the node's critical path.
  const auto iwx = hn::Set(d8, invS[0] * kSlabWiden), iwy = hn::Set(d8, invS[1] * kSlabWiden),
             iwz = hn::Set(d8, invS[2] * kSlabWiden);
  const int nearOff[3] = {ray.d[0] >= 0.0f ? 0 : 8, ray.d[1] >= 0.0f ? 16 : 24, ray.d[2] >= 0.0f ? 32 : 40};
  const int farOff[3] = {ray.d[0] >= 0.0f ? 8 : 0, ray.d[1] >= 0.0f ? 24 : 16, ray.d[2] >= 0.0f ? 40 : 32};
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
      uint32_t mask = 0;
      // culling against the best hit is widened like the far distance: a box entered at the
      // best hit's distance may hold a tie with a lower id (the entry is not rounded down)
      const auto tb = hn::Set(d8, lr.tbest * kSlabWiden + pad);
      for (size_t c = 0; c < 8; c += N) {
        if (c >= nd.numChildren) break;
        hn::Vec<D8> tn, tf;
        if constexpr (kZero) {
          auto a0 = zero, a1 = zero, b0 = zero, b1 = zero, c0 = zero, c1 = zero;
          slabAxis<kZero>(d8, hn::Load(d8, nd.loX + c), hn::Load(d8, nd.hiX + c), ox, ix, zx, a0, a1);
          slabAxis<kZero>(d8, hn::Load(d8, nd.loY + c), hn::Load(d8, nd.hiY + c), oy, iy, zy, b0, b1);
          slabAxis<kZero>(d8, hn::Load(d8, nd.loZ + c), hn::Load(d8, nd.hiZ + c), oz, iz, zz, c0, c1);
          tn = hn::Max(hn::Max(a0, b0), hn::Max(c0, zero));
          tf = hn::Min(hn::Mul(hn::Min(hn::Min(a1, b1), c1), widen), tb);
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
  return HWY_DYNAMIC_DISPATCH(OccludedPacketImpl)(bvh, rp, active, kz, tc);
}

void intersectRaysCoherent(const Bvh8& bvh, const Ray1* rays, Hit1* hits, size_t n, TraversalCounters& tc) {
  if (n < size_t(kMinCoherentRays) || bvh.empty()) {
    intersectRays(bvh, rays, hits, n, tc);
    return;
  }
  // buckets by direction octant and dominant axis, rays in batch order within each
  thread_local std::vector<uint32_t> order, rest;
  thread_local std::vector<uint8_t> keys;
  thread_local std::vector<Ray1> restRays;
  thread_local std::vector<Hit1> restHits;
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
  RayPacket rp;
  HitPacket hp;
  for (int b = 0; b < 24; ++b) {
    if (count[b] < uint32_t(kMinCoherentRays)) {
      rest.insert(rest.end(), order.begin() + start[b], order.begin() + start[b + 1]);
      continue;
    }
    for (uint32_t c = start[b]; c < start[b + 1]; c += kPacketSize) {
      const uint32_t m = std::min<uint32_t>(kPacketSize, start[b + 1] - c);
      for (uint32_t i = 0; i < uint32_t(kPacketSize); ++i) {
        const Ray1& r = rays[order[c + std::min(i, m - 1)]];  // unused lanes: a copy of the last ray
        for (int a = 0; a < 3; ++a) {
          rp.o[a][i] = r.o[a];
          rp.d[a][i] = r.d[a];
        }
        rp.tmax[i] = r.tmax;
      }
      intersectPacket(bvh, rp, (1u << m) - 1u, hp, tc);
      for (uint32_t i = 0; i < m; ++i) hits[order[c + i]] = Hit1{hp.t[i], hp.prim[i]};
    }
  }
  if (rest.empty()) return;
  restRays.resize(rest.size());
  restHits.resize(rest.size());
  for (size_t i = 0; i < rest.size(); ++i) restRays[i] = rays[rest[i]];
  intersectRays(bvh, restRays.data(), restHits.data(), rest.size(), tc);
  for (size_t i = 0; i < rest.size(); ++i) hits[rest[i]] = restHits[i];
}

}  // namespace tegel
#endif  // HWY_ONCE

// Packet traversal (traverse.h intersectPacket / occludedPacket): kPacketSize rays across
// the lanes of one vector, a frustum walk with lane-by-lane leaf tests, and the SIMD lane
// check that picks the packet's dominant axis. Per-target header (Highway's -inl.h
// pattern): include it after hwy/highway.h inside a foreach_target translation unit
// (raytrace/traverse_simd.cpp).
#if defined(TEGEL_RAYTRACE_PACKET_TRAVERSE_INL_H_) == defined(HWY_TARGET_TOGGLE)
#ifdef TEGEL_RAYTRACE_PACKET_TRAVERSE_INL_H_
#undef TEGEL_RAYTRACE_PACKET_TRAVERSE_INL_H_
#else
#define TEGEL_RAYTRACE_PACKET_TRAVERSE_INL_H_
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

}  // namespace HWY_NAMESPACE
}  // namespace tegel
HWY_AFTER_NAMESPACE();

#endif  // TEGEL_RAYTRACE_PACKET_TRAVERSE_INL_H_

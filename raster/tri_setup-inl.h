// Triangle setup of the tile rasterizer (raster/tile_raster-inl.h): integer edge functions
// with the fill rule's bias, the pixel bounding box of the covered samples and the q = 1/w
// depth plane, once per binned triangle and sample offset. setupTriangle is the scalar
// reference (rasterTileScalar uses it); setupBatch computes the same values bit for bit for
// kSetupBatch triangles at once in double lanes. Conventions: raster_internal.h.
// Per-target header (Highway's -inl.h pattern): include it after hwy/highway.h inside a
// foreach_target translation unit (raster/raster_simd.cpp).
#if defined(TEGEL_RASTER_TRI_SETUP_INL_H_) == defined(HWY_TARGET_TOGGLE)
#ifdef TEGEL_RASTER_TRI_SETUP_INL_H_
#undef TEGEL_RASTER_TRI_SETUP_INL_H_
#else
#define TEGEL_RASTER_TRI_SETUP_INL_H_
#endif
#ifndef TEGEL_CORE_HWY_POLICY_H_
#error "include core/hwy_policy.h first in the translation unit (the Highway target policy)"
#endif

#include <hwy/highway.h>

#include "raster/raster_internal.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>


#ifndef TEGEL_RASTER_SETUP_ONCE
#define TEGEL_RASTER_SETUP_ONCE
namespace tegel::raster {

// Per-triangle setup shared by the SIMD and scalar paths (scalar, exact integer edges).
struct TriSetup {
  int64_t a[3], b[3], c[3];  // edge k: E = a*X + b*Y + c (fixed units, bias folded into c)
  bool small = false;        // partial blocks can be evaluated in int32 lanes
  int pxMin, pxMax, pyMin, pyMax;  // pixels whose sample may be covered (unclamped)
  float qa, qb, qc;          // q at pixel (i, j) = qc + (qa * (i - pxMin) + qb * (j - pyMin))
  float qMin, qMax;
  uint32_t tri;
};

// Sets up binned triangle `c` for sample offset (sx, sy). Returns false if no sample
// position can be covered (zero area or empty sample bounding box).
HWY_INLINE bool setupTriangle(const TileRasterJob& job, const BinnedTri& c, TriSetup& s) {
  int32_t x[3], y[3];
  float q[3];
  for (int k = 0; k < 3; ++k) { x[k] = c.x[k]; y[k] = c.y[k]; q[k] = c.q[k]; }
  s.tri = c.tri;
  int64_t area2 = int64_t(x[1] - x[0]) * (y[2] - y[0]) - int64_t(x[2] - x[0]) * (y[1] - y[0]);
  if (area2 == 0) return false;
  if (area2 < 0) {  // orient so that the inside is positive (both faces render)
    std::swap(x[1], x[2]); std::swap(y[1], y[2]); std::swap(q[1], q[2]);
    area2 = -area2;
  }
  // sample bounding box: pixel i is a candidate if its sample 256 i + 128 + sx is in range
  const int32_t xmin = std::min({x[0], x[1], x[2]}), xmax = std::max({x[0], x[1], x[2]});
  const int32_t ymin = std::min({y[0], y[1], y[2]}), ymax = std::max({y[0], y[1], y[2]});
  const int64_t ox = kHalfPixel + job.sampleX, oy = kHalfPixel + job.sampleY;
  s.pxMin = int(floorDiv(xmin - ox + kSubPixel - 1, kSubPixel));
  s.pxMax = int(floorDiv(xmax - ox, kSubPixel));
  s.pyMin = int(floorDiv(ymin - oy + kSubPixel - 1, kSubPixel));
  s.pyMax = int(floorDiv(ymax - oy, kSubPixel));
  if (s.pxMin > s.pxMax || s.pyMin > s.pyMax) return false;
  // edges (1,2), (2,0), (0,1): E_ab = A (X - Xa) + B (Y - Ya), A = Ya - Yb, B = Xb - Xa
  int64_t extent = 0;
  for (int k = 0; k < 3; ++k) {
    const int a = (k + 1) % 3, b = (k + 2) % 3;
    const int64_t A = int64_t(y[a]) - y[b], B = int64_t(x[b]) - x[a];
    const bool topLeft = A > 0 || (A == 0 && B > 0);
    s.a[k] = A;
    s.b[k] = B;
    s.c[k] = -(A * x[a] + B * y[a]) - (topLeft ? 0 : 1);
    extent = std::max(extent, (A < 0 ? -A : A) + (B < 0 ? -B : B));
  }
  s.small = extent <= kSmallEdge;
  // depth plane q = 1/w, solved in double from the snapped positions, stored relative to
  // the sample of pixel (pxMin, pyMin) so that every pixel's value is a function of the
  // triangle and the pixel alone (independent of tile and block boundaries)
  const double x0 = x[0] / double(kSubPixel), y0 = y[0] / double(kSubPixel);
  const double d1x = (x[1] - x[0]) / double(kSubPixel), d1y = (y[1] - y[0]) / double(kSubPixel);
  const double d2x = (x[2] - x[0]) / double(kSubPixel), d2y = (y[2] - y[0]) / double(kSubPixel);
  const double det = d1x * d2y - d2x * d1y;
  const double dq1 = double(q[1]) - q[0], dq2 = double(q[2]) - q[0];
  const double qa = (dq1 * d2y - dq2 * d1y) / det, qb = (dq2 * d1x - dq1 * d2x) / det;
  const double sx = s.pxMin + 0.5 + job.sampleX / double(kSubPixel);
  const double sy = s.pyMin + 0.5 + job.sampleY / double(kSubPixel);
  s.qa = float(qa);
  s.qb = float(qb);
  s.qc = float(q[0] + qa * (sx - x0) + qb * (sy - y0));
  s.qMin = std::min({q[0], q[1], q[2]});
  s.qMax = std::max({q[0], q[1], q[2]});
  return true;
}

HWY_INLINE float evalDepth(const TriSetup& s, int i, int j) {
  const float v = s.qc + (s.qa * float(i - s.pxMin) + s.qb * float(j - s.pyMin));
  return std::min(s.qMax, std::max(s.qMin, v));
}

}  // namespace tegel::raster
#endif  // TEGEL_RASTER_SETUP_ONCE

HWY_BEFORE_NAMESPACE();
namespace tegel::raster {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

// Setup of up to kSetupBatch binned triangles at once, triangle-parallel in double lanes
// (as Masked Occlusion Culling sets up 16 triangles per SIMD pass): every value equals the
// scalar setupTriangle's bit for bit. Integer terms are exact in double (|E| < 2^51, see
// raster_internal.h), the depth plane repeats the scalar double operations in the same
// order, and floorDiv by 256 is an arithmetic shift. ok[i] == 0 where setupTriangle
// returns false.
constexpr size_t kSetupBatch = 16;
struct SetupBatch {
  alignas(64) int64_t a[3][kSetupBatch], b[3][kSetupBatch], c[3][kSetupBatch];
  alignas(64) int32_t pxMin[kSetupBatch], pxMax[kSetupBatch], pyMin[kSetupBatch], pyMax[kSetupBatch];
  alignas(64) int32_t ok[kSetupBatch], small[kSetupBatch];
  alignas(64) float qa[kSetupBatch], qb[kSetupBatch], qc[kSetupBatch], qMin[kSetupBatch], qMax[kSetupBatch];
  alignas(64) uint32_t tri[kSetupBatch];
};

HWY_INLINE void setupBatch(const TileRasterJob& job, const BinnedTri* tris, size_t count, SetupBatch& sb) {
  static_assert(sizeof(BinnedTri) == 10 * sizeof(int32_t), "BinnedTri: 10 words");
  const hn::ScalableTag<double> dd;
  const hn::Rebind<int32_t, decltype(dd)> d32;
  const hn::Rebind<float, decltype(dd)> df32;
  const hn::RebindToSigned<decltype(dd)> d64;
  const size_t N = hn::Lanes(dd);
  const int32_t* words = reinterpret_cast<const int32_t*>(tris);
  const float* fwords = reinterpret_cast<const float*>(tris);
  const auto inv = hn::Set(dd, 1.0 / kSubPixel);
  const auto ox = hn::Set(d32, kHalfPixel + job.sampleX - kSubPixel + 1);
  const auto oxHi = hn::Set(d32, kHalfPixel + job.sampleX);
  const auto oy = hn::Set(d32, kHalfPixel + job.sampleY - kSubPixel + 1);
  const auto oyHi = hn::Set(d32, kHalfPixel + job.sampleY);
  const auto zero32 = hn::Zero(d32), one32 = hn::Set(d32, 1);
  const auto sampleDx = hn::Set(dd, job.sampleX / double(kSubPixel));
  const auto sampleDy = hn::Set(dd, job.sampleY / double(kSubPixel));
  const auto half = hn::Set(dd, 0.5);
  const auto smallEdge = hn::Set(d32, int32_t(kSmallEdge));
  const auto lane = hn::Mul(hn::Iota(d32, 0), hn::Set(d32, 10));
  for (size_t i = 0; i < count; i += N) {
    const auto idx = hn::Add(lane, hn::Set(d32, int32_t(10 * i)));
    // lanes past count re-read entry 0 (valid memory); their results are never used
    const auto live = hn::Lt(hn::Iota(d32, 0), hn::Set(d32, int32_t(count - i)));
    const auto at = hn::IfThenElseZero(live, idx);
    auto x0 = hn::GatherIndex(d32, words, at), x1 = hn::GatherIndex(d32, words + 1, at),
         x2 = hn::GatherIndex(d32, words + 2, at);
    auto y0 = hn::GatherIndex(d32, words + 3, at), y1 = hn::GatherIndex(d32, words + 4, at),
         y2 = hn::GatherIndex(d32, words + 5, at);
    auto q0 = hn::GatherIndex(df32, fwords + 6, at), q1 = hn::GatherIndex(df32, fwords + 7, at),
         q2 = hn::GatherIndex(df32, fwords + 8, at);
    const auto tri = hn::GatherIndex(d32, words + 9, at);
    // area2 (exact in double), orientation: swap vertices 1 and 2 where negative
    const auto area2 = hn::Sub(hn::Mul(hn::PromoteTo(dd, hn::Sub(x1, x0)), hn::PromoteTo(dd, hn::Sub(y2, y0))),
                               hn::Mul(hn::PromoteTo(dd, hn::Sub(x2, x0)), hn::PromoteTo(dd, hn::Sub(y1, y0))));
    // masks in 32-bit lanes: the float demotion of an integer-valued area keeps its sign and
    // whether it is zero
    const auto area2f = hn::DemoteTo(df32, area2);
    const auto negF = hn::Lt(area2f, hn::Zero(df32));
    const auto neg = hn::RebindMask(d32, negF);
    {
      const auto tx = x1, ty = y1;
      x1 = hn::IfThenElse(neg, x2, x1); x2 = hn::IfThenElse(neg, tx, x2);
      y1 = hn::IfThenElse(neg, y2, y1); y2 = hn::IfThenElse(neg, ty, y2);
      const auto tq = q1;
      q1 = hn::IfThenElse(negF, q2, q1); q2 = hn::IfThenElse(negF, tq, q2);
    }
    const auto xmin = hn::Min(x0, hn::Min(x1, x2)), xmax = hn::Max(x0, hn::Max(x1, x2));
    const auto ymin = hn::Min(y0, hn::Min(y1, y2)), ymax = hn::Max(y0, hn::Max(y1, y2));
    const auto pxMin = hn::ShiftRight<kSubBits>(hn::Sub(xmin, ox));
    const auto pxMax = hn::ShiftRight<kSubBits>(hn::Sub(xmax, oxHi));
    const auto pyMin = hn::ShiftRight<kSubBits>(hn::Sub(ymin, oy));
    const auto pyMax = hn::ShiftRight<kSubBits>(hn::Sub(ymax, oyHi));
    const auto nonzero = hn::RebindMask(d32, hn::Ne(area2f, hn::Zero(df32)));
    const auto ok = hn::AndNot(hn::Or(hn::Gt(pxMin, pxMax), hn::Gt(pyMin, pyMax)), nonzero);
    hn::Store(hn::IfThenElseZero(ok, one32), d32, sb.ok + i);
    hn::Store(pxMin, d32, sb.pxMin + i);
    hn::Store(pxMax, d32, sb.pxMax + i);
    hn::Store(pyMin, d32, sb.pyMin + i);
    hn::Store(pyMax, d32, sb.pyMax + i);
    hn::Store(tri, d32, reinterpret_cast<int32_t*>(sb.tri) + i);
    // edges (1,2), (2,0), (0,1)
    const decltype(x0) xs[3] = {x0, x1, x2}, ys[3] = {y0, y1, y2};
    auto extent = zero32;
    for (int k = 0; k < 3; ++k) {
      const int a = (k + 1) % 3, b = (k + 2) % 3;
      const auto A = hn::Sub(ys[a], ys[b]), B = hn::Sub(xs[b], xs[a]);
      const auto topLeft = hn::Or(hn::Gt(A, zero32), hn::And(hn::Eq(A, zero32), hn::Gt(B, zero32)));
      const auto bias = hn::PromoteTo(dd, hn::IfThenZeroElse(topLeft, one32));
      const auto Ad = hn::PromoteTo(dd, A), Bd = hn::PromoteTo(dd, B);
      const auto c = hn::Sub(hn::Neg(hn::Add(hn::Mul(Ad, hn::PromoteTo(dd, xs[a])), hn::Mul(Bd, hn::PromoteTo(dd, ys[a])))), bias);
      hn::Store(hn::PromoteTo(d64, A), d64, sb.a[k] + i);
      hn::Store(hn::PromoteTo(d64, B), d64, sb.b[k] + i);
      hn::Store(hn::ConvertTo(d64, c), d64, sb.c[k] + i);
      extent = hn::Max(extent, hn::Add(hn::Abs(A), hn::Abs(B)));
    }
    hn::Store(hn::IfThenZeroElse(hn::Gt(extent, smallEdge), one32), d32, sb.small + i);
    // depth plane, the scalar operations in the same order
    const auto xd0 = hn::Mul(hn::PromoteTo(dd, x0), inv), yd0 = hn::Mul(hn::PromoteTo(dd, y0), inv);
    const auto d1x = hn::Mul(hn::PromoteTo(dd, hn::Sub(x1, x0)), inv), d1y = hn::Mul(hn::PromoteTo(dd, hn::Sub(y1, y0)), inv);
    const auto d2x = hn::Mul(hn::PromoteTo(dd, hn::Sub(x2, x0)), inv), d2y = hn::Mul(hn::PromoteTo(dd, hn::Sub(y2, y0)), inv);
    const auto det = hn::Sub(hn::Mul(d1x, d2y), hn::Mul(d2x, d1y));
    const auto qd0 = hn::PromoteTo(dd, q0);
    const auto dq1 = hn::Sub(hn::PromoteTo(dd, q1), qd0), dq2 = hn::Sub(hn::PromoteTo(dd, q2), qd0);
    // zero-area lanes divide by zero; they are not ok and never read
    const auto detSafe = hn::IfThenElse(hn::Eq(det, hn::Zero(dd)), hn::Set(dd, 1.0), det);
    const auto qa = hn::Div(hn::Sub(hn::Mul(dq1, d2y), hn::Mul(dq2, d1y)), detSafe);
    const auto qb = hn::Div(hn::Sub(hn::Mul(dq2, d1x), hn::Mul(dq1, d2x)), detSafe);
    const auto sx = hn::Add(hn::Add(hn::PromoteTo(dd, pxMin), half), sampleDx);
    const auto sy = hn::Add(hn::Add(hn::PromoteTo(dd, pyMin), half), sampleDy);
    const auto qc = hn::Add(hn::Add(qd0, hn::Mul(qa, hn::Sub(sx, xd0))), hn::Mul(qb, hn::Sub(sy, yd0)));
    hn::Store(hn::DemoteTo(df32, qa), df32, sb.qa + i);
    hn::Store(hn::DemoteTo(df32, qb), df32, sb.qb + i);
    hn::Store(hn::DemoteTo(df32, qc), df32, sb.qc + i);
    hn::Store(hn::Min(q0, hn::Min(q1, q2)), df32, sb.qMin + i);
    hn::Store(hn::Max(q0, hn::Max(q1, q2)), df32, sb.qMax + i);
  }
}

}  // namespace HWY_NAMESPACE
}  // namespace tegel::raster
HWY_AFTER_NAMESPACE();

#endif  // TEGEL_RASTER_TRI_SETUP_INL_H_

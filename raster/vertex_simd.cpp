// SIMD vertex stage of the raster backend (frontend.h): world positions made camera-relative
// (double, then float) and projected to raster space in one pass over the vertices, snapped
// to the fixed-point grid and flagged for clipping (conventions in raster_internal.h),
// written once against Highway descriptors and compiled for every x86 target with runtime
// dispatch.
#include "core/hwy_policy.h"

#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "raster/vertex_simd.cpp"
#include <hwy/foreach_target.h>  // IWYU pragma: keep
#include <hwy/highway.h>

#include "raster/frontend.h"

#include <algorithm>
#include <cstring>
#include <limits>

HWY_BEFORE_NAMESPACE();
namespace tegel::raster {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

void VertexStageImpl(const VertexJob& job) {
  // double lanes for the camera-relative subtraction, float lanes of the same count for the
  // projection (the loads of 24 bytes per vertex, not the arithmetic, bound this loop)
  const hn::ScalableTag<double> dd;
  const hn::Rebind<float, decltype(dd)> df;
  const hn::Rebind<int32_t, decltype(dd)> di;
  const size_t N = hn::Lanes(dd);
  const auto ex = hn::Set(dd, job.eye[0]), ey = hn::Set(dd, job.eye[1]), ez = hn::Set(dd, job.eye[2]);
  const auto r0 = hn::Set(df, job.right[0]), r1 = hn::Set(df, job.right[1]), r2 = hn::Set(df, job.right[2]);
  const auto u0 = hn::Set(df, job.up[0]), u1 = hn::Set(df, job.up[1]), u2 = hn::Set(df, job.up[2]);
  const auto f0 = hn::Set(df, job.forward[0]), f1 = hn::Set(df, job.forward[1]),
             f2 = hn::Set(df, job.forward[2]);
  const auto halfW = hn::Set(df, job.halfW), halfH = hn::Set(df, job.halfH);
  const auto kx = hn::Set(df, job.kx), ky = hn::Set(df, job.ky);
  const auto nearW = hn::Set(df, job.nearW), one = hn::Set(df, 1.0f);
  const auto guard = hn::Set(df, float(kGuardBand)), sub = hn::Set(df, float(kSubPixel));
  const auto inf = hn::Set(df, std::numeric_limits<float>::infinity());
  // p - eye rounded to float; a difference that float overflows (|d| >= 0x1.ffffffp127,
  // which rounds to infinity) or NaN becomes NaN, so the vertex is kInvalid on every target
  // (the scalar target's DemoteTo would clamp it to the largest float instead)
  const auto overflow = hn::Set(dd, 0x1.ffffffp127);
  const auto nan = hn::Set(dd, std::numeric_limits<double>::quiet_NaN());
  auto relative = [&](hn::Vec<decltype(dd)> p, hn::Vec<decltype(dd)> e) HWY_ATTR {
    const auto d = hn::Sub(p, e);
    return hn::DemoteTo(df, hn::IfThenElse(hn::Lt(hn::Abs(d), overflow), d, nan));
  };
  constexpr size_t kMax = HWY_MAX_BYTES / sizeof(double);  // most double lanes of any target
  alignas(64) float cx[kMax], cy[kMax], cz[kMax];
  alignas(64) int32_t tail[4 * kMax];
  for (size_t i = job.begin; i < job.end; i += N) {
    const size_t n = std::min(N, job.end - i);
    // camera-relative position: double subtraction, then float (the precision contract)
    hn::Vec<decltype(dd)> wx, wy, wz;
    if (n == N) {
      wx = hn::LoadU(dd, job.wx + i); wy = hn::LoadU(dd, job.wy + i); wz = hn::LoadU(dd, job.wz + i);
    } else {
      alignas(64) double tx[kMax] = {}, ty[kMax] = {}, tz[kMax] = {};
      std::memcpy(tx, job.wx + i, n * 8); std::memcpy(ty, job.wy + i, n * 8); std::memcpy(tz, job.wz + i, n * 8);
      wx = hn::Load(dd, tx); wy = hn::Load(dd, ty); wz = hn::Load(dd, tz);
    }
    const auto px = relative(wx, ex), py = relative(wy, ey), pz = relative(wz, ez);
    if (job.attr) {  // into the resolve records
      hn::Store(px, df, cx); hn::Store(py, df, cy); hn::Store(pz, df, cz);
      float* a = job.attr + i * kAttrStride;
      for (size_t k = 0; k < n; ++k) {
        a[k * kAttrStride + 0] = cx[k];
        a[k * kAttrStride + 1] = cy[k];
        a[k * kAttrStride + 2] = cz[k];
      }
    }
    // view coordinates (separate multiplies and adds: the same result on every target)
    const auto vx = hn::Add(hn::Add(hn::Mul(px, r0), hn::Mul(py, r1)), hn::Mul(pz, r2));
    const auto vy = hn::Add(hn::Add(hn::Mul(px, u0), hn::Mul(py, u1)), hn::Mul(pz, u2));
    const auto w = hn::Add(hn::Add(hn::Mul(px, f0), hn::Mul(py, f1)), hn::Mul(pz, f2));
    const auto q = hn::Div(one, w);
    const auto x = hn::Add(halfW, hn::Mul(hn::Mul(kx, vx), q));
    const auto y = hn::Sub(halfH, hn::Mul(hn::Mul(ky, vy), q));
    // flags: comparisons are false for NaN, so "not inside" catches it
    const auto finite = hn::And(hn::Lt(hn::Abs(px), inf), hn::And(hn::Lt(hn::Abs(py), inf), hn::Lt(hn::Abs(pz), inf)));
    const auto inNear = hn::Gt(w, nearW);
    auto flags = hn::IfThenZeroElse(hn::RebindMask(di, inNear), hn::Set(di, int32_t(kOutNear)));
    flags = hn::Or(flags, hn::IfThenZeroElse(hn::RebindMask(di, hn::Ge(x, hn::Neg(guard))), hn::Set(di, int32_t(kOutLeft))));
    flags = hn::Or(flags, hn::IfThenZeroElse(hn::RebindMask(di, hn::Le(x, guard)), hn::Set(di, int32_t(kOutRight))));
    flags = hn::Or(flags, hn::IfThenZeroElse(hn::RebindMask(di, hn::Ge(y, hn::Neg(guard))), hn::Set(di, int32_t(kOutTop))));
    flags = hn::Or(flags, hn::IfThenZeroElse(hn::RebindMask(di, hn::Le(y, guard)), hn::Set(di, int32_t(kOutBottom))));
    flags = hn::Or(flags, hn::IfThenZeroElse(hn::RebindMask(di, finite), hn::Set(di, int32_t(kInvalid | kOutAny))));
    // snap; out-of-range lanes are flagged, zero them so conversions stay defined
    const auto ok = hn::Eq(flags, hn::Zero(di));
    const auto okf = hn::RebindMask(df, ok);
    const auto fx = hn::IfThenElse(ok, hn::NearestInt(hn::IfThenElseZero(okf, hn::Mul(x, sub))),
                                   hn::Set(di, kFlaggedX));
    const auto fy = hn::NearestInt(hn::IfThenElseZero(okf, hn::Mul(y, sub)));
    const auto fq = hn::BitCast(di, hn::IfThenElseZero(okf, q));
    // VertexOut records {x, y, q, flags}: one interleaved store
    static_assert(sizeof(VertexOut) == 16, "VertexOut is four 32-bit words");
    if (n == N) {
      hn::StoreInterleaved4(fx, fy, fq, flags, di, reinterpret_cast<int32_t*>(job.out + i));
    } else {
      hn::StoreInterleaved4(fx, fy, fq, flags, di, tail);
      std::memcpy(job.out + i, tail, n * sizeof(VertexOut));
    }
  }
}

}  // namespace HWY_NAMESPACE
}  // namespace tegel::raster
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
namespace tegel::raster {

HWY_EXPORT(VertexStageImpl);

void vertexStageWorld(const VertexJob& job) { HWY_DYNAMIC_DISPATCH(VertexStageImpl)(job); }

}  // namespace tegel::raster
#endif  // HWY_ONCE

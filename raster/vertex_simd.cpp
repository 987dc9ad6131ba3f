// SIMD vertex stage of the raster backend: camera-relative positions projected to raster
// space, snapped to the fixed-point grid and flagged for clipping (conventions in
// raster_internal.h), written once against Highway descriptors and compiled for every x86
// target with runtime dispatch.
#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "raster/vertex_simd.cpp"
#include <hwy/foreach_target.h>  // IWYU pragma: keep
#include <hwy/highway.h>

#include "raster/raster_internal.h"

#include <algorithm>
#include <cstring>
#include <limits>

HWY_BEFORE_NAMESPACE();
namespace tegel::raster {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

void VertexStageImpl(const VertexStageJob& job) {
  const hn::ScalableTag<float> df;
  const hn::RebindToSigned<decltype(df)> di;
  const size_t N = hn::Lanes(df);
  const auto r0 = hn::Set(df, job.right[0]), r1 = hn::Set(df, job.right[1]), r2 = hn::Set(df, job.right[2]);
  const auto u0 = hn::Set(df, job.up[0]), u1 = hn::Set(df, job.up[1]), u2 = hn::Set(df, job.up[2]);
  const auto f0 = hn::Set(df, job.forward[0]), f1 = hn::Set(df, job.forward[1]),
             f2 = hn::Set(df, job.forward[2]);
  const auto halfW = hn::Set(df, job.halfW), halfH = hn::Set(df, job.halfH);
  const auto kx = hn::Set(df, job.kx), ky = hn::Set(df, job.ky);
  const auto nearW = hn::Set(df, job.nearW), one = hn::Set(df, 1.0f);
  const auto guard = hn::Set(df, float(kGuardBand)), sub = hn::Set(df, float(kSubPixel));
  const auto inf = hn::Set(df, std::numeric_limits<float>::infinity());
  alignas(64) int32_t xs[16], ys[16], fl[16];
  alignas(64) float qs[16];
  for (size_t i = job.begin; i < job.end; i += N) {
    const size_t n = std::min(N, job.end - i);
    hn::Vec<decltype(df)> px, py, pz;
    if (n == N) {
      px = hn::LoadU(df, job.px + i); py = hn::LoadU(df, job.py + i); pz = hn::LoadU(df, job.pz + i);
    } else {
      alignas(64) float tx[16] = {}, ty[16] = {}, tz[16] = {};
      std::memcpy(tx, job.px + i, n * 4); std::memcpy(ty, job.py + i, n * 4); std::memcpy(tz, job.pz + i, n * 4);
      px = hn::Load(df, tx); py = hn::Load(df, ty); pz = hn::Load(df, tz);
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
    const auto fx = hn::NearestInt(hn::IfThenElseZero(okf, hn::Mul(x, sub)));
    const auto fy = hn::NearestInt(hn::IfThenElseZero(okf, hn::Mul(y, sub)));
    hn::Store(fx, di, xs);
    hn::Store(fy, di, ys);
    hn::Store(hn::IfThenElseZero(okf, q), df, qs);
    hn::Store(flags, di, fl);
    for (size_t k = 0; k < n; ++k) job.out[i + k] = {xs[k], ys[k], qs[k], uint32_t(fl[k])};
  }
}

}  // namespace HWY_NAMESPACE
}  // namespace tegel::raster
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
namespace tegel::raster {

HWY_EXPORT(VertexStageImpl);

void vertexStage(const VertexStageJob& job) { HWY_DYNAMIC_DISPATCH(VertexStageImpl)(job); }

}  // namespace tegel::raster
#endif  // HWY_ONCE

// SIMD triangle filter of the binning stage (frontend.h): a group of triangles at a time,
// gathers the three vertex positions, tests clip flags, area sign (back faces, degenerate),
// bounding box against the screen and against the sample grid ("covers no sample"), and
// compress-stores the survivors in scene order with their pixel rectangle. Only survivors
// reach the scalar binner, which for a 1.3M-triangle closed mesh is a third of them.
// Written once against Highway descriptors, compiled for every x86 target with runtime
// dispatch; filterTrianglesScalar is the one-triangle reference.
#include "core/hwy_policy.h"

#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "raster/bin_simd.cpp"
#include <hwy/foreach_target.h>  // IWYU pragma: keep
#include <hwy/highway.h>

#include "core/simd_compress-inl.h"

#include "raster/frontend.h"

#include <algorithm>

#ifndef TEGEL_RASTER_BIN_SIMD_ONCE  // foreach_target includes this file once per target
#define TEGEL_RASTER_BIN_SIMD_ONCE
namespace tegel::raster {
namespace {

// One triangle through the filter (the reference; also the tail of every SIMD range).
inline void filterOne(TriFilterJob& job, size_t t) {
  const VertexOut& a = job.verts[job.indices[3 * t + 0]];
  const VertexOut& b = job.verts[job.indices[3 * t + 1]];
  const VertexOut& d = job.verts[job.indices[3 * t + 2]];
  if (a.x == kFlaggedX || b.x == kFlaggedX || d.x == kFlaggedX) {  // some clip flag set
    job.tri[job.count] = uint32_t(t);
    job.kind[job.count] = kClip;
    job.rectX[job.count] = job.rectY[job.count] = 0;
    ++job.count;
    return;
  }
  const int64_t area2 = int64_t(b.x - a.x) * (d.y - a.y) - int64_t(d.x - a.x) * (b.y - a.y);
  if (area2 == 0) {
    ++job.degenerate;
    return;
  }
  // counter-clockwise in the world (front) is clockwise in y-down raster space
  if (job.cull && job.cull[t] && area2 > 0) {
    ++job.backface;
    return;
  }
  const int32_t xmin = std::min({a.x, b.x, d.x}), xmax = std::max({a.x, b.x, d.x});
  const int32_t ymin = std::min({a.y, b.y, d.y}), ymax = std::max({a.y, b.y, d.y});
  if (xmax < 0 || ymax < 0 || xmin > job.width * kSubPixel || ymin > job.height * kSubPixel) {
    ++job.frustum;
    return;
  }
  // pixels whose sample positions may lie in the bounding box, clamped to the screen
  // (floor division by kSubPixel = 256 is an arithmetic shift; |coordinates| < 2^24 here)
  int32_t px0 = (xmin - kHalfPixel - job.sMaxX + kSubPixel - 1) >> kSubBits;
  int32_t px1 = (xmax - kHalfPixel - job.sMinX) >> kSubBits;
  int32_t py0 = (ymin - kHalfPixel - job.sMaxY + kSubPixel - 1) >> kSubBits;
  int32_t py1 = (ymax - kHalfPixel - job.sMinY) >> kSubBits;
  px0 = std::max(px0, 0); py0 = std::max(py0, 0);
  px1 = std::min(px1, job.width - 1); py1 = std::min(py1, job.height - 1);
  if (px0 > px1 || py0 > py1) {
    ++job.missed;
    return;
  }
  job.tri[job.count] = uint32_t(t);
  job.kind[job.count] = area2 < 0 ? kKeepSwap : kKeepStraight;
  job.rectX[job.count] = uint32_t(px0) | uint32_t(px1) << 16;
  job.rectY[job.count] = uint32_t(py0) | uint32_t(py1) << 16;
  ++job.count;
}

}  // namespace
}  // namespace tegel::raster
#endif  // TEGEL_RASTER_BIN_SIMD_ONCE

HWY_BEFORE_NAMESPACE();
namespace tegel::raster {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

void FilterTrianglesImpl(TriFilterJob& job) {
  // one 64-bit lane per triangle: each vertex's (x, y) is one 64-bit word; the rest in
  // 32-bit lanes of the same count, the doubled area (products of 25-bit differences, up to
  // 2^51) exact in double
  const hn::ScalableTag<int64_t> d64;
  const hn::RebindToUnsigned<decltype(d64)> du64;
  const hn::Rebind<int32_t, decltype(d64)> di;
  const hn::Rebind<uint32_t, decltype(d64)> du;
  const hn::Rebind<double, decltype(d64)> dd;
  const hn::Rebind<float, decltype(d64)> df;
  const size_t N = hn::Lanes(d64);
  const auto zero = hn::Zero(di);
  const auto flagged = hn::Set(di, kFlaggedX);
  const auto maxX = hn::Set(di, job.width * kSubPixel), maxY = hn::Set(di, job.height * kSubPixel);
  const auto lastX = hn::Set(di, job.width - 1), lastY = hn::Set(di, job.height - 1);
  const auto offX0 = hn::Set(di, kSubPixel - 1 - kHalfPixel - job.sMaxX);
  const auto offX1 = hn::Set(di, -kHalfPixel - job.sMinX);
  const auto offY0 = hn::Set(di, kSubPixel - 1 - kHalfPixel - job.sMaxY);
  const auto offY1 = hn::Set(di, -kHalfPixel - job.sMinY);
  const auto kindClip = hn::Set(du, uint32_t(kClip)), kindSwap = hn::Set(du, uint32_t(kKeepSwap));
  const auto lane = hn::Iota(du, 0);
  const auto fzero = hn::Zero(df);
  const uint64_t* xy = reinterpret_cast<const uint64_t*>(job.verts);  // (x, y) at 2 words per record
  constexpr size_t kMax = HWY_MAX_BYTES / sizeof(uint64_t);
  alignas(64) uint64_t g0[kMax], g1[kMax], g2[kMax];
  auto split = [&](hn::Vec<decltype(du64)> v, hn::Vec<decltype(di)>& x, hn::Vec<decltype(di)>& y) HWY_ATTR {
    x = hn::BitCast(di, hn::TruncateTo(du, v));
    y = hn::BitCast(di, hn::TruncateTo(du, hn::ShiftRight<32>(v)));
  };
  size_t t = job.begin;
  for (; t + N <= job.end; t += N) {
    // the three positions of each triangle by scalar loads into staging rows, one vector
    // load each (faster here than hardware gathers, which retire slowly on this core)
    const uint32_t* ip = job.indices + 3 * t;
    for (size_t k = 0; k < N; ++k) {
      g0[k] = xy[size_t(ip[3 * k + 0]) * 2];
      g1[k] = xy[size_t(ip[3 * k + 1]) * 2];
      g2[k] = xy[size_t(ip[3 * k + 2]) * 2];
    }
    hn::Vec<decltype(di)> ax, ay, bx, by, cx, cy;
    split(hn::Load(du64, g0), ax, ay);
    split(hn::Load(du64, g1), bx, by);
    split(hn::Load(du64, g2), cx, cy);
    // doubled signed area (exact), as (b - a) x (c - a)
    const auto area = hn::Sub(hn::Mul(hn::PromoteTo(dd, hn::Sub(bx, ax)), hn::PromoteTo(dd, hn::Sub(cy, ay))),
                              hn::Mul(hn::PromoteTo(dd, hn::Sub(cx, ax)), hn::PromoteTo(dd, hn::Sub(by, ay))));
    // its sign and zero-ness in 32-bit lanes (an integer, |area| >= 1 or 0: float keeps both)
    const auto areaF = hn::DemoteTo(df, area);
    const auto nonzero = hn::RebindMask(di, hn::Ne(areaF, fzero));
    const auto positive = hn::RebindMask(di, hn::Gt(areaF, fzero));
    const auto clip = hn::Or(hn::Or(hn::Eq(ax, flagged), hn::Eq(bx, flagged)), hn::Eq(cx, flagged));
    auto alive = hn::AndNot(clip, nonzero);
    job.degenerate += hn::CountTrue(di, hn::AndNot(clip, hn::Not(nonzero)));
    if (job.cull) {
      const hn::Rebind<uint8_t, decltype(di)> d8;
      const auto cullable = hn::Ne(hn::PromoteTo(di, hn::LoadU(d8, job.cull + t)), zero);
      const auto culled = hn::And(alive, hn::And(positive, cullable));
      job.backface += hn::CountTrue(di, culled);
      alive = hn::AndNot(culled, alive);
    }
    // bounding box against the screen
    const auto xmin = hn::Min(hn::Min(ax, bx), cx), xmax = hn::Max(hn::Max(ax, bx), cx);
    const auto ymin = hn::Min(hn::Min(ay, by), cy), ymax = hn::Max(hn::Max(ay, by), cy);
    const auto off = hn::Or(hn::Or(hn::Lt(xmax, zero), hn::Lt(ymax, zero)),
                            hn::Or(hn::Gt(xmin, maxX), hn::Gt(ymin, maxY)));
    job.frustum += hn::CountTrue(di, hn::And(alive, off));
    alive = hn::AndNot(off, alive);
    // pixels whose sample positions may lie in the box, clamped to the screen
    const auto px0 = hn::Max(hn::ShiftRight<kSubBits>(hn::Add(xmin, offX0)), zero);
    const auto px1 = hn::Min(hn::ShiftRight<kSubBits>(hn::Add(xmax, offX1)), lastX);
    const auto py0 = hn::Max(hn::ShiftRight<kSubBits>(hn::Add(ymin, offY0)), zero);
    const auto py1 = hn::Min(hn::ShiftRight<kSubBits>(hn::Add(ymax, offY1)), lastY);
    const auto empty = hn::Or(hn::Gt(px0, px1), hn::Gt(py0, py1));
    job.missed += hn::CountTrue(di, hn::And(alive, empty));
    alive = hn::AndNot(empty, alive);
    // survivors and clip candidates, compressed in scene order
    const auto keep = hn::Or(alive, clip);
    if (hn::AllFalse(di, keep)) continue;
    const auto keepU = hn::RebindMask(du, keep);
    const auto clipU = hn::RebindMask(du, clip);
    const auto kind = hn::IfThenElse(clipU, kindClip, hn::IfThenElseZero(hn::RebindMask(du, hn::Not(positive)), kindSwap));
    const size_t at = job.count;
    tegel::simd::HWY_NAMESPACE::compressStore(hn::Add(lane, hn::Set(du, uint32_t(t))), keepU, du, job.tri + at);
    tegel::simd::HWY_NAMESPACE::compressStore(kind, keepU, du, job.kind + at);
    // rectangles of clip candidates: 0
    tegel::simd::HWY_NAMESPACE::compressStore(hn::IfThenZeroElse(clipU, hn::BitCast(du, hn::Or(px0, hn::ShiftLeft<16>(px1)))), keepU, du,
                      job.rectX + at);
    job.count += tegel::simd::HWY_NAMESPACE::compressStore(hn::IfThenZeroElse(clipU, hn::BitCast(du, hn::Or(py0, hn::ShiftLeft<16>(py1)))),
                                   keepU, du, job.rectY + at);
  }
  for (; t < job.end; ++t) filterOne(job, t);
}

}  // namespace HWY_NAMESPACE
}  // namespace tegel::raster
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
namespace tegel::raster {

HWY_EXPORT(FilterTrianglesImpl);

void filterTriangles(TriFilterJob& job) { HWY_DYNAMIC_DISPATCH(FilterTrianglesImpl)(job); }

void filterTrianglesScalar(TriFilterJob& job) {
  for (size_t t = job.begin; t < job.end; ++t) filterOne(job, t);
}

}  // namespace tegel::raster
#endif  // HWY_ONCE

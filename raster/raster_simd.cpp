// SIMD kernels of the raster backend: the per-tile visibility rasterizer (hierarchical z, block coverage, depth test), written once against Highway
// descriptors of W lanes and compiled for every x86 target with runtime dispatch
// (foreach_target.h / HWY_DYNAMIC_DISPATCH), so one binary runs AVX-512, AVX2 or SSE4.
// Conventions (fixed point, fill rule, q = 1/w depth, 8x8 block layout): raster_internal.h.
//
// The coverage walk follows the hierarchical trivial-accept / trivial-reject descent of
// llvmpipe (lp_rast_tri_tmp.h) one level deep: for each 8x8 block of the triangle's
// bounding box, each edge is evaluated at the block's extreme corner; a block outside one
// edge is skipped, edges that contain the whole block are dropped, and only the remaining
// (partial) edges are evaluated per sample, W samples at a time. The per-block and per-tile
// farthest depth (hierarchical z, as in Greene et al., "Hierarchical Z-buffer visibility",
// SIGGRAPH 1993, and Intel's Masked Occlusion Culling) rejects blocks and whole triangles
// whose nearest possible depth is not in front of everything stored there. Rejection is
// conservative, so output is bit-identical with hierarchical z on or off.
#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "raster/raster_simd.cpp"
#include <hwy/foreach_target.h>  // IWYU pragma: keep
#include <hwy/highway.h>

#include "core/simd_compress-inl.h"

#include "raster/raster_internal.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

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

void RasterTileImpl(TileRasterJob& jobOut) {
  // a local copy: a store through the byte-typed `touched` may alias anything the compiler
  // cannot prove private, so with the caller's job every such store reloaded the job's
  // pointers and bounds; the counters go back at the end
  TileRasterJob job = jobOut;
  const hn::ScalableTag<int32_t> di;
  const hn::ScalableTag<float> df;
  const hn::RebindToUnsigned<decltype(di)> du;
  const size_t N = hn::Lanes(di);
  const size_t chunks = kBlockPixels / N;  // N in {1, 4, 8, 16}: divides 64
  const int nb = job.blocksX * job.blocksY;
  float tileFar = 0;
  const auto refreshTileFar = [&] {
    tileFar = job.blockFar[0];
    for (int b = 1; b < nb; ++b) tileFar = std::min(tileFar, job.blockFar[b]);
  };
  refreshTileFar();
  unsigned writers = 0;
#if HWY_TARGET == HWY_SCALAR
  alignas(64) int32_t laneTmp[16];
#endif
  const auto seven = hn::Set(di, 7);
  // Iota once: Highway 1.0.3 builds it through the stack (a store-forwarding stall per use)
  const auto iota = hn::Iota(di, 0);
  // a chunk of N >= 8 samples is N / 8 whole block rows: every chunk has the same columns
  const bool rowChunks = N >= size_t(kBlock);
  SetupBatch sb;
  for (size_t ei = 0; ei < job.count; ++ei) {
    const size_t bi = ei % kSetupBatch;
    if (bi == 0) {
      // the bin streams from memory (written by binning, long evicted): fetch the next
      // batch's records while this one is rasterized
      const char* next = reinterpret_cast<const char*>(job.tris + std::min(ei + kSetupBatch, job.count));
      const char* end = reinterpret_cast<const char*>(job.tris + std::min(ei + 2 * kSetupBatch, job.count));
      for (const char* p = next; p < end; p += 64) __builtin_prefetch(p);
      setupBatch(job, job.tris + ei, std::min(kSetupBatch, job.count - ei), sb);
    }
    if (!sb.ok[bi]) continue;
    TriSetup s;
    for (int k = 0; k < 3; ++k) { s.a[k] = sb.a[k][bi]; s.b[k] = sb.b[k][bi]; s.c[k] = sb.c[k][bi]; }
    s.small = sb.small[bi] != 0;
    s.pxMin = sb.pxMin[bi]; s.pxMax = sb.pxMax[bi]; s.pyMin = sb.pyMin[bi]; s.pyMax = sb.pyMax[bi];
    s.qa = sb.qa[bi]; s.qb = sb.qb[bi]; s.qc = sb.qc[bi]; s.qMin = sb.qMin[bi]; s.qMax = sb.qMax[bi];
    s.tri = sb.tri[bi];
    const int px0 = std::max(s.pxMin, job.x0), px1 = std::min(s.pxMax, job.x1 - 1);
    const int py0 = std::max(s.pyMin, job.y0), py1 = std::min(s.pyMax, job.y1 - 1);
    if (px0 > px1 || py0 > py1) continue;
    // triangle-level hierarchical z: nearest vertex behind the farthest stored depth
    if (job.hiz && s.qMax <= tileFar) {
      ++job.trianglesHizRejected;
      continue;
    }
    const int kbx0 = (px0 - job.x0) / kBlock, kbx1 = (px1 - job.x0) / kBlock;
    const int kby0 = (py0 - job.y0) / kBlock, kby1 = (py1 - job.y0) / kBlock;
    bool wrote = false, anyVisited = false, anyHiz = false;
    const auto vqa = hn::Set(df, s.qa), vqb = hn::Set(df, s.qb), vqc = hn::Set(df, s.qc);
    const auto vqMin = hn::Set(df, s.qMin), vqMax = hn::Set(df, s.qMax);
    const auto vtri = hn::Set(du, s.tri);
    // a block's buffers and its samples beyond the tile edge (partial tiles): outside() has
    // the sign bit set in those lanes, like a failed edge
    struct BlockView {
      int limX, limY;
      bool clipTile;
      float* dep;
      uint32_t *ids, *cov;
      using VI = hn::Vec<hn::ScalableTag<int32_t>>;
      VI outside(VI iv, VI jv) const {
        const hn::ScalableTag<int32_t> d;
        return hn::Or(hn::Sub(hn::Set(d, limX - 1), iv), hn::Sub(hn::Set(d, limY - 1), jv));
      }
    };
    const auto blockView = [&job](int blk, int bx, int by) {
      const size_t at = size_t(blk) * kBlockPixels;
      const int limX = job.x1 - bx, limY = job.y1 - by;
      return BlockView{limX, limY, limX < kBlock || limY < kBlock, job.depth + at,
                       job.id ? job.id + at : nullptr, job.coverage ? job.coverage + at : nullptr};
    };
    // block-level hierarchical z: the plane's largest value over the block's samples
    const auto blockBound = [&s](int bx, int by) {
      const float dx0 = float(bx - s.pxMin), dx1 = dx0 + 7, dy0 = float(by - s.pyMin), dy1 = dy0 + 7;
      const float ta = std::max(s.qa * dx0, s.qa * dx1), tb = std::max(s.qb * dy0, s.qb * dy1);
      const float mag = std::abs(s.qc) + std::abs(ta) + std::abs(tb);
      return std::min(s.qMax, s.qc + ta + tb + 1e-5f * mag);
    };
    // one SIMD group c of a block (samples c * N ...): counts the covered samples (and
    // records them in the coverage debug), evaluates q = qc + (qa * dx + qb * dy) clamped
    // to the vertices' range, depth-tests and stores; no branch (tiny triangles make the
    // outcome data-dependent and unpredictable). Returns the samples written.
    // the depth plane at a group's samples, clamped to the vertices' range: q = qc + (qaDx +
    // qb * dy) with qaDx = qa * dx from qaDxOf (one formula for every path: bit-identical)
    const auto planeAt = [&](auto qaDx, auto jv, auto dyBase) {
      const auto dy = hn::ConvertTo(df, hn::Add(dyBase, jv));
      return hn::Min(vqMax, hn::Max(vqMin, hn::Add(vqc, hn::Add(qaDx, hn::Mul(vqb, dy)))));
    };
    // qa * dx of a group: the block's value where every group has the same columns
    const auto qaDxOf = [&](auto qaDxBlock, auto dxBase, auto iv) {
      return rowChunks ? qaDxBlock : hn::Mul(vqa, hn::ConvertTo(df, hn::Add(dxBase, iv)));
    };
    const auto depthGroup = [&](size_t c, auto qaDx, auto jv, auto covered, auto dyBase, float* dep,
                                uint32_t* ids, uint32_t* cov) {
      job.fragments += hn::CountTrue(di, covered);
      if (cov) {
        const auto cv = hn::LoadU(du, cov + c * N);
        hn::StoreU(hn::Add(cv, hn::IfThenElseZero(hn::RebindMask(du, covered), hn::Set(du, 1u))), du, cov + c * N);
      }
      const auto q = planeAt(qaDx, jv, dyBase);
      // full-width stores of the merged values, not masked stores: the next triangle's loads
      // of this block (and blockDone's) are then forwarded from the store buffer; a load
      // that meets a pending masked store waits for it to reach the cache
      const auto old = hn::LoadU(df, dep + c * N);
      const auto pass = hn::And(hn::RebindMask(df, covered), hn::Gt(q, old));
      hn::StoreU(hn::IfThenElse(pass, q, old), df, dep + c * N);
      if (ids) hn::StoreU(hn::IfThenElse(hn::RebindMask(du, pass), vtri, hn::LoadU(du, ids + c * N)), du, ids + c * N);
      return pass;
    };
    // after a block's groups: its farthest depth again where anything was written
    const auto blockDone = [&](int blk, const float* dep, decltype(hn::FirstN(df, 0)) anyPass) {
      if (hn::AllFalse(df, anyPass)) return;
      auto m = hn::LoadU(df, dep);
      for (size_t c = 1; c < chunks; ++c) m = hn::Min(m, hn::LoadU(df, dep + c * N));
      job.blockFar[blk] = hn::GetLane(hn::MinOfLanes(df, m));
      if (job.touched) job.touched[blk] = 1;
      wrote = true;
    };
    if (s.pxMax - s.pxMin < kBlock && s.pyMax - s.pyMin < kBlock) {
      // tiny triangle (sample bounding box under 8x8 pixels, so it meets at most 2x2 blocks:
      // the common case of dense meshes): no block classification and no branch per edge;
      // all three edges per chunk in int32 lanes. Bounds: |A|, |B| < 9 * 256 and every
      // sample of a block meeting the box lies within 17 pixels of every vertex, so
      // |E| < 2 * 2304 * 17 * 256 < 2^25.
      bool visited = false;
      // per triangle: edge steps per sample column and row, and the offsets of chunk 0's
      // samples from the block's first one (the same integers as evaluating each block anew)
      decltype(hn::Zero(di)) step[3], ea[3], eb[3], off0[3];
      const auto iv0 = hn::And(iota, seven), jv0 = hn::ShiftRight<3>(iota);
      for (int k = 0; k < 3; ++k) {
        ea[k] = hn::Set(di, int32_t(s.a[k] * kSubPixel));
        eb[k] = hn::Set(di, int32_t(s.b[k] * kSubPixel));
        off0[k] = hn::Add(hn::Mul(iv0, ea[k]), hn::Mul(jv0, eb[k]));
        step[k] = hn::Set(di, int32_t(s.b[k] * kSubPixel * int64_t(rowChunks ? N / kBlock : 0)));
      }
      for (int kby = kby0; kby <= kby1; ++kby) {
        for (int kbx = kbx0; kbx <= kbx1; ++kbx) {
          const int blk = kby * job.blocksX + kbx;
          const int bx = job.x0 + kbx * kBlock, by = job.y0 + kby * kBlock;
          if (job.hiz && blockBound(bx, by) <= job.blockFar[blk]) {
            ++job.blocksHizRejected;
            continue;
          }
          visited = true;
          ++job.blocksTested;
          const int64_t sx = int64_t(bx) * kSubPixel + kHalfPixel + job.sampleX;
          const int64_t sy = int64_t(by) * kSubPixel + kHalfPixel + job.sampleY;
          const BlockView bv = blockView(blk, bx, by);
          const bool clipTile = bv.clipTile;
          float* dep = bv.dep;
          uint32_t *ids = bv.ids, *cov = bv.cov;
          const auto dxBase = hn::Set(di, bx - s.pxMin), dyBase = hn::Set(di, by - s.pyMin);
          // every chunk of the block, not only those meeting the triangle's rows: a fixed trip
          // count (no mispredicted loop exit per block: faster on AVX2 and AVX-512 alike in
          // bench_raster). Edge values at chunk 0's samples; where a chunk
          // is whole rows (N >= 8) the next chunk's are these plus N / 8 rows of B (exact
          // integers), otherwise re-evaluated.
          decltype(hn::Zero(di)) ev[3], eo[3];
          for (int k = 0; k < 3; ++k) {
            eo[k] = hn::Set(di, int32_t(s.a[k] * sx + s.b[k] * sy + s.c[k]));
            ev[k] = hn::Add(eo[k], off0[k]);
          }
          const auto qaDxBlock = hn::Mul(vqa, hn::ConvertTo(df, hn::Add(dxBase, iv0)));
          auto anyPass = hn::FirstN(df, 0);
          for (size_t c = 0; c < chunks; ++c) {
            const auto p = hn::Add(iota, hn::Set(di, int32_t(c * N)));
            const auto iv = hn::And(p, seven), jv = hn::ShiftRight<3>(p);
            if (!rowChunks)
              for (int k = 0; k < 3; ++k) ev[k] = hn::Add(eo[k], hn::Add(hn::Mul(iv, ea[k]), hn::Mul(jv, eb[k])));
            auto acc = hn::Or(ev[0], hn::Or(ev[1], ev[2]));
            if (clipTile) acc = hn::Or(acc, bv.outside(iv, jv));
            const auto covered = hn::Gt(acc, hn::Set(di, -1));
            anyPass = hn::Or(anyPass, depthGroup(c, qaDxOf(qaDxBlock, dxBase, iv), jv, covered, dyBase, dep, ids, cov));
            for (int k = 0; k < 3; ++k) ev[k] = hn::Add(ev[k], step[k]);
          }
          blockDone(blk, dep, anyPass);
        }
      }
      if (!visited) ++job.trianglesHizRejected;
      if (wrote && (++writers & 15) == 0) refreshTileFar();
      continue;
    }
    // Per block row, the span of block columns the triangle can meet: block kbx is outside
    // edge k iff the edge's largest value over the block, r_k + A_k kbx with A_k = 8 * 256
    // a_k, is negative. r_k (the value at block column 0 plus the block's largest step) is
    // exact in double (integers below 2^53, raster_internal.h); the bound -r_k / A_k is
    // rounded outward (floor for a lower, ceil for an upper bound), so the span is
    // conservative and every block in it still gets the exact test below. A large
    // triangle's bounding box in a tile holds many blocks it never meets (a floor split by
    // the near plane: three in four), which then cost no scalar edge test.
    const double sx0 = double(int64_t(job.x0) * kSubPixel + kHalfPixel + job.sampleX);
    double edgeMax[3], invStep[3];
    for (int k = 0; k < 3; ++k) {
      const int64_t stepX = s.a[k] * (kSubPixel * (kBlock - 1)), stepY = s.b[k] * (kSubPixel * (kBlock - 1));
      edgeMax[k] = double(std::max<int64_t>(0, stepX) + std::max<int64_t>(0, stepY));
      invStep[k] = s.a[k] != 0 ? 1.0 / double(s.a[k] * (kSubPixel * kBlock)) : 0.0;
    }
    for (int kby = kby0; kby <= kby1; ++kby) {
      const int by = job.y0 + kby * kBlock;
      const int64_t sy = int64_t(by) * kSubPixel + kHalfPixel + job.sampleY;
      int spanLo = kbx0, spanHi = kbx1;
      for (int k = 0; k < 3; ++k) {
        const double r = double(s.a[k]) * sx0 + double(s.b[k]) * double(sy) + double(s.c[k]) + edgeMax[k];
        if (s.a[k] == 0) {
          if (r < 0) spanHi = spanLo - 1;  // the whole row is outside this edge
          continue;
        }
        const double t = std::clamp(-r * invStep[k], double(kbx0) - 2.0, double(kbx1) + 2.0);
        if (s.a[k] > 0) spanLo = std::max(spanLo, int(std::floor(t)));
        else spanHi = std::min(spanHi, int(std::ceil(t)));
      }
      for (int kbx = spanLo; kbx <= spanHi; ++kbx) {
        const int blk = kby * job.blocksX + kbx;
        const int bx = job.x0 + kbx * kBlock;
        // edge values at the block's first sample, and their range over the block
        const int64_t sx = int64_t(bx) * kSubPixel + kHalfPixel + job.sampleX;
        int64_t e0[3];
        int partial[3], np = 0;
        bool outside = false;
        for (int k = 0; k < 3; ++k) {
          e0[k] = s.a[k] * sx + s.b[k] * sy + s.c[k];
          const int64_t stepX = s.a[k] * (kSubPixel * (kBlock - 1)), stepY = s.b[k] * (kSubPixel * (kBlock - 1));
          const int64_t mn = e0[k] + std::min<int64_t>(0, stepX) + std::min<int64_t>(0, stepY);
          const int64_t mx = e0[k] + std::max<int64_t>(0, stepX) + std::max<int64_t>(0, stepY);
          if (mx < 0) { outside = true; break; }
          if (mn < 0) partial[np++] = k;
        }
        if (outside) continue;
        // block-level hierarchical z, for the blocks the triangle meets
        if (job.hiz && blockBound(bx, by) <= job.blockFar[blk]) {
          ++job.blocksHizRejected;
          anyHiz = true;
          continue;
        }
        ++job.blocksTested;
        anyVisited = true;
        const BlockView bv = blockView(blk, bx, by);
        const bool clipTile = bv.clipTile;
        float* dep = bv.dep;
        uint32_t *ids = bv.ids, *cov = bv.cov;
        const auto dxBase = hn::Set(di, bx - s.pxMin), dyBase = hn::Set(di, by - s.pyMin);
        const auto qaDxBlock = hn::Mul(vqa, hn::ConvertTo(df, hn::Add(dxBase, hn::And(iota, seven))));
        if (np == 0 && !clipTile && !cov && job.touched && !job.touched[blk] && s.qMin > 0) {
          // first write to a block the triangle covers entirely (floors, large triangles):
          // every stored q is 0 and every plane value at least qMin > 0, so every sample
          // passes; the same stores as the general loop without loads, tests or masks
          auto m = hn::Set(df, s.qMax);
          for (size_t c = 0; c < chunks; ++c) {
            const auto p = hn::Add(iota, hn::Set(di, int32_t(c * N)));
            const auto q = planeAt(qaDxOf(qaDxBlock, dxBase, hn::And(p, seven)), hn::ShiftRight<3>(p), dyBase);
            hn::StoreU(q, df, dep + c * N);
            if (ids) hn::StoreU(vtri, du, ids + c * N);
            m = hn::Min(m, q);
          }
          job.fragments += kBlockPixels;
          job.blockFar[blk] = hn::GetLane(hn::MinOfLanes(df, m));
          job.touched[blk] = 1;
          wrote = true;
          continue;
        }
        auto anyPass = hn::FirstN(df, 0);
        // only the chunks (groups of W samples, row-major) that meet the triangle's rows
        const int rowLo = std::max(py0, by) - by, rowHi = std::min(py1, by + kBlock - 1) - by;
        const size_t cLo = size_t(rowLo * kBlock) / N, cHi = size_t(rowHi * kBlock + kBlock - 1) / N;
        for (size_t c = cLo; c <= cHi; ++c) {
          const auto p = hn::Add(iota, hn::Set(di, int32_t(c * N)));
          const auto iv = hn::And(p, seven), jv = hn::ShiftRight<3>(p);
          // coverage: sign bit clear in (E0 + b0) | (E1 + b1) | (E2 + b2)
          auto acc = hn::Zero(di);
          if (clipTile) acc = bv.outside(iv, jv);
          if (np) {
            if (s.small) {
              for (int t = 0; t < np; ++t) {
                const int k = partial[t];
                const auto e = hn::Add(hn::Set(di, int32_t(e0[k])),
                                       hn::Add(hn::Mul(iv, hn::Set(di, int32_t(s.a[k] * kSubPixel))),
                                               hn::Mul(jv, hn::Set(di, int32_t(s.b[k] * kSubPixel)))));
                acc = hn::Or(acc, e);
              }
            } else {  // large triangle: exact edge values, sign only
#if HWY_TARGET == HWY_SCALAR
              for (size_t l = 0; l < N; ++l) {
                const int pi = int(c * N + l) & 7, pj = int(c * N + l) >> 3;
                int64_t m = 0;
                for (int t = 0; t < np; ++t) {
                  const int k = partial[t];
                  m |= e0[k] + s.a[k] * (int64_t(pi) * kSubPixel) + s.b[k] * (int64_t(pj) * kSubPixel);
                }
                laneTmp[l] = m < 0 ? -1 : 0;
              }
              acc = hn::Or(acc, hn::Load(di, laneTmp));
#else
              // in double lanes, two half vectors per chunk: every term is an integer below
              // 2^52 in magnitude (|E| < 2^51 by the fixed-point bounds of raster_internal.h),
              // so each product and sum is exact; the minimum over the partial edges,
              // demoted to float, keeps its sign bit (E = 0 gives +0: inside)
              const hn::Repartition<double, decltype(df)> dd;
              const hn::Half<decltype(di)> dih;
              const hn::Rebind<float, decltype(dd)> dfh;
              const auto ivLo = hn::PromoteTo(dd, hn::LowerHalf(dih, iv));
              const auto ivHi = hn::PromoteTo(dd, hn::UpperHalf(dih, iv));
              const auto jvLo = hn::PromoteTo(dd, hn::LowerHalf(dih, jv));
              const auto jvHi = hn::PromoteTo(dd, hn::UpperHalf(dih, jv));
              auto mLo = hn::Set(dd, 1.0), mHi = hn::Set(dd, 1.0);
              for (int t = 0; t < np; ++t) {
                const int k = partial[t];
                const auto ev = hn::Set(dd, double(e0[k]));
                const auto av = hn::Set(dd, double(s.a[k] * kSubPixel)), bv = hn::Set(dd, double(s.b[k] * kSubPixel));
                mLo = hn::Min(mLo, hn::Add(ev, hn::Add(hn::Mul(av, ivLo), hn::Mul(bv, jvLo))));
                mHi = hn::Min(mHi, hn::Add(ev, hn::Add(hn::Mul(av, ivHi), hn::Mul(bv, jvHi))));
              }
              const auto f = hn::Combine(df, hn::DemoteTo(dfh, mHi), hn::DemoteTo(dfh, mLo));
              acc = hn::Or(acc, hn::BitCast(di, f));
#endif
            }
          }
          const auto covered = hn::Gt(acc, hn::Set(di, -1));
          anyPass = hn::Or(anyPass, depthGroup(c, qaDxOf(qaDxBlock, dxBase, iv), jv, covered, dyBase, dep, ids, cov));
        }
        blockDone(blk, dep, anyPass);
      }
    }
    if (anyHiz && !anyVisited) ++job.trianglesHizRejected;
    if (wrote && (++writers & 15) == 0) refreshTileFar();  // the tile's farthest depth, now and then
  }
  jobOut.trianglesHizRejected = job.trianglesHizRejected;
  jobOut.blocksHizRejected = job.blocksHizRejected;
  jobOut.blocksTested = job.blocksTested;
  jobOut.fragments = job.fragments;
}

// The coherent case of a resolve chunk: every visible sample sees the same triangle
// (large triangles, floors), so scalar loads and broadcasts replace gathers. tri0: the
// first visible sample's triangle. validU: lanes with a triangle; tri: their ids (0 elsewhere).
template <class DI, class DU, class MU, class VI>
HWY_INLINE bool uniformChunk(DI di, DU du, MU validU, VI tri, const uint32_t* ids, int32_t& tri0) {
  tri0 = int32_t(ids[size_t(hn::FindFirstTrue(du, validU))]);
  return hn::AllTrue(di, hn::Or(hn::Not(hn::RebindMask(di, validU)), hn::Eq(tri, hn::Set(di, tri0))));
}

void ResolveTileImpl(ResolveJob& job) {
  const hn::ScalableTag<float> df;
  const hn::RebindToSigned<decltype(df)> di;
  const hn::RebindToUnsigned<decltype(df)> du;
  const size_t N = hn::Lanes(df);
  const size_t chunks = kBlockPixels / N;
  const auto f0 = hn::Set(df, job.fwd[0]), f1 = hn::Set(df, job.fwd[1]), f2 = hn::Set(df, job.fwd[2]);
  const auto r0 = hn::Set(df, job.right[0]), r1 = hn::Set(df, job.right[1]), r2 = hn::Set(df, job.right[2]);
  const auto u0 = hn::Set(df, job.up[0]), u1 = hn::Set(df, job.up[1]), u2 = hn::Set(df, job.up[2]);
  const auto vax = hn::Set(df, job.ax), vbx = hn::Set(df, job.bx), vay = hn::Set(df, job.ay), vby = hn::Set(df, job.by);
  const auto zero = hn::Zero(df), one = hn::Set(df, 1.0f), third = hn::Set(df, 1.0f / 3.0f);
  const auto inf = hn::Set(df, std::numeric_limits<float>::infinity());
  const auto bgR = hn::Set(df, job.background[0]), bgG = hn::Set(df, job.background[1]),
             bgB = hn::Set(df, job.background[2]);
  const auto none = hn::Set(du, kNoTriangle);
  const auto seven = hn::Set(di, 7);
  const auto gouraud = hn::Set(di, 1), flat = hn::Set(di, 0), phongFace = hn::Set(di, 3);
  const auto iota = hn::Iota(di, 0);  // once (see RasterTileImpl)
  const int32_t* info = reinterpret_cast<const int32_t*>(job.triInfo);
  const float* attr = job.attr;
  size_t n = 0, visible = 0;
  size_t fewTried = 0, fewOk = 0;  // chunks of a few triangles (see below)
  // Pass 1 (gatherAhead: meshes whose records exceed the caches): the triangle records of
  // every visible sample in non-uniform chunks, gathered for the whole tile first
  // (independent loads: the misses of a million-triangle mesh overlap instead of each
  // chunk waiting for its own id -> record -> vertex chain), and the vertex records they
  // name prefetched (one per run of equal ids). Pass 2 reads the records from this scratch.
  const size_t np = size_t(job.blocksX) * job.blocksY * kBlockPixels;
  thread_local std::vector<int32_t> recBuf;
  if (job.gatherAhead && recBuf.size() < 4 * np) recBuf.resize(4 * np);
  // offsets only into the scratch that exists: without gatherAhead recBuf may be empty, and
  // data() + np on its null pointer is undefined (UBSan, fuzz/corpus/pipeline/regress-*)
  int32_t* rec0 = recBuf.data();
  int32_t* rec1 = job.gatherAhead ? rec0 + np : rec0;
  int32_t* rec2 = job.gatherAhead ? rec1 + np : rec0;
  int32_t* recM = job.gatherAhead ? rec2 + np : rec0;
  for (size_t off = 0; job.gatherAhead && off < np; off += N) {
    const auto idv = hn::LoadU(du, job.id + off);
    const auto validU = hn::Ne(idv, none);
    if (hn::AllFalse(du, validU)) continue;
    const auto tri = hn::IfThenElseZero(hn::RebindMask(di, validU), hn::BitCast(di, idv));
    int32_t tri0;
    if (uniformChunk(di, du, validU, tri, job.id + off, tri0)) continue;  // pass 2 broadcasts
    const auto base = hn::ShiftLeft<2>(tri);
    hn::StoreU(hn::GatherIndex(di, info, base), di, rec0 + off);
    hn::StoreU(hn::GatherIndex(di, info, hn::Add(base, hn::Set(di, 1))), di, rec1 + off);
    hn::StoreU(hn::GatherIndex(di, info, hn::Add(base, hn::Set(di, 2))), di, rec2 + off);
    hn::StoreU(hn::GatherIndex(di, info, hn::Add(base, hn::Set(di, 3))), di, recM + off);
    uint32_t prev = kNoTriangle;
    for (size_t k = off; k < off + N; ++k) {
      const uint32_t t = job.id[k];
      if (t == kNoTriangle || t == prev) continue;
      prev = t;
      __builtin_prefetch(attr + size_t(rec0[k]) * kAttrStride);
      __builtin_prefetch(attr + size_t(rec1[k]) * kAttrStride);
      __builtin_prefetch(attr + size_t(rec2[k]) * kAttrStride);
    }
  }
  for (int kby = 0; kby < job.blocksY; ++kby) {
    for (int kbx = 0; kbx < job.blocksX; ++kbx) {
      const size_t blk = size_t(kby * job.blocksX + kbx) * kBlockPixels;
      const float bx = float(job.x0 + kbx * kBlock) + 0.5f + job.sampleX;
      const float by = float(job.y0 + kby * kBlock) + 0.5f + job.sampleY;
      for (size_t c = 0; c < chunks; ++c) {
        const size_t off = blk + c * N;
        const auto idv = hn::LoadU(du, job.id + off);
        const auto validU = hn::Ne(idv, none);
        if (hn::AllFalse(du, validU)) {  // nothing here: the background at infinite depth
          hn::StoreU(bgR, df, job.outR + off);
          hn::StoreU(bgG, df, job.outG + off);
          hn::StoreU(bgB, df, job.outB + off);
          hn::StoreU(inf, df, job.depth + off);
          continue;
        }
        const auto valid = hn::RebindMask(df, validU);
        hn::BlendedStore(bgR, hn::Not(valid), df, job.outR + off);
        hn::BlendedStore(bgG, hn::Not(valid), df, job.outG + off);
        hn::BlendedStore(bgB, hn::Not(valid), df, job.outB + off);
        const auto validI = hn::RebindMask(di, validU);
        visible += hn::CountTrue(du, validU);
        const auto tri = hn::IfThenElseZero(validI, hn::BitCast(di, idv));
        int32_t tri0;
        const bool uniform = uniformChunk(di, du, validU, tri, job.id + off, tri0);
        // triangle record (3 vertex indices, material << 2 | model): one line per triangle;
        // vertex records of 8 floats (position; normal, or Gouraud colour): half a line each
        const int32_t* t0 = info + 4 * size_t(tri0);
        const int32_t s0 = t0[0] * kAttrStride, s1 = t0[1] * kAttrStride, s2 = t0[2] * kAttrStride;
        // A chunk of a few distinct triangles (tiny triangles of dense meshes) broadcasts
        // each one's records into its lanes: a 16-lane gather takes ~20 cycles here, the
        // broadcast and blend of one value two instructions. Up to kFew triangles; more are
        // gathered.
        constexpr int kFew = 6;
        int nd = 0;
        int32_t dTri[kFew], dS[3][kFew], dMM[kFew];
        hn::Mask<decltype(df)> dMask[kFew];
        bool few = false;
        // tried while it pays in this tile: where most chunks hold more, the attempts stop
        // after a few failures; not for gatherAhead meshes, whose records pass 1 fetched
        // (on the terrain and the 1.3M-triangle icosphere broadcasts were slower)
        if (!uniform && !job.gatherAhead && (fewTried < 8 || fewOk * 4 >= fewTried)) {
          ++fewTried;
          auto rem = validI;
          while (nd < kFew) {
            const int32_t t = int32_t(job.id[off + size_t(hn::FindFirstTrue(di, rem))]);
            const auto m = hn::And(rem, hn::Eq(tri, hn::Set(di, t)));
            dTri[nd] = t;
            const int32_t* r = info + 4 * size_t(t);
            dS[0][nd] = r[0] * kAttrStride; dS[1][nd] = r[1] * kAttrStride; dS[2][nd] = r[2] * kAttrStride;
            dMM[nd] = r[3];
            dMask[nd] = hn::RebindMask(df, m);
            ++nd;
            rem = hn::AndNot(m, rem);
            if (hn::AllFalse(di, rem)) {
              few = true;
              ++fewOk;
              break;
            }
          }
        }
        hn::Vec<decltype(di)> i0, i1, i2, matModel;
        if (uniform) {
          i0 = hn::Set(di, s0); i1 = hn::Set(di, s1); i2 = hn::Set(di, s2); matModel = hn::Set(di, t0[3]);
        } else if (few) {
          matModel = hn::Set(di, dMM[0]);
          for (int d = 1; d < nd; ++d) matModel = hn::IfThenElse(hn::RebindMask(di, dMask[d]), hn::Set(di, dMM[d]), matModel);
          i0 = i1 = i2 = hn::Zero(di);  // not read: fetch blends the broadcast records
        } else if (job.gatherAhead) {
          i0 = hn::ShiftLeft<3>(hn::LoadU(di, rec0 + off));
          i1 = hn::ShiftLeft<3>(hn::LoadU(di, rec1 + off));
          i2 = hn::ShiftLeft<3>(hn::LoadU(di, rec2 + off));
          matModel = hn::LoadU(di, recM + off);
        } else {
          const auto base = hn::ShiftLeft<2>(tri);
          i0 = hn::ShiftLeft<3>(hn::GatherIndex(di, info, base));
          i1 = hn::ShiftLeft<3>(hn::GatherIndex(di, info, hn::Add(base, hn::Set(di, 1))));
          i2 = hn::ShiftLeft<3>(hn::GatherIndex(di, info, hn::Add(base, hn::Set(di, 2))));
          matModel = hn::GatherIndex(di, info, hn::Add(base, hn::Set(di, 3)));
        }
        // a value of vertex k (0, 1, 2) of each lane's triangle, and a per-triangle value
        const int32_t sK[3] = {s0, s1, s2};
        const hn::Vec<decltype(di)> iK[3] = {i0, i1, i2};
        auto blendFew = [&](const float* a, const int32_t* at) {  // a[at[d]] in triangle d's lanes
          auto v = hn::Set(df, a[at[0]]);
          for (int d = 1; d < nd; ++d) v = hn::IfThenElse(dMask[d], hn::Set(df, a[at[d]]), v);
          return v;
        };
        auto fetch = [&](const float* a, int k) {
          if (uniform) return hn::Set(df, a[sK[k]]);
          return few ? blendFew(a, dS[k]) : hn::GatherIndex(df, a, iK[k]);
        };
        auto fetchTri = [&](const float* a) {
          if (uniform) return hn::Set(df, a[tri0]);
          return few ? blendFew(a, dTri) : hn::GatherIndex(df, a, tri);
        };
        // the sample's ray direction
        const auto p = hn::Add(iota, hn::Set(di, int32_t(c * N)));
        const auto sx = hn::Add(hn::Mul(vax, hn::Add(hn::Set(df, bx), hn::ConvertTo(df, hn::And(p, seven)))), vbx);
        const auto sy = hn::Add(hn::Mul(vay, hn::Add(hn::Set(df, by), hn::ConvertTo(df, hn::ShiftRight<3>(p)))), vby);
        const auto dx = hn::Add(f0, hn::Add(hn::Mul(sx, r0), hn::Mul(sy, u0)));
        const auto dy = hn::Add(f1, hn::Add(hn::Mul(sx, r1), hn::Mul(sy, u1)));
        const auto dz = hn::Add(f2, hn::Add(hn::Mul(sx, r2), hn::Mul(sy, u2)));
        // Moeller-Trumbore, ray origin at the eye
        const auto ax = fetch(attr, 0), ay = fetch(attr + 1, 0), az = fetch(attr + 2, 0);
        const auto bxv = fetch(attr, 1), byv = fetch(attr + 1, 1), bz = fetch(attr + 2, 1);
        const auto cx = fetch(attr, 2), cy = fetch(attr + 1, 2), cz = fetch(attr + 2, 2);
        const auto e1x = hn::Sub(bxv, ax), e1y = hn::Sub(byv, ay), e1z = hn::Sub(bz, az);
        const auto e2x = hn::Sub(cx, ax), e2y = hn::Sub(cy, ay), e2z = hn::Sub(cz, az);
        const auto pvx = hn::Sub(hn::Mul(dy, e2z), hn::Mul(dz, e2y));
        const auto pvy = hn::Sub(hn::Mul(dz, e2x), hn::Mul(dx, e2z));
        const auto pvz = hn::Sub(hn::Mul(dx, e2y), hn::Mul(dy, e2x));
        const auto det = hn::Add(hn::Add(hn::Mul(e1x, pvx), hn::Mul(e1y, pvy)), hn::Mul(e1z, pvz));
        const auto inv = hn::Div(one, det);
        const auto tvx = hn::Neg(ax), tvy = hn::Neg(ay), tvz = hn::Neg(az);
        const auto qvx = hn::Sub(hn::Mul(tvy, e1z), hn::Mul(tvz, e1y));
        const auto qvy = hn::Sub(hn::Mul(tvz, e1x), hn::Mul(tvx, e1z));
        const auto qvz = hn::Sub(hn::Mul(tvx, e1y), hn::Mul(tvy, e1x));
        auto u = hn::Mul(hn::Add(hn::Add(hn::Mul(tvx, pvx), hn::Mul(tvy, pvy)), hn::Mul(tvz, pvz)), inv);
        auto v = hn::Mul(hn::Add(hn::Add(hn::Mul(dx, qvx), hn::Mul(dy, qvy)), hn::Mul(dz, qvz)), inv);
        auto t = hn::Mul(hn::Add(hn::Add(hn::Mul(e2x, qvx), hn::Mul(e2y, qvy)), hn::Mul(e2z, qvz)), inv);
        // edge-on (det ~ 0): the centroid, at the rasterizer's depth
        const auto bad = hn::Not(hn::And(hn::Lt(hn::Abs(u), inf),
                                         hn::And(hn::Lt(hn::Abs(v), inf), hn::Lt(hn::Abs(t), inf))));
        u = hn::IfThenElse(bad, third, hn::Max(zero, u));
        v = hn::IfThenElse(bad, third, hn::Max(zero, v));
        t = hn::IfThenElse(bad, hn::Div(one, hn::LoadU(df, job.q + off)), t);
        const auto uv = hn::Add(u, v);
        const auto over = hn::Gt(uv, one);
        const auto k = hn::IfThenElse(over, hn::Div(one, uv), one);
        u = hn::Mul(u, k);
        v = hn::Mul(v, k);
        const auto w0 = hn::Sub(hn::Sub(one, u), v);
        hn::StoreU(hn::IfThenElse(valid, t, inf), df, job.depth + off);
        const auto model = hn::And(matModel, hn::Set(di, 3));
        const auto isG = hn::And(validI, hn::Eq(model, gouraud));
        if (!hn::AllFalse(di, isG)) {
          const auto m = hn::RebindMask(df, isG);
          auto lerp = [&](const float* a) {
            return hn::Add(hn::Add(hn::Mul(w0, fetch(a, 0)), hn::Mul(u, fetch(a, 1))),
                           hn::Mul(v, fetch(a, 2)));
          };
          hn::BlendedStore(lerp(attr + 3), m, df, job.outR + off);  // Gouraud vertices
          hn::BlendedStore(lerp(attr + 4), m, df, job.outG + off);  // keep their colour
          hn::BlendedStore(lerp(attr + 5), m, df, job.outB + off);  // where normals go
        }
        const auto isS = hn::AndNot(isG, validI);  // flat or Phong: through the kernel
        if (hn::AllFalse(di, isS)) continue;
        const auto isF = hn::RebindMask(df, hn::Eq(model, flat));
        const auto useFace = hn::RebindMask(df, hn::Or(hn::Eq(model, flat), hn::Eq(model, phongFace)));
        // position: the hit point (Phong) or the centroid (flat)
        const auto cxs = hn::Mul(hn::Add(hn::Add(ax, bxv), cx), third);
        const auto cys = hn::Mul(hn::Add(hn::Add(ay, byv), cy), third);
        const auto czs = hn::Mul(hn::Add(hn::Add(az, bz), cz), third);
        const auto px = hn::IfThenElse(isF, cxs, hn::Mul(t, dx));
        const auto py = hn::IfThenElse(isF, cys, hn::Mul(t, dy));
        const auto pz = hn::IfThenElse(isF, czs, hn::Mul(t, dz));
        hn::Vec<decltype(df)> nx, ny, nz;
        const auto sm = hn::RebindMask(df, isS);
        if (hn::AllTrue(df, hn::Or(useFace, hn::Not(sm)))) {
          nx = fetchTri(job.fnx); ny = fetchTri(job.fny); nz = fetchTri(job.fnz);
        } else {
          auto lerp = [&](const float* a) {
            return hn::Add(hn::Add(hn::Mul(w0, fetch(a, 0)), hn::Mul(u, fetch(a, 1))),
                           hn::Mul(v, fetch(a, 2)));
          };
          nx = lerp(attr + 3); ny = lerp(attr + 4); nz = lerp(attr + 5);
          if (!hn::AllFalse(df, hn::And(useFace, sm))) {
            nx = hn::IfThenElse(useFace, fetchTri(job.fnx), nx);
            ny = hn::IfThenElse(useFace, fetchTri(job.fny), ny);
            nz = hn::IfThenElse(useFace, fetchTri(job.fnz), nz);
          }
        }
        const auto mat = hn::ShiftRight<2>(matModel);
        tegel::simd::HWY_NAMESPACE::compressStore(px, sm, df, job.sPx + n);
        tegel::simd::HWY_NAMESPACE::compressStore(py, sm, df, job.sPy + n);
        tegel::simd::HWY_NAMESPACE::compressStore(pz, sm, df, job.sPz + n);
        tegel::simd::HWY_NAMESPACE::compressStore(nx, sm, df, job.sNx + n);
        tegel::simd::HWY_NAMESPACE::compressStore(ny, sm, df, job.sNy + n);
        tegel::simd::HWY_NAMESPACE::compressStore(nz, sm, df, job.sNz + n);
        tegel::simd::HWY_NAMESPACE::compressStore(hn::Neg(px), sm, df, job.sEx + n);
        tegel::simd::HWY_NAMESPACE::compressStore(hn::Neg(py), sm, df, job.sEy + n);
        tegel::simd::HWY_NAMESPACE::compressStore(hn::Neg(pz), sm, df, job.sEz + n);
        tegel::simd::HWY_NAMESPACE::compressStore(hn::BitCast(du, mat), hn::RebindMask(du, isS), du, job.sMaterial + n);
        n += tegel::simd::HWY_NAMESPACE::compressStore(hn::BitCast(du, hn::Add(p, hn::Set(di, int32_t(blk)))), hn::RebindMask(du, isS), du,
                               job.sPixel + n);
      }
    }
  }
  job.count = n;
  job.visible = visible;
}

// One tile row out of block layout: colour interleaved (r, g, b per pixel) and depth, for
// the tile's tw pixels; the row starts at sample rowAt of each block column (see
// renderTile). Block rows are 8 contiguous samples: 8- or 4-lane loads and one
// interleaving store per colour triple.
void InterleaveRowImpl(const float* r, const float* g, const float* b, const float* depth, size_t rowAt,
                       int tw, float* rgbOut, float* depthOut) {
  const hn::CappedTag<float, kBlock> d;
  const size_t N = hn::Lanes(d);
  for (int kb = 0; kb * kBlock < tw; ++kb) {
    const size_t at = rowAt + size_t(kb) * kBlockPixels;
    const int n = std::min(kBlock, tw - kb * kBlock);
    float* o = rgbOut + 3 * size_t(kb) * kBlock;
    float* od = depthOut + size_t(kb) * kBlock;
    int i = 0;
    for (; i + int(N) <= n; i += int(N)) {
      hn::StoreInterleaved3(hn::LoadU(d, r + at + i), hn::LoadU(d, g + at + i), hn::LoadU(d, b + at + i), d, o + 3 * i);
      hn::StoreU(hn::LoadU(d, depth + at + i), d, od + i);
    }
    for (; i < n; ++i) {
      o[3 * i + 0] = r[at + i];
      o[3 * i + 1] = g[at + i];
      o[3 * i + 2] = b[at + i];
      od[i] = depth[at + i];
    }
  }
}

// A depth-only tile out of the block layout into the framebuffer's depth plane (rows of
// `stride` floats from `out`, the tile's first pixel): view depth 1/q, +inf where nothing
// was drawn (q = 0). Block by block, 8-sample block rows straight to their framebuffer
// rows: a block the rasterizer wrote (touched) with one division per lane (the value of the
// scalar 1 / q), an untouched one as +inf without loading it. Plain stores: the frame's
// depth plane stays in the cache for whoever reads the depth next (faster than streaming
// stores through a row-major band, for drawn and for empty blocks alike).
void DepthTileImpl(const float* q, const uint8_t* touched, int bxN, int byN, int tw, int th, float* out,
                   size_t stride) {
  const hn::CappedTag<float, kBlock> d;
  const size_t N = hn::Lanes(d);
  const auto one = hn::Set(d, 1.0f);
  const auto inf = hn::Set(d, std::numeric_limits<float>::infinity());
  for (int by = 0; by < byN; ++by) {
    const int rows = std::min(kBlock, th - by * kBlock);
    for (int kb = 0; kb < bxN; ++kb) {
      const size_t blk = size_t(by) * bxN + kb;
      const float* src = q + blk * kBlockPixels;
      float* o = out + size_t(by) * kBlock * stride + size_t(kb) * kBlock;
      const int cols = std::min(kBlock, tw - kb * kBlock);
      if (cols < kBlock) {  // the tile's last, partial block column
        for (int r = 0; r < rows; ++r)
          for (int i = 0; i < cols; ++i) o[r * stride + i] = 1.0f / src[r * kBlock + i];
        continue;
      }
      if (!touched[blk]) {
        for (int r = 0; r < rows; ++r)
          for (size_t i = 0; i < size_t(kBlock); i += N) hn::StoreU(inf, d, o + r * stride + i);
        continue;
      }
      for (int r = 0; r < rows; ++r)
        for (size_t i = 0; i < size_t(kBlock); i += N)
          hn::StoreU(hn::Div(one, hn::LoadU(d, src + r * kBlock + i)), d, o + r * stride + i);
    }
  }
}

}  // namespace HWY_NAMESPACE
}  // namespace tegel::raster
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
namespace tegel::raster {

HWY_EXPORT(RasterTileImpl);
HWY_EXPORT(ResolveTileImpl);
HWY_EXPORT(InterleaveRowImpl);
HWY_EXPORT(DepthTileImpl);

void rasterTile(TileRasterJob& job) { HWY_DYNAMIC_DISPATCH(RasterTileImpl)(job); }
void resolveTile(ResolveJob& job) { HWY_DYNAMIC_DISPATCH(ResolveTileImpl)(job); }
void interleaveRow(const float* r, const float* g, const float* b, const float* depth, size_t rowAt, int tw,
                   float* rgbOut, float* depthOut) {
  HWY_DYNAMIC_DISPATCH(InterleaveRowImpl)(r, g, b, depth, rowAt, tw, rgbOut, depthOut);
}

void depthTile(const float* q, const uint8_t* touched, int bxN, int byN, int tw, int th, float* out,
               size_t stride) {
  HWY_DYNAMIC_DISPATCH(DepthTileImpl)(q, touched, bxN, byN, tw, th, out, stride);
}

void rasterTileScalar(TileRasterJob& job) {
  for (size_t ei = 0; ei < job.count; ++ei) {
    TriSetup s;
    if (!setupTriangle(job, job.tris[ei], s)) continue;
    const int px0 = std::max(s.pxMin, job.x0), px1 = std::min(s.pxMax, job.x1 - 1);
    const int py0 = std::max(s.pyMin, job.y0), py1 = std::min(s.pyMax, job.y1 - 1);
    for (int j = py0; j <= py1; ++j) {
      for (int i = px0; i <= px1; ++i) {
        const int64_t sx = int64_t(i) * kSubPixel + kHalfPixel + job.sampleX;
        const int64_t sy = int64_t(j) * kSubPixel + kHalfPixel + job.sampleY;
        bool in = true;
        for (int k = 0; k < 3; ++k) in = in && s.a[k] * sx + s.b[k] * sy + s.c[k] >= 0;
        if (!in) continue;
        ++job.fragments;
        const int li = i - job.x0, lj = j - job.y0;
        const size_t at = size_t((lj / kBlock) * job.blocksX + li / kBlock) * kBlockPixels +
                          (lj % kBlock) * kBlock + li % kBlock;
        if (job.coverage) ++job.coverage[at];
        const float q = evalDepth(s, i, j);
        if (q > job.depth[at]) {
          job.depth[at] = q;
          if (job.id) job.id[at] = s.tri;
        }
      }
    }
  }
}

}  // namespace tegel::raster
#endif  // HWY_ONCE

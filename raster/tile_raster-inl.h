// The per-tile visibility rasterizer of the raster backend (rasterTile, raster_internal.h):
// hierarchical z, block coverage, depth test, written once against Highway descriptors of
// W lanes. Conventions (fixed point, fill rule, q = 1/w depth, 8x8 block layout):
// raster_internal.h; triangle setup: raster/tri_setup-inl.h.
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
//
// Per-target header (Highway's -inl.h pattern): include it after hwy/highway.h inside a
// foreach_target translation unit (raster/raster_simd.cpp).
#if defined(TEGEL_RASTER_TILE_RASTER_INL_H_) == defined(HWY_TARGET_TOGGLE)
#ifdef TEGEL_RASTER_TILE_RASTER_INL_H_
#undef TEGEL_RASTER_TILE_RASTER_INL_H_
#else
#define TEGEL_RASTER_TILE_RASTER_INL_H_
#endif
#ifndef TEGEL_CORE_HWY_POLICY_H_
#error "include core/hwy_policy.h first in the translation unit (the Highway target policy)"
#endif

#include <hwy/highway.h>

#include "raster/raster_internal.h"
#include "raster/tri_setup-inl.h"

#include <algorithm>
#include <cmath>
#include <cstdint>

HWY_BEFORE_NAMESPACE();
namespace tegel::raster {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

// One triangle rasterized into one tile: its setup, its depth plane as vectors, and the
// tile's job (RasterTileImpl's local copy). The member functions are the stages of the
// coverage walk: the tiny-triangle path (rasterTiny) and, for the others, the span of block
// columns per block row (blockSpan), one block's edge classification (classifyEdges), the
// fully covered first write (fillBlock) and the partial block's coverage (partialCoverage);
// every path ends a group of samples in depthGroup and a block in blockDone. All are
// HWY_INLINE: the generated code is that of one function, as before the split.
struct TriRaster {
  using DI = hn::ScalableTag<int32_t>;
  using DF = hn::ScalableTag<float>;
  using DU = hn::RebindToUnsigned<DI>;
  using VI = hn::Vec<DI>;
  using VF = hn::Vec<DF>;
  using MF = hn::Mask<DF>;
  using MI = hn::Mask<DI>;

  // a block's buffers and its samples beyond the tile edge (partial tiles): outside() has
  // the sign bit set in those lanes, like a failed edge
  struct BlockView {
    int limX, limY;
    bool clipTile;
    float* dep;
    uint32_t *ids, *cov;
    VI outside(VI iv, VI jv) const {
      const DI d;
      return hn::Or(hn::Sub(hn::Set(d, limX - 1), iv), hn::Sub(hn::Set(d, limY - 1), jv));
    }
  };

  TileRasterJob& job;
  const TriSetup& s;
  const VI iota, seven;
  const size_t N, chunks;
  const bool rowChunks;  // a chunk of N >= 8 samples is N / 8 whole block rows
  const VF vqa, vqb, vqc, vqMin, vqMax;
  const hn::Vec<DU> vtri;
  bool wrote = false;  // a sample of the triangle was stored

  TriRaster(TileRasterJob& j, const TriSetup& st, VI io, VI sv)
      : job(j), s(st), iota(io), seven(sv), N(hn::Lanes(DI())), chunks(kBlockPixels / N),
        rowChunks(N >= size_t(kBlock)), vqa(hn::Set(DF(), st.qa)), vqb(hn::Set(DF(), st.qb)),
        vqc(hn::Set(DF(), st.qc)), vqMin(hn::Set(DF(), st.qMin)), vqMax(hn::Set(DF(), st.qMax)),
        vtri(hn::Set(DU(), st.tri)) {}

  HWY_INLINE BlockView blockView(int blk, int bx, int by) const {
    const size_t at = size_t(blk) * kBlockPixels;
    const int limX = job.x1 - bx, limY = job.y1 - by;
    return BlockView{limX, limY, limX < kBlock || limY < kBlock, job.depth + at,
                     job.id ? job.id + at : nullptr, job.coverage ? job.coverage + at : nullptr};
  }

  // block-level hierarchical z: the plane's largest value over the block's samples
  HWY_INLINE float blockBound(int bx, int by) const {
    const float dx0 = float(bx - s.pxMin), dx1 = dx0 + 7, dy0 = float(by - s.pyMin), dy1 = dy0 + 7;
    const float ta = std::max(s.qa * dx0, s.qa * dx1), tb = std::max(s.qb * dy0, s.qb * dy1);
    const float mag = std::abs(s.qc) + std::abs(ta) + std::abs(tb);
    return std::min(s.qMax, s.qc + ta + tb + 1e-5f * mag);
  }

  // the depth plane at a group's samples, clamped to the vertices' range: q = qc + (qaDx +
  // qb * dy) with qaDx = qa * dx from qaDxOf (one formula for every path: bit-identical)
  HWY_INLINE VF planeAt(VF qaDx, VI jv, VI dyBase) const {
    const auto dy = hn::ConvertTo(DF(), hn::Add(dyBase, jv));
    return hn::Min(vqMax, hn::Max(vqMin, hn::Add(vqc, hn::Add(qaDx, hn::Mul(vqb, dy)))));
  }

  // qa * dx of a group: the block's value where every group has the same columns
  HWY_INLINE VF qaDxOf(VF qaDxBlock, VI dxBase, VI iv) const {
    return rowChunks ? qaDxBlock : hn::Mul(vqa, hn::ConvertTo(DF(), hn::Add(dxBase, iv)));
  }

  // One SIMD group c of a block (samples c * N ...): counts the covered samples (and
  // records them in the coverage debug), evaluates the depth plane, depth-tests and stores;
  // no branch (tiny triangles make the outcome data-dependent and unpredictable). Returns
  // the samples written.
  HWY_INLINE MF depthGroup(size_t c, VF qaDx, VI jv, MI covered, VI dyBase, const BlockView& bv) {
    const DI di;
    const DF df;
    const DU du;
    job.fragments += hn::CountTrue(di, covered);
    if (bv.cov) {
      const auto cv = hn::LoadU(du, bv.cov + c * N);
      hn::StoreU(hn::Add(cv, hn::IfThenElseZero(hn::RebindMask(du, covered), hn::Set(du, 1u))), du, bv.cov + c * N);
    }
    const auto q = planeAt(qaDx, jv, dyBase);
    // full-width stores of the merged values, not masked stores: the next triangle's loads
    // of this block (and blockDone's) are then forwarded from the store buffer; a load
    // that meets a pending masked store waits for it to reach the cache
    const auto old = hn::LoadU(df, bv.dep + c * N);
    const auto pass = hn::And(hn::RebindMask(df, covered), hn::Gt(q, old));
    hn::StoreU(hn::IfThenElse(pass, q, old), df, bv.dep + c * N);
    if (bv.ids)
      hn::StoreU(hn::IfThenElse(hn::RebindMask(du, pass), vtri, hn::LoadU(du, bv.ids + c * N)), du, bv.ids + c * N);
    return pass;
  }

  // after a block's groups: its farthest depth again where anything was written
  HWY_INLINE void blockDone(int blk, const float* dep, MF anyPass) {
    const DF df;
    if (hn::AllFalse(df, anyPass)) return;
    auto m = hn::LoadU(df, dep);
    for (size_t c = 1; c < chunks; ++c) m = hn::Min(m, hn::LoadU(df, dep + c * N));
    job.blockFar[blk] = hn::GetLane(hn::MinOfLanes(df, m));
    if (job.touched) job.touched[blk] = 1;
    wrote = true;
  }

  // A tiny triangle (sample bounding box under 8x8 pixels, so it meets at most 2x2 blocks:
  // the common case of dense meshes): no block classification and no branch per edge;
  // all three edges per chunk in int32 lanes. Bounds: |A|, |B| < 9 * 256 and every
  // sample of a block meeting the box lies within 17 pixels of every vertex, so
  // |E| < 2 * 2304 * 17 * 256 < 2^25. Returns whether any block passed hierarchical z.
  HWY_INLINE bool rasterTiny(int kbx0, int kbx1, int kby0, int kby1) {
    const DI di;
    const DF df;
    bool visited = false;
    // per triangle: edge steps per sample column and row, and the offsets of chunk 0's
    // samples from the block's first one (the same integers as evaluating each block anew)
    VI step[3], ea[3], eb[3], off0[3];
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
        const auto dxBase = hn::Set(di, bx - s.pxMin), dyBase = hn::Set(di, by - s.pyMin);
        // every chunk of the block, not only those meeting the triangle's rows: a fixed trip
        // count (no mispredicted loop exit per block: faster on AVX2 and AVX-512 alike in
        // bench_raster). Edge values at chunk 0's samples; where a chunk
        // is whole rows (N >= 8) the next chunk's are these plus N / 8 rows of B (exact
        // integers), otherwise re-evaluated.
        VI ev[3], eo[3];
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
          if (bv.clipTile) acc = hn::Or(acc, bv.outside(iv, jv));
          const auto covered = hn::Gt(acc, hn::Set(di, -1));
          anyPass = hn::Or(anyPass, depthGroup(c, qaDxOf(qaDxBlock, dxBase, iv), jv, covered, dyBase, bv));
          for (int k = 0; k < 3; ++k) ev[k] = hn::Add(ev[k], step[k]);
        }
        blockDone(blk, bv.dep, anyPass);
      }
    }
    return visited;
  }

  // Per block row, the span [spanLo, spanHi] of block columns the triangle can meet: block
  // kbx is outside edge k iff the edge's largest value over the block, r_k + A_k kbx with
  // A_k = 8 * 256 a_k, is negative. r_k (the value at block column 0 plus the block's
  // largest step) is exact in double (integers below 2^53, raster_internal.h); the bound
  // -r_k / A_k is rounded outward (floor for a lower, ceil for an upper bound), so the span
  // is conservative and every block in it still gets the exact test of classifyEdges. A
  // large triangle's bounding box in a tile holds many blocks it never meets (a floor split
  // by the near plane: three in four), which then cost no scalar edge test.
  HWY_INLINE void blockSpan(double sx0, int64_t sy, const double* edgeMax, const double* invStep, int kbx0,
                            int kbx1, int& spanLo, int& spanHi) const {
    spanLo = kbx0;
    spanHi = kbx1;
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
  }

  // The edge values at a block's first sample (sx, sy) and their range over the block:
  // false where the block is outside an edge; else the edges that cut the block in
  // partial[0 .. np).
  HWY_INLINE bool classifyEdges(int64_t sx, int64_t sy, int64_t* e0, int* partial, int& np) const {
    np = 0;
    for (int k = 0; k < 3; ++k) {
      e0[k] = s.a[k] * sx + s.b[k] * sy + s.c[k];
      const int64_t stepX = s.a[k] * (kSubPixel * (kBlock - 1)), stepY = s.b[k] * (kSubPixel * (kBlock - 1));
      const int64_t mn = e0[k] + std::min<int64_t>(0, stepX) + std::min<int64_t>(0, stepY);
      const int64_t mx = e0[k] + std::max<int64_t>(0, stepX) + std::max<int64_t>(0, stepY);
      if (mx < 0) return false;
      if (mn < 0) partial[np++] = k;
    }
    return true;
  }

  // The first write to a block the triangle covers entirely (floors, large triangles):
  // every stored q is 0 and every plane value at least qMin > 0, so every sample passes;
  // the same stores as the general loop without loads, tests or masks.
  HWY_INLINE void fillBlock(int blk, const BlockView& bv, VF qaDxBlock, VI dxBase, VI dyBase) {
    const DI di;
    const DF df;
    const DU du;
    auto m = hn::Set(df, s.qMax);
    for (size_t c = 0; c < chunks; ++c) {
      const auto p = hn::Add(iota, hn::Set(di, int32_t(c * N)));
      const auto q = planeAt(qaDxOf(qaDxBlock, dxBase, hn::And(p, seven)), hn::ShiftRight<3>(p), dyBase);
      hn::StoreU(q, df, bv.dep + c * N);
      if (bv.ids) hn::StoreU(vtri, du, bv.ids + c * N);
      m = hn::Min(m, q);
    }
    job.fragments += kBlockPixels;
    job.blockFar[blk] = hn::GetLane(hn::MinOfLanes(df, m));
    job.touched[blk] = 1;
    wrote = true;
  }

  // The coverage of group c (samples iv, jv of the block) by the block's partial edges:
  // the sign bit is clear in (E0 + b0) | (E1 + b1) | (E2 + b2) where covered; acc comes in
  // with the tile-edge lanes set.
  HWY_INLINE VI partialCoverage(size_t c, VI iv, VI jv, const int64_t* e0, const int* partial, int np,
                                VI acc) const {
    const DI di;
    if (s.small) {
      for (int t = 0; t < np; ++t) {
        const int k = partial[t];
        const auto e = hn::Add(hn::Set(di, int32_t(e0[k])),
                               hn::Add(hn::Mul(iv, hn::Set(di, int32_t(s.a[k] * kSubPixel))),
                                       hn::Mul(jv, hn::Set(di, int32_t(s.b[k] * kSubPixel)))));
        acc = hn::Or(acc, e);
      }
      return acc;
    }
    // large triangle: exact edge values, sign only
#if HWY_TARGET == HWY_SCALAR
    alignas(64) int32_t laneTmp[16];
    for (size_t l = 0; l < N; ++l) {
      const int pi = int(c * N + l) & 7, pj = int(c * N + l) >> 3;
      int64_t m = 0;
      for (int t = 0; t < np; ++t) {
        const int k = partial[t];
        m |= e0[k] + s.a[k] * (int64_t(pi) * kSubPixel) + s.b[k] * (int64_t(pj) * kSubPixel);
      }
      laneTmp[l] = m < 0 ? -1 : 0;
    }
    return hn::Or(acc, hn::Load(di, laneTmp));
#else
    (void)c;
    // in double lanes, two half vectors per chunk: every term is an integer below
    // 2^52 in magnitude (|E| < 2^51 by the fixed-point bounds of raster_internal.h),
    // so each product and sum is exact; the minimum over the partial edges,
    // demoted to float, keeps its sign bit (E = 0 gives +0: inside)
    const DF df;
    const hn::Repartition<double, DF> dd;
    const hn::Half<DI> dih;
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
    return hn::Or(acc, hn::BitCast(di, f));
#endif
  }

  // A triangle that is not tiny: block rows, their spans of block columns, and per block the
  // edge classification, hierarchical z and the fully covered or partial coverage walk.
  // Counts the triangle as rejected by hierarchical z where every block it met was.
  HWY_INLINE void rasterLarge(int kbx0, int kbx1, int kby0, int kby1, int py0, int py1) {
    const DI di;
    const DF df;
    bool anyVisited = false, anyHiz = false;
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
      int spanLo, spanHi;
      blockSpan(sx0, sy, edgeMax, invStep, kbx0, kbx1, spanLo, spanHi);
      for (int kbx = spanLo; kbx <= spanHi; ++kbx) {
        const int blk = kby * job.blocksX + kbx;
        const int bx = job.x0 + kbx * kBlock;
        const int64_t sx = int64_t(bx) * kSubPixel + kHalfPixel + job.sampleX;
        int64_t e0[3];
        int partial[3], np;
        if (!classifyEdges(sx, sy, e0, partial, np)) continue;
        // block-level hierarchical z, for the blocks the triangle meets
        if (job.hiz && blockBound(bx, by) <= job.blockFar[blk]) {
          ++job.blocksHizRejected;
          anyHiz = true;
          continue;
        }
        ++job.blocksTested;
        anyVisited = true;
        const BlockView bv = blockView(blk, bx, by);
        const auto dxBase = hn::Set(di, bx - s.pxMin), dyBase = hn::Set(di, by - s.pyMin);
        const auto qaDxBlock = hn::Mul(vqa, hn::ConvertTo(df, hn::Add(dxBase, hn::And(iota, seven))));
        if (np == 0 && !bv.clipTile && !bv.cov && job.touched && !job.touched[blk] && s.qMin > 0) {
          fillBlock(blk, bv, qaDxBlock, dxBase, dyBase);
          continue;
        }
        auto anyPass = hn::FirstN(df, 0);
        // only the chunks (groups of W samples, row-major) that meet the triangle's rows
        const int rowLo = std::max(py0, by) - by, rowHi = std::min(py1, by + kBlock - 1) - by;
        const size_t cLo = size_t(rowLo * kBlock) / N, cHi = size_t(rowHi * kBlock + kBlock - 1) / N;
        for (size_t c = cLo; c <= cHi; ++c) {
          const auto p = hn::Add(iota, hn::Set(di, int32_t(c * N)));
          const auto iv = hn::And(p, seven), jv = hn::ShiftRight<3>(p);
          auto acc = hn::Zero(di);
          if (bv.clipTile) acc = bv.outside(iv, jv);
          if (np) acc = partialCoverage(c, iv, jv, e0, partial, np, acc);
          const auto covered = hn::Gt(acc, hn::Set(di, -1));
          anyPass = hn::Or(anyPass, depthGroup(c, qaDxOf(qaDxBlock, dxBase, iv), jv, covered, dyBase, bv));
        }
        blockDone(blk, bv.dep, anyPass);
      }
    }
    if (anyHiz && !anyVisited) ++job.trianglesHizRejected;
  }
};

// Entry kSetupBatch-relative bi of a setup batch as one triangle's setup.
HWY_INLINE void batchEntry(const SetupBatch& sb, size_t bi, TriSetup& s) {
  for (int k = 0; k < 3; ++k) { s.a[k] = sb.a[k][bi]; s.b[k] = sb.b[k][bi]; s.c[k] = sb.c[k][bi]; }
  s.small = sb.small[bi] != 0;
  s.pxMin = sb.pxMin[bi]; s.pxMax = sb.pxMax[bi]; s.pyMin = sb.pyMin[bi]; s.pyMax = sb.pyMax[bi];
  s.qa = sb.qa[bi]; s.qb = sb.qb[bi]; s.qc = sb.qc[bi]; s.qMin = sb.qMin[bi]; s.qMax = sb.qMax[bi];
  s.tri = sb.tri[bi];
}

// The farthest depth stored anywhere in the tile (the smallest block value).
HWY_INLINE float tileFarthest(const TileRasterJob& job) {
  float far = job.blockFar[0];
  const int nb = job.blocksX * job.blocksY;
  for (int b = 1; b < nb; ++b) far = std::min(far, job.blockFar[b]);
  return far;
}

void RasterTileImpl(TileRasterJob& jobOut) {
  // a local copy: a store through the byte-typed `touched` may alias anything the compiler
  // cannot prove private, so with the caller's job every such store reloaded the job's
  // pointers and bounds; the counters go back at the end
  TileRasterJob job = jobOut;
  const hn::ScalableTag<int32_t> di;
  float tileFar = tileFarthest(job);
  unsigned writers = 0;
  const auto seven = hn::Set(di, 7);
  // Iota once: Highway 1.0.3 builds it through the stack (a store-forwarding stall per use)
  const auto iota = hn::Iota(di, 0);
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
    batchEntry(sb, bi, s);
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
    TriRaster tr(job, s, iota, seven);
    if (s.pxMax - s.pxMin < kBlock && s.pyMax - s.pyMin < kBlock) {
      if (!tr.rasterTiny(kbx0, kbx1, kby0, kby1)) ++job.trianglesHizRejected;
    } else {
      tr.rasterLarge(kbx0, kbx1, kby0, kby1, py0, py1);
    }
    // the tile's farthest depth, now and then
    if (tr.wrote && (++writers & 15) == 0) tileFar = tileFarthest(job);
  }
  jobOut.trianglesHizRejected = job.trianglesHizRejected;
  jobOut.blocksHizRejected = job.blocksHizRejected;
  jobOut.blocksTested = job.blocksTested;
  jobOut.fragments = job.fragments;
}

}  // namespace HWY_NAMESPACE
}  // namespace tegel::raster
HWY_AFTER_NAMESPACE();

#endif  // TEGEL_RASTER_TILE_RASTER_INL_H_

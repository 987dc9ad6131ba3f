// Resolve of a rasterized tile (resolveTile, raster_internal.h): for every sample with a
// triangle id, the pixel's ray intersected with that triangle (perspective-correct
// barycentrics and view depth); Gouraud samples get their colour here, flat and Phong
// samples go compacted to the shading batch. Per chunk of W samples: its triangles and how
// their records reach the lanes (chunkTriangles), the intersection (intersectChunk), the
// Gouraud colour, and the shading samples (appendShadingSamples).
// Per-target header (Highway's -inl.h pattern): include it after hwy/highway.h inside a
// foreach_target translation unit (raster/raster_simd.cpp).
#if defined(TEGEL_RASTER_RESOLVE_INL_H_) == defined(HWY_TARGET_TOGGLE)
#ifdef TEGEL_RASTER_RESOLVE_INL_H_
#undef TEGEL_RASTER_RESOLVE_INL_H_
#else
#define TEGEL_RASTER_RESOLVE_INL_H_
#endif
#ifndef TEGEL_CORE_HWY_POLICY_H_
#error "include core/hwy_policy.h first in the translation unit (the Highway target policy)"
#endif

#include <hwy/highway.h>

#include "core/simd_compress-inl.h"
#include "raster/raster_internal.h"

#include <cstdint>
#include <limits>
#include <vector>

HWY_BEFORE_NAMESPACE();
namespace tegel::raster {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

// The coherent case of a resolve chunk: every visible sample sees the same triangle
// (large triangles, floors), so scalar loads and broadcasts replace gathers. tri0: the
// first visible sample's triangle. validU: lanes with a triangle; tri: their ids (0 elsewhere).
template <class DI, class DU, class MU, class VI>
HWY_INLINE bool uniformChunk(DI di, DU du, MU validU, VI tri, const uint32_t* ids, int32_t& tri0) {
  tri0 = int32_t(ids[size_t(hn::FindFirstTrue(du, validU))]);
  return hn::AllTrue(di, hn::Or(hn::Not(hn::RebindMask(di, validU)), hn::Eq(tri, hn::Set(di, tri0))));
}

// The per-tile scratch of gatherAhead (meshes whose records exceed the caches): the
// triangle record (3 vertex indices, material << 2 | model) of every sample, by sample.
struct GatheredRecords {
  int32_t *rec0, *rec1, *rec2, *recM;
};

// Pass 1 of gatherAhead: the triangle records of every visible sample in non-uniform
// chunks, gathered for the whole tile first (independent loads: the misses of a
// million-triangle mesh overlap instead of each chunk waiting for its own id -> record ->
// vertex chain), and the vertex records they name prefetched (one per run of equal ids).
// Pass 2 (ResolveTileImpl) reads the records from this scratch.
HWY_INLINE GatheredRecords gatherRecordsAhead(const ResolveJob& job) {
  const hn::ScalableTag<float> df;
  const hn::RebindToSigned<decltype(df)> di;
  const hn::RebindToUnsigned<decltype(df)> du;
  const size_t N = hn::Lanes(df);
  const auto none = hn::Set(du, kNoTriangle);
  const int32_t* info = reinterpret_cast<const int32_t*>(job.triInfo);
  const float* attr = job.attr;
  const size_t np = size_t(job.blocksX) * job.blocksY * kBlockPixels;
  thread_local std::vector<int32_t> recBuf;
  if (job.gatherAhead && recBuf.size() < 4 * np) recBuf.resize(4 * np);
  GatheredRecords g;
  // offsets only into the scratch that exists: without gatherAhead recBuf may be empty, and
  // data() + np on its null pointer is undefined (UBSan, fuzz/corpus/pipeline/regress-*)
  g.rec0 = recBuf.data();
  g.rec1 = job.gatherAhead ? g.rec0 + np : g.rec0;
  g.rec2 = job.gatherAhead ? g.rec1 + np : g.rec0;
  g.recM = job.gatherAhead ? g.rec2 + np : g.rec0;
  for (size_t off = 0; job.gatherAhead && off < np; off += N) {
    const auto idv = hn::LoadU(du, job.id + off);
    const auto validU = hn::Ne(idv, none);
    if (hn::AllFalse(du, validU)) continue;
    const auto tri = hn::IfThenElseZero(hn::RebindMask(di, validU), hn::BitCast(di, idv));
    int32_t tri0;
    if (uniformChunk(di, du, validU, tri, job.id + off, tri0)) continue;  // pass 2 broadcasts
    const auto base = hn::ShiftLeft<2>(tri);
    hn::StoreU(hn::GatherIndex(di, info, base), di, g.rec0 + off);
    hn::StoreU(hn::GatherIndex(di, info, hn::Add(base, hn::Set(di, 1))), di, g.rec1 + off);
    hn::StoreU(hn::GatherIndex(di, info, hn::Add(base, hn::Set(di, 2))), di, g.rec2 + off);
    hn::StoreU(hn::GatherIndex(di, info, hn::Add(base, hn::Set(di, 3))), di, g.recM + off);
    uint32_t prev = kNoTriangle;
    for (size_t k = off; k < off + N; ++k) {
      const uint32_t t = job.id[k];
      if (t == kNoTriangle || t == prev) continue;
      prev = t;
      __builtin_prefetch(attr + size_t(g.rec0[k]) * kAttrStride);
      __builtin_prefetch(attr + size_t(g.rec1[k]) * kAttrStride);
      __builtin_prefetch(attr + size_t(g.rec2[k]) * kAttrStride);
    }
  }
  return g;
}

// The triangles of one resolve chunk and how their records reach the lanes: one triangle
// (uniform: broadcasts), a few (few: each one's records broadcast and blended into its
// lanes), or any number (gathers, or the gatherAhead scratch).
struct ChunkTriangles {
  using DF = hn::ScalableTag<float>;
  using DI = hn::RebindToSigned<DF>;
  using VI = hn::Vec<DI>;
  // A chunk of a few distinct triangles (tiny triangles of dense meshes) broadcasts each
  // one's records into its lanes: a 16-lane gather costs far more than the broadcast and
  // blend of one value (two instructions). Up to kFew triangles; more are gathered.
  static constexpr int kFew = 6;
  bool uniform = false, few = false;
  int32_t tri0 = 0;
  VI tri, i0, i1, i2, matModel;  // ids; vertex record offsets (gathers); record word 3
  int32_t sK[3];                 // uniform: vertex record offsets
  int nd = 0;
  int32_t dTri[kFew], dS[3][kFew], dMM[kFew];
  hn::Mask<DF> dMask[kFew];

  // a[at[d]] in triangle d's lanes
  HWY_INLINE hn::Vec<DF> blendFew(const float* a, const int32_t* at) const {
    const DF df;
    auto v = hn::Set(df, a[at[0]]);
    for (int d = 1; d < nd; ++d) v = hn::IfThenElse(dMask[d], hn::Set(df, a[at[d]]), v);
    return v;
  }
  // a value of vertex k (0, 1, 2) of each lane's triangle
  HWY_INLINE hn::Vec<DF> fetch(const float* a, int k) const {
    const DF df;
    if (uniform) return hn::Set(df, a[sK[k]]);
    const VI iK[3] = {i0, i1, i2};
    return few ? blendFew(a, dS[k]) : hn::GatherIndex(df, a, iK[k]);
  }
  // a per-triangle value
  HWY_INLINE hn::Vec<DF> fetchTri(const float* a) const {
    const DF df;
    if (uniform) return hn::Set(df, a[tri0]);
    return few ? blendFew(a, dTri) : hn::GatherIndex(df, a, tri);
  }
};

// Counts of the few-triangles attempts in a tile: tried while it pays, i.e. where most
// chunks hold more, the attempts stop after a few failures.
struct FewStats {
  size_t tried = 0, ok = 0;
};

// The triangles of the chunk at `off` (validI: lanes with a triangle, tri their ids).
HWY_INLINE void chunkTriangles(const ResolveJob& job, size_t off, hn::Mask<ChunkTriangles::DI> validI,
                               const GatheredRecords& g, FewStats& fs, ChunkTriangles& ct) {
  const ChunkTriangles::DF df;
  const ChunkTriangles::DI di;
  const hn::RebindToUnsigned<decltype(df)> du;
  const int32_t* info = reinterpret_cast<const int32_t*>(job.triInfo);
  ct.uniform = uniformChunk(di, du, hn::RebindMask(du, validI), ct.tri, job.id + off, ct.tri0);
  // triangle record (3 vertex indices, material << 2 | model): one line per triangle;
  // vertex records of 8 floats (position; normal, or Gouraud colour): half a line each
  const int32_t* t0 = info + 4 * size_t(ct.tri0);
  for (int k = 0; k < 3; ++k) ct.sK[k] = t0[k] * kAttrStride;
  // not for gatherAhead meshes, whose records pass 1 fetched (on the terrain and the
  // 1.3M-triangle icosphere broadcasts were slower)
  if (!ct.uniform && !job.gatherAhead && (fs.tried < 8 || fs.ok * 4 >= fs.tried)) {
    ++fs.tried;
    auto rem = validI;
    while (ct.nd < ChunkTriangles::kFew) {
      const int32_t t = int32_t(job.id[off + size_t(hn::FindFirstTrue(di, rem))]);
      const auto m = hn::And(rem, hn::Eq(ct.tri, hn::Set(di, t)));
      const int nd = ct.nd;
      ct.dTri[nd] = t;
      const int32_t* r = info + 4 * size_t(t);
      ct.dS[0][nd] = r[0] * kAttrStride; ct.dS[1][nd] = r[1] * kAttrStride; ct.dS[2][nd] = r[2] * kAttrStride;
      ct.dMM[nd] = r[3];
      ct.dMask[nd] = hn::RebindMask(df, m);
      ++ct.nd;
      rem = hn::AndNot(m, rem);
      if (hn::AllFalse(di, rem)) {
        ct.few = true;
        ++fs.ok;
        break;
      }
    }
  }
  if (ct.uniform) {
    ct.i0 = hn::Set(di, ct.sK[0]); ct.i1 = hn::Set(di, ct.sK[1]); ct.i2 = hn::Set(di, ct.sK[2]);
    ct.matModel = hn::Set(di, t0[3]);
  } else if (ct.few) {
    ct.matModel = hn::Set(di, ct.dMM[0]);
    for (int d = 1; d < ct.nd; ++d)
      ct.matModel = hn::IfThenElse(hn::RebindMask(di, ct.dMask[d]), hn::Set(di, ct.dMM[d]), ct.matModel);
    ct.i0 = ct.i1 = ct.i2 = hn::Zero(di);  // not read: fetch blends the broadcast records
  } else if (job.gatherAhead) {
    ct.i0 = hn::ShiftLeft<3>(hn::LoadU(di, g.rec0 + off));
    ct.i1 = hn::ShiftLeft<3>(hn::LoadU(di, g.rec1 + off));
    ct.i2 = hn::ShiftLeft<3>(hn::LoadU(di, g.rec2 + off));
    ct.matModel = hn::LoadU(di, g.recM + off);
  } else {
    const auto base = hn::ShiftLeft<2>(ct.tri);
    ct.i0 = hn::ShiftLeft<3>(hn::GatherIndex(di, info, base));
    ct.i1 = hn::ShiftLeft<3>(hn::GatherIndex(di, info, hn::Add(base, hn::Set(di, 1))));
    ct.i2 = hn::ShiftLeft<3>(hn::GatherIndex(di, info, hn::Add(base, hn::Set(di, 2))));
    ct.matModel = hn::GatherIndex(di, info, hn::Add(base, hn::Set(di, 3)));
  }
}

// What the resolve of one chunk has found per lane: the ray direction, the triangle's
// vertex positions, the barycentrics (w0, u, v) and the view depth t.
struct ChunkHit {
  using VF = hn::Vec<hn::ScalableTag<float>>;
  VF dx, dy, dz, ax, ay, az, bx, by, bz, cx, cy, cz, u, v, w0, t;
};

// Moeller-Trumbore with the ray origin at the eye; edge-on lanes (det ~ 0) get the centroid
// at the rasterizer's depth (1 / q from qv).
HWY_INLINE void intersectChunk(const ChunkTriangles& ct, const float* attr, hn::Vec<hn::ScalableTag<float>> qv,
                               ChunkHit& h) {
  const hn::ScalableTag<float> df;
  const auto zero = hn::Zero(df), one = hn::Set(df, 1.0f), third = hn::Set(df, 1.0f / 3.0f);
  const auto inf = hn::Set(df, std::numeric_limits<float>::infinity());
  const auto dx = h.dx, dy = h.dy, dz = h.dz;
  const auto ax = ct.fetch(attr, 0), ay = ct.fetch(attr + 1, 0), az = ct.fetch(attr + 2, 0);
  const auto bxv = ct.fetch(attr, 1), byv = ct.fetch(attr + 1, 1), bz = ct.fetch(attr + 2, 1);
  const auto cx = ct.fetch(attr, 2), cy = ct.fetch(attr + 1, 2), cz = ct.fetch(attr + 2, 2);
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
  // the two rare fix-ups only where a lane needs them: a division per chunk each
  // otherwise, on the divider the 1 / det above and the lighting kernel also use
  u = hn::Max(zero, u);
  v = hn::Max(zero, v);
  if (!hn::AllFalse(df, bad)) {
    u = hn::IfThenElse(bad, third, u);
    v = hn::IfThenElse(bad, third, v);
    t = hn::IfThenElse(bad, hn::Div(one, qv), t);
  }
  const auto uv = hn::Add(u, v);
  const auto over = hn::Gt(uv, one);
  if (!hn::AllFalse(df, over)) {
    const auto k = hn::IfThenElse(over, hn::Div(one, uv), one);
    u = hn::Mul(u, k);
    v = hn::Mul(v, k);
  }
  h.ax = ax; h.ay = ay; h.az = az;
  h.bx = bxv; h.by = byv; h.bz = bz;
  h.cx = cx; h.cy = cy; h.cz = cz;
  h.u = u;
  h.v = v;
  h.w0 = hn::Sub(hn::Sub(one, u), v);
  h.t = t;
}

// A vertex attribute interpolated at the hits: w0 a0 + u a1 + v a2.
HWY_INLINE hn::Vec<hn::ScalableTag<float>> lerpVertices(const ChunkTriangles& ct, const ChunkHit& h,
                                                       const float* a) {
  return hn::Add(hn::Add(hn::Mul(h.w0, ct.fetch(a, 0)), hn::Mul(h.u, ct.fetch(a, 1))), hn::Mul(h.v, ct.fetch(a, 2)));
}

// Appends the flat and Phong lanes (isS) of a chunk to the shading batch (compacted, SoA):
// position (the hit point, or the centroid for flat), normal (interpolated, or the face's
// for flat and Phong-face models), eye vector, material and tile pixel. Returns how many.
HWY_INLINE size_t appendShadingSamples(ResolveJob& job, size_t n, const ChunkTriangles& ct, const ChunkHit& h,
                                       hn::Mask<ChunkTriangles::DI> isS, hn::Vec<ChunkTriangles::DI> model,
                                       hn::Vec<ChunkTriangles::DI> pixel) {
  namespace hs = tegel::simd::HWY_NAMESPACE;
  const hn::ScalableTag<float> df;
  const hn::RebindToSigned<decltype(df)> di;
  const hn::RebindToUnsigned<decltype(df)> du;
  const auto third = hn::Set(df, 1.0f / 3.0f);
  const auto flat = hn::Set(di, 0), phongFace = hn::Set(di, 3);
  const auto isF = hn::RebindMask(df, hn::Eq(model, flat));
  const auto useFace = hn::RebindMask(df, hn::Or(hn::Eq(model, flat), hn::Eq(model, phongFace)));
  // position: the hit point (Phong) or the centroid (flat)
  const auto cxs = hn::Mul(hn::Add(hn::Add(h.ax, h.bx), h.cx), third);
  const auto cys = hn::Mul(hn::Add(hn::Add(h.ay, h.by), h.cy), third);
  const auto czs = hn::Mul(hn::Add(hn::Add(h.az, h.bz), h.cz), third);
  const auto px = hn::IfThenElse(isF, cxs, hn::Mul(h.t, h.dx));
  const auto py = hn::IfThenElse(isF, cys, hn::Mul(h.t, h.dy));
  const auto pz = hn::IfThenElse(isF, czs, hn::Mul(h.t, h.dz));
  hn::Vec<decltype(df)> nx, ny, nz;
  const auto sm = hn::RebindMask(df, isS);
  if (hn::AllTrue(df, hn::Or(useFace, hn::Not(sm)))) {
    nx = ct.fetchTri(job.fnx); ny = ct.fetchTri(job.fny); nz = ct.fetchTri(job.fnz);
  } else {
    nx = lerpVertices(ct, h, job.attr + 3); ny = lerpVertices(ct, h, job.attr + 4); nz = lerpVertices(ct, h, job.attr + 5);
    if (!hn::AllFalse(df, hn::And(useFace, sm))) {
      nx = hn::IfThenElse(useFace, ct.fetchTri(job.fnx), nx);
      ny = hn::IfThenElse(useFace, ct.fetchTri(job.fny), ny);
      nz = hn::IfThenElse(useFace, ct.fetchTri(job.fnz), nz);
    }
  }
  const auto mat = hn::ShiftRight<2>(ct.matModel);
  hs::compressStore(px, sm, df, job.sPx + n);
  hs::compressStore(py, sm, df, job.sPy + n);
  hs::compressStore(pz, sm, df, job.sPz + n);
  hs::compressStore(nx, sm, df, job.sNx + n);
  hs::compressStore(ny, sm, df, job.sNy + n);
  hs::compressStore(nz, sm, df, job.sNz + n);
  hs::compressStore(hn::Neg(px), sm, df, job.sEx + n);
  hs::compressStore(hn::Neg(py), sm, df, job.sEy + n);
  hs::compressStore(hn::Neg(pz), sm, df, job.sEz + n);
  hs::compressStore(hn::BitCast(du, mat), hn::RebindMask(du, isS), du, job.sMaterial + n);
  return hs::compressStore(hn::BitCast(du, pixel), hn::RebindMask(du, isS), du, job.sPixel + n);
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
  const auto inf = hn::Set(df, std::numeric_limits<float>::infinity());
  const auto bgR = hn::Set(df, job.background[0]), bgG = hn::Set(df, job.background[1]),
             bgB = hn::Set(df, job.background[2]);
  const auto none = hn::Set(du, kNoTriangle);
  const auto seven = hn::Set(di, 7);
  const auto gouraud = hn::Set(di, 1);
  const auto iota = hn::Iota(di, 0);  // once (see RasterTileImpl)
  size_t n = 0, visible = 0;
  FewStats fewStats;  // chunks of a few triangles (see ChunkTriangles)
  const GatheredRecords g = gatherRecordsAhead(job);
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
        ChunkTriangles ct;
        ct.tri = hn::IfThenElseZero(validI, hn::BitCast(di, idv));
        chunkTriangles(job, off, validI, g, fewStats, ct);
        // the sample's ray direction
        ChunkHit h;
        const auto p = hn::Add(iota, hn::Set(di, int32_t(c * N)));
        const auto sx = hn::Add(hn::Mul(vax, hn::Add(hn::Set(df, bx), hn::ConvertTo(df, hn::And(p, seven)))), vbx);
        const auto sy = hn::Add(hn::Mul(vay, hn::Add(hn::Set(df, by), hn::ConvertTo(df, hn::ShiftRight<3>(p)))), vby);
        h.dx = hn::Add(f0, hn::Add(hn::Mul(sx, r0), hn::Mul(sy, u0)));
        h.dy = hn::Add(f1, hn::Add(hn::Mul(sx, r1), hn::Mul(sy, u1)));
        h.dz = hn::Add(f2, hn::Add(hn::Mul(sx, r2), hn::Mul(sy, u2)));
        intersectChunk(ct, job.attr, hn::LoadU(df, job.q + off), h);
        hn::StoreU(hn::IfThenElse(valid, h.t, inf), df, job.depth + off);
        const auto model = hn::And(ct.matModel, hn::Set(di, 3));
        const auto isG = hn::And(validI, hn::Eq(model, gouraud));
        if (!hn::AllFalse(di, isG)) {
          const auto m = hn::RebindMask(df, isG);
          hn::BlendedStore(lerpVertices(ct, h, job.attr + 3), m, df, job.outR + off);  // Gouraud vertices
          hn::BlendedStore(lerpVertices(ct, h, job.attr + 4), m, df, job.outG + off);  // keep their colour
          hn::BlendedStore(lerpVertices(ct, h, job.attr + 5), m, df, job.outB + off);  // where normals go
        }
        const auto isS = hn::AndNot(isG, validI);  // flat or Phong: through the kernel
        if (hn::AllFalse(di, isS)) continue;
        n += appendShadingSamples(job, n, ct, h, isS, model, hn::Add(p, hn::Set(di, int32_t(blk))));
      }
    }
  }
  job.count = n;
  job.visible = visible;
}

}  // namespace HWY_NAMESPACE
}  // namespace tegel::raster
HWY_AFTER_NAMESPACE();

#endif  // TEGEL_RASTER_RESOLVE_INL_H_

// SIMD kernels of the raster backend, compiled for every x86 target by Highway's
// foreach_target with runtime dispatch (HWY_DYNAMIC_DISPATCH), so one binary runs AVX-512,
// AVX2 or SSE4. The kernels live in per-target headers by pipeline stage:
//   raster/tri_setup-inl.h     triangle setup (edge functions, depth plane), scalar and batched
//   raster/tile_raster-inl.h   per-tile visibility: hierarchical z, block coverage, depth test
//   raster/resolve-inl.h       visible samples: barycentrics, depth, Gouraud colour, shading batch
//   raster/tile_output-inl.h   block layout to framebuffer rows; depth-only output
// This file instantiates them per target, exports and dispatches them, and holds the scalar
// reference rasterizer (rasterTileScalar) the SIMD kernel is tested against.
// Conventions (fixed point, fill rule, q = 1/w depth, 8x8 block layout): raster_internal.h.
#include "core/hwy_policy.h"

#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "raster/raster_simd.cpp"
#include <hwy/foreach_target.h>  // IWYU pragma: keep
#include <hwy/highway.h>

#include "raster/raster_internal.h"
#include "raster/resolve-inl.h"
#include "raster/tile_output-inl.h"
#include "raster/tile_raster-inl.h"
#include "raster/tri_setup-inl.h"

#include <algorithm>
#include <cstdint>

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

// The hierarchical z-buffer rasterizer backend (`--backend raster`).
//
// Pipeline per frame (see raster_backend.cpp for the details and raster_internal.h for the
// fixed-point, fill-rule and depth conventions):
//   vertex stage (SIMD, camera-relative) -> clip (near plane, guard band) and cull
//   (back-face, frustum, zero-area, NaN) -> bin into the scheduler's tiles (per-chunk bins
//   merged in triangle order) -> per tile: hierarchical z + 8x8 SIMD block coverage into a
//   visibility buffer (depth, triangle id) -> one shading pass over the visible samples
//   through core shadeBatch (flat, Gouraud, Phong) -> resolve (box filter over spp samples).
// Local lighting only: shadows, mirrors and transparency are dropped with a reason.
#pragma once

#include "core/backend.h"

namespace tegel {

// The raster counters in Counters::backend (rasterCounterGroup names them in --stats).
enum RasterCounter : size_t {
  kTrianglesIn, kTrianglesCulledBackface, kTrianglesCulledFrustum, kTrianglesClipped, kTrianglesDegenerate,
  kTrianglesHizRejected, kBlocksHizRejected, kBlocksTested, kFragments, kPixelsShaded, kRasterCounterCount
};
static_assert(kRasterCounterCount <= kBackendCounterSlots);
const CounterGroup& rasterCounterGroup();

// The rasterizer's own settings: the first three are command-line knobs (cli/backends.cpp),
// the rest are set by tests and benchmarks.
struct RasterConfig {
  int tessellation = -1;       // --tessellation: sphere level for every sphere (-1: each sphere's own)
  bool hiz = true;             // hierarchical-z culling (--no-hiz turns it off; for testing)
  bool coverageDebug = false;  // --coverage-debug: count coverage per pixel into Framebuffer::cost
  bool depthOnly = false;  // visibility only: writes fb.depth (view depth), colour untouched
  // The resolve stage gathers a tile's triangle records ahead of shading and prefetches
  // their vertex records when the scene's records (16 B per triangle, 32 B per vertex) are
  // at least this large: beyond the caches that hides the misses, within them it is extra
  // work. Results are the same either way (tests force it on and off).
  size_t gatherAheadBytes = size_t(8) << 20;
};

std::unique_ptr<Backend> createRasterBackend();
std::unique_ptr<Backend> createRasterBackend(const RasterConfig& config);

}  // namespace tegel

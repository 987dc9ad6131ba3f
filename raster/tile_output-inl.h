// Output of a rasterized tile out of the block layout (raster_internal.h): colour rows
// interleaved for the framebuffer (interleaveRow) and the depth-only output (depthTile) of
// depth passes. Per-target header (Highway's -inl.h pattern): include it after
// hwy/highway.h inside a foreach_target translation unit (raster/raster_simd.cpp).
#if defined(TEGEL_RASTER_TILE_OUTPUT_INL_H_) == defined(HWY_TARGET_TOGGLE)
#ifdef TEGEL_RASTER_TILE_OUTPUT_INL_H_
#undef TEGEL_RASTER_TILE_OUTPUT_INL_H_
#else
#define TEGEL_RASTER_TILE_OUTPUT_INL_H_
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


HWY_BEFORE_NAMESPACE();
namespace tegel::raster {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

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

#endif  // TEGEL_RASTER_TILE_OUTPUT_INL_H_

// Framebuffer: linear RGB float colour plus view depth, and an optional per-pixel cost
// channel (rays traced or traversal steps) for heatmaps, and the AOV planes asked for
// (core/aov.h; none by default). Row 0 is the top of the image.
#pragma once

#include "memory.h"
#include "types.h"

#include <vector>

namespace tegel {

// The framebuffer planes: on huge pages from 2 MiB up, 64-byte aligned below (core/memory.h),
// so a tile row whose first pixel is on a cache-line boundary is written in whole lines,
// and a tile's rows do not each cost a TLB miss.
template <class T>
using PlaneVector = HugeVector<T>;

struct Framebuffer {
  int width = 0, height = 0;
  PlaneVector<float> rgb;       // 3 * width * height, linear
  PlaneVector<float> depth;     // width * height, distance along the view axis; +inf = none
  PlaneVector<uint32_t> cost;   // width * height, backend-defined work units (0 if unused)
  // true when every cost word is known to be 0: set by resize (when it reallocates) and
  // clear(); the Renderer keeps it (Backend::writesCost). Code that writes `cost` outside
  // a backend's renderTile must set it to false.
  bool costZero = true;
  // AOV planes (core/aov.h AovLayer bits): set `aovs` before resize(); only the planes of
  // the layers in it are allocated (the others stay empty). Written by Backend::renderAov.
  uint32_t aovs = 0;
  PlaneVector<float> aovDepth;     // width * height, view-axis depth at the pixel centre
  PlaneVector<float> aovNormal;    // 3 * width * height
  PlaneVector<float> aovAlbedo;    // 3 * width * height
  PlaneVector<uint32_t> objectId;  // width * height
  PlaneVector<uint32_t> triangleId;

  Framebuffer() = default;
  Framebuffer(int w, int h) { resize(w, h); }
  void resize(int w, int h);  // keeps the contents when the size and aovs are unchanged (call clear)
  void clear(const Vec3& background);
  // clear() restricted to the rectangle [x0, x1) x [y0, y1) (one tile: the renderer clears
  // each tile on its worker right before the backend writes it, in parallel and cache-hot)
  // `keep`: channels left as they are (bit 1 rgb, 2 depth, 4 cost; Backend::kChannel*)
  void clearRect(const Vec3& background, int x0, int y0, int x1, int y1, uint32_t keep = 0);
  float* pixel(int x, int y) { return &rgb[3 * (size_t(y) * width + x)]; }
  const float* pixel(int x, int y) const { return &rgb[3 * (size_t(y) * width + x)]; }
  void set(int x, int y, const Vec3f& c) {
    float* p = pixel(x, y);
    p[0] = c.x; p[1] = c.y; p[2] = c.z;
  }
  // The AOV planes' "nothing seen" values at pixel i (+inf depth, zero elsewhere).
  void clearAov(size_t i);
  // First pixel whose colour or depth is NaN/Inf-colour (depth may be +inf): {-1,-1} if none.
  std::pair<int, int> firstInvalidPixel() const;

 private:
  uint32_t allocatedAovs_ = 0;
};

}  // namespace tegel

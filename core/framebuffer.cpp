#include "framebuffer.h"

#include <cmath>
#include <limits>

namespace tegel {

void Framebuffer::resize(int w, int h) {
  if (w == width && h == height && rgb.size() == size_t(3) * w * h) return;  // clear() resets
  width = w;
  height = h;
  rgb.assign(size_t(3) * w * h, 0.f);
  depth.assign(size_t(w) * h, std::numeric_limits<float>::infinity());
  cost.assign(size_t(w) * h, 0u);
}

void Framebuffer::clear(const Vec3& bg) { clearRect(bg, 0, 0, width, height); }

void Framebuffer::clearRect(const Vec3& bg, int x0, int y0, int x1, int y1, uint32_t keep) {
  const float r = float(bg.x), g = float(bg.y), b = float(bg.z);
  for (int y = y0; y < y1; ++y) {
    if (!(keep & 1)) {
      float* p = pixel(x0, y);
      for (int x = 0; x < x1 - x0; ++x) {
        p[3 * x + 0] = r;
        p[3 * x + 1] = g;
        p[3 * x + 2] = b;
      }
    }
    const size_t row = size_t(y) * width;
    if (!(keep & 2))
      std::fill(depth.begin() + row + x0, depth.begin() + row + x1, std::numeric_limits<float>::infinity());
    if (!(keep & 4)) std::fill(cost.begin() + row + x0, cost.begin() + row + x1, 0u);
  }
}

std::pair<int, int> Framebuffer::firstInvalidPixel() const {
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const float* p = pixel(x, y);
      const float d = depth[size_t(y) * width + x];
      if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2]) || std::isnan(d) ||
          d == -std::numeric_limits<float>::infinity())
        return {x, y};
    }
  return {-1, -1};
}

}  // namespace tegel

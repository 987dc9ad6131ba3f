#include "framebuffer.h"

#include "aov.h"

#include <cmath>
#include <cstring>
#include <limits>
#include <type_traits>
#if defined(__SSE2__)
#include <immintrin.h>
#endif

namespace tegel {
namespace {

// Fills n 32-bit words with `bits` using non-temporal stores where the row is long enough:
// a cleared channel is read only after the frame (image output), so fetching its lines
// first (read-for-ownership) would double the memory traffic. clearRect ends with sfence.
void streamFill(void* dst, size_t n, uint32_t bits) {
  auto* p = static_cast<uint32_t*>(dst);
#if defined(__SSE2__)
  size_t i = 0;
  for (; i < n && (reinterpret_cast<uintptr_t>(p + i) & 15) != 0; ++i) p[i] = bits;
  const __m128i v = _mm_set1_epi32(int(bits));
  for (; i + 4 <= n; i += 4) _mm_stream_si128(reinterpret_cast<__m128i*>(p + i), v);
  for (; i < n; ++i) p[i] = bits;
#else
  for (size_t i = 0; i < n; ++i) p[i] = bits;
#endif
}

uint32_t floatBits(float f) {
  uint32_t u;
  std::memcpy(&u, &f, 4);
  return u;
}

}  // namespace

void Framebuffer::resize(int w, int h) {
  if (w == width && h == height && rgb.size() == size_t(3) * w * h && aovs == allocatedAovs_)
    return;  // clear() resets
  width = w;
  height = h;
  const size_t n = size_t(w) * h;
  rgb.assign(3 * n, 0.f);
  depth.assign(n, std::numeric_limits<float>::infinity());
  cost.assign(n, 0u);
  costZero = true;
  // only the layers asked for (a plane not asked for is freed, not kept)
  auto plane = [&](auto& v, uint32_t bit, size_t per, auto value) {
    if (aovs & bit) v.assign(per * n, value);
    else v = std::remove_reference_t<decltype(v)>();
  };
  plane(aovDepth, kAovDepth, 1, std::numeric_limits<float>::infinity());
  plane(aovNormal, kAovNormal, 3, 0.f);
  plane(aovAlbedo, kAovAlbedo, 3, 0.f);
  plane(objectId, kAovObjectId, 1, 0u);
  plane(triangleId, kAovTriangleId, 1, 0u);
  allocatedAovs_ = aovs;
}

void Framebuffer::clearAov(size_t i) {
  if (!aovDepth.empty()) aovDepth[i] = std::numeric_limits<float>::infinity();
  if (!aovNormal.empty()) aovNormal[3 * i] = aovNormal[3 * i + 1] = aovNormal[3 * i + 2] = 0.f;
  if (!aovAlbedo.empty()) aovAlbedo[3 * i] = aovAlbedo[3 * i + 1] = aovAlbedo[3 * i + 2] = 0.f;
  if (!objectId.empty()) objectId[i] = 0;
  if (!triangleId.empty()) triangleId[i] = 0;
}

void Framebuffer::clear(const Vec3& bg) {
  clearRect(bg, 0, 0, width, height);
  costZero = true;
  if (aovs)
    for (size_t i = 0; i < size_t(width) * height; ++i) clearAov(i);
}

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
    if (!(keep & 2)) streamFill(depth.data() + row + x0, size_t(x1 - x0), floatBits(std::numeric_limits<float>::infinity()));
    if (!(keep & 4)) streamFill(cost.data() + row + x0, size_t(x1 - x0), 0u);
  }
#if defined(__SSE2__)
  _mm_sfence();
#endif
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

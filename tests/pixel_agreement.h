// The pixel-fraction agreement criterion of the backend tests: the fraction of pixels
// whose linear value, clamped to [0,1] (what a display shows), differs from the
// reference's by more than `tol` in some channel. PSNR averages the error over the whole
// image, so a wrong object covering a few percent of it can still score 35 dB; this
// counts the pixels that are visibly wrong instead. Agreement means at most 0.5% of the
// pixels (room for silhouette and edge pixels) are off by more than 0.05.
#pragma once

#include "core/framebuffer.h"

#include <algorithm>
#include <cmath>
#include <cstddef>

namespace tegel {

inline constexpr double kAgreeTolerance = 0.05;
inline constexpr double kAgreeMaxFraction = 0.005;

// Fraction of pixels of `test` off from `ref` by more than `tol` in some channel; 1 when
// the sizes differ.
inline double fractionOff(const Framebuffer& ref, const Framebuffer& test, double tol = kAgreeTolerance) {
  if (ref.width != test.width || ref.height != test.height || ref.width * ref.height == 0) return 1.0;
  const size_t n = size_t(ref.width) * size_t(ref.height);
  auto clamp01 = [](float v) { return std::isnan(v) ? 0.0 : std::clamp(double(v), 0.0, 1.0); };
  size_t off = 0;
  for (size_t i = 0; i < n; ++i) {
    bool bad = false;
    for (int c = 0; c < 3; ++c)
      bad |= std::abs(clamp01(ref.rgb[3 * i + c]) - clamp01(test.rgb[3 * i + c])) > tol;
    off += bad ? 1 : 0;
  }
  return double(off) / double(n);
}

}  // namespace tegel

// The pixel-fraction agreement criterion of the backend tests: the fraction of pixels
// whose linear value, clamped to [0,1] (what a display shows), differs from the
// reference's by more than `tol` in some channel. PSNR averages the error over the whole
// image, so a wrong object covering a few percent of it can still score 35 dB; this
// counts the pixels that are visibly wrong instead. Agreement means at most 0.5% of the
// pixels (room for silhouette and edge pixels) are off by more than 0.05.
#pragma once

#include "core/framebuffer.h"
#include "core/image_io.h"
#include "core/image_metrics.h"

#include <algorithm>
#include <cmath>
#include <cstddef>

namespace tegel {

inline constexpr double kAgreeTolerance = kOffThreshold;
inline constexpr double kAgreeMaxFraction = 0.005;

// Fraction of pixels of `test` off from `ref` by more than `tol` in some channel
// (core/image_metrics.h countOffPixels); 1 when the sizes differ.
inline double fractionOff(const Framebuffer& ref, const Framebuffer& test, double tol = kAgreeTolerance) {
  if (ref.width != test.width || ref.height != test.height || ref.width * ref.height == 0) return 1.0;
  return double(countOffPixels(toImage(ref), toImage(test), tol)) / (double(ref.width) * ref.height);
}

}  // namespace tegel

// Image error metrics against a reference: LDR-FLIP, PSNR, mean relative error, maximum
// error and the fraction of visibly changed 8-bit pixels; used by `tegel compare`,
// `tegel sweep` and the image tests.
//
// Conventions:
// - Inputs are linear RGB float images (core/image_io.h Image, row 0 at the top), as
//   readImage returns them (8-bit files are sRGB-decoded there). Every metric first clamps
//   both images to [0,1], i.e. it measures what an 8-bit display of the image shows.
// - LDR-FLIP: P. Andersson, J. Nilsson, T. Akenine-Moller, M. Oskarsson, K. Astrom,
//   M. D. Fairchild, "FLIP: A Difference Evaluator for Alternating Images", Proc. ACM
//   Comput. Graph. Interact. Tech. 3(2), article 15 (HPG 2020), with the separable
//   filters of P. Andersson, "Separated Convolutions in FLIP" (NVlabs/flip
//   misc/separatedConvolutions.pdf, 2022) and NVIDIA's errata (feature input divided by
//   116). Computed in 32-bit float like the official code; pooled in double. Symmetric.
// - PSNR is computed on the sRGB-encoded 8-bit values (what a PNG holds):
//   10 log10(255^2 / MSE) over all pixels and the three channels; +inf for equal images.
// - Mean relative error: mean over pixels and channels of |t - r| / (r + 0.01) on the
//   clamped linear values (0.01 keeps black reference pixels from dividing by zero).
// - Max error: the largest per-channel |t - r| on the clamped linear values.
// - diff2: fraction of pixels whose sRGB 8-bit value differs by more than 2 in any channel.
// - off: fraction of pixels with a clamped linear channel differing by more than
//   kOffThreshold (0.05): the backends-agree criterion of the differential tests.
#pragma once

#include "image_io.h"

#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace tegel {

// FLIP's default viewing conditions: a 0.7 m wide, 3840-pixel monitor seen from 0.7 m.
double flipPpd(double distanceM, double monitorWidthM, double monitorWidthPx);
inline const double kFlipDefaultPpd = flipPpd(0.7, 0.7, 3840.0);  // 67.0206

struct FlipResult {
  int width = 0, height = 0;
  std::vector<float> map;  // per-pixel error in [0,1], row 0 at the top
  double mean = 0, minimum = 0, maximum = 0;
  // Weighted percentiles as the FLIP tool reports them: sort the values; the first value
  // at which the running sum reaches p times the total sum.
  double weightedQ1 = 0, weightedMedian = 0, weightedQ3 = 0;
};

// LDR-FLIP error of `test` against `reference` (same size, else InputError) at `ppd`
// pixels per degree. `where` names the inputs in error messages.
FlipResult computeFlip(const Image& reference, const Image& test, double ppd = kFlipDefaultPpd,
                       const std::string& where = "flip");
// Weighted percentile of a FLIP map (p in [0,1]) by the tool's sorted-sum rule.
double flipWeightedPercentile(const std::vector<float>& map, double p);

// Magma colour of a FLIP value: the 256-entry matplotlib magma table, index int(255 v + 0.5).
std::array<uint8_t, 3> magma(float v);
// The FLIP map as an 8-bit magma-coloured RGB image (row 0 at the top).
std::vector<uint8_t> flipMagma(const FlipResult& flip);
void writeFlipMap(const std::filesystem::path& p, const FlipResult& flip);

// Simple metrics (see the header comment for the exact definitions).
struct SimpleMetrics {
  double psnr = 0;       // dB on sRGB 8-bit values; +inf when equal
  double mre = 0;        // mean relative error, linear
  double maxError = 0;   // largest channel difference, linear
  double diff2 = 0;      // fraction of pixels with an 8-bit channel differing by > 2
  size_t diff2Pixels = 0;
  double off = 0;        // fraction of pixels with a linear channel differing by > kOffThreshold
  size_t offPixels = 0;
};
constexpr double kOffThreshold = 0.05;
// Pixels of `test` with some clamped linear channel more than `threshold` from `reference`.
size_t countOffPixels(const Image& reference, const Image& test, double threshold = kOffThreshold);
// Per pixel (row-major), 1 where countOffPixels counts it.
std::vector<uint8_t> offPixelMask(const Image& reference, const Image& test, double threshold = kOffThreshold);
SimpleMetrics computeSimpleMetrics(const Image& reference, const Image& test,
                                   const std::string& where = "compare");

// Every metric at once; `flipOut` (optional) receives the full FLIP result with its map.
struct ImageMetrics {
  double flipMean = 0;
  SimpleMetrics simple;
};
ImageMetrics compareImages(const Image& reference, const Image& test, double ppd = kFlipDefaultPpd,
                           FlipResult* flipOut = nullptr, const std::string& where = "compare");

// Clamps a linear image to [0,1] (NaN -> 0): what an 8-bit display shows.
Image clampedImage(const Image& img);

}  // namespace tegel

// Where a backend puts the samples of a pixel (render.aa, docs/scene-format.md), shared by
// every backend so that two backends given the same pattern trace or rasterize the same
// points:
//  - Stratified (the ray tracers' default): spp 1 is the pixel centre; spp > 1 an nx x ny
//    grid of strata (nx * ny = spp, ny the largest divisor <= sqrt(spp)), one sample per
//    stratum jittered by a hash of (x, y, sample index) only, so any tile or thread split
//    gives the same points.
//  - Fixed: the same offsets in every pixel, the rasterizer's only pattern (it rasterizes
//    every triangle at fixed sample offsets): the pixel centre; 2x and 4x the Direct3D
//    standard patterns; otherwise n-rooks with golden-ratio rows. On the 1/256-pixel grid.
// Pixel colour is the box-filtered mean of the samples, in sample order.
#pragma once

#include <cmath>
#include <cstdint>
#include <utility>
#include <vector>

namespace tegel {

enum class AaPattern : uint8_t { Stratified, Fixed };

// splitmix64 finaliser (Steele, Lea and Flood, "Fast splittable pseudorandom number
// generators", OOPSLA 2014): a bijective 64-bit mix, used as a stateless hash.
inline uint64_t mix64(uint64_t z) {
  z += 0x9E3779B97F4A7C15ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}
inline double unitFromBits(uint64_t h) { return double(h >> 11) * 0x1.0p-53; }  // [0, 1)

// Stratified grid for spp samples: nx * ny = spp with ny the largest divisor <= sqrt(spp).
inline void strataFor(int spp, int& nx, int& ny) {
  ny = 1;
  for (int d = 1; d * d <= spp; ++d)
    if (spp % d == 0) ny = d;
  nx = spp / ny;
}

// The fixed pattern: offsets from the pixel centre in 1/256 pixel (x right, y down).
inline std::vector<std::pair<int32_t, int32_t>> fixedPatternOffsets(int spp) {
  if (spp <= 1) return {{0, 0}};
  if (spp == 2) return {{64, 64}, {-64, -64}};                             // D3D 2x
  if (spp == 4) return {{-32, -96}, {96, -32}, {-96, 32}, {32, 96}};       // D3D 4x rotated grid
  std::vector<std::pair<int32_t, int32_t>> o;
  for (int k = 0; k < spp; ++k) {
    const double fx = (k + 0.5) / spp;
    const double gy = (k + 0.5) * 0.6180339887498949;
    const double fy = gy - std::floor(gy);
    o.push_back({int32_t(std::lround(fx * 256)) - 128, int32_t(std::lround(fy * 256)) - 128});
  }
  return o;
}

// Position of sample s within pixel (x, y), in [0, 1)^2 from its top-left corner.
// `fixed` is fixedPatternOffsets(spp) for AaPattern::Fixed, empty for Stratified.
inline void samplePosition(const std::vector<std::pair<int32_t, int32_t>>& fixed, int x, int y, int s,
                           int spp, int nx, int ny, double& sx, double& sy) {
  if (spp <= 1) {
    sx = sy = 0.5;
  } else if (!fixed.empty()) {
    sx = 0.5 + fixed[size_t(s)].first / 256.0;
    sy = 0.5 + fixed[size_t(s)].second / 256.0;
  } else {
    const uint64_t pixelKey = mix64((uint64_t(uint32_t(y)) << 32) | uint32_t(x));
    const uint64_t h = mix64(pixelKey ^ mix64(uint64_t(s)));
    sx = ((s % nx) + unitFromBits(h)) / nx;
    sy = ((s / nx) + unitFromBits(mix64(h))) / ny;
  }
}

}  // namespace tegel

// Image files through OpenImageIO (the only file that includes it).
// PNG/JPEG/PPM: sRGB-encoded 8-bit; EXR/TIFF/PFM/HDR: linear float. The format follows the
// extension. Writes go to a temporary file in the same folder that is then renamed, so a
// failure never leaves a partial image behind.
#pragma once

#include "files.h"
#include "framebuffer.h"

#include <filesystem>

namespace tegel {

// Linear RGB float image (3 channels), rows top to bottom.
struct Image {
  int width = 0, height = 0;
  std::vector<float> rgb;
  const float* at(int x, int y) const { return &rgb[3 * (size_t(y) * width + x)]; }
  float* at(int x, int y) { return &rgb[3 * (size_t(y) * width + x)]; }
};

float srgbEncode(float linear);  // [0,1] linear -> [0,1] sRGB
float srgbDecode(float srgb);
uint8_t toSrgb8(float linear);   // clamped, rounded

bool isLinearFormat(const std::filesystem::path& p);  // exr, tif, tiff, pfm, hdr
// Throws InputError on unknown extension or unwritable path (nothing is left behind).
// With `staged`, the image stays in its temporary until staged->commit() (files.h).
void writeImage(const std::filesystem::path& p, const Image& img, StagedOutputs* staged = nullptr);
void writeImage(const std::filesystem::path& p, const Framebuffer& fb, StagedOutputs* staged = nullptr);
// Writes 8-bit RGB exactly as given (already encoded): for heatmaps, error maps, plots.
void writeImage8(const std::filesystem::path& p, int width, int height, const std::vector<uint8_t>& rgb8,
                 StagedOutputs* staged = nullptr);
// Reads any OIIO format into linear RGB (8-bit formats are sRGB-decoded). Throws InputError.
Image readImage(const std::filesystem::path& p);
Image toImage(const Framebuffer& fb);
// Validates an output path before rendering (extension known, folder exists and writable,
// not a folder: checkWritable in files.h): InputError.
void checkOutputPath(const std::filesystem::path& p);

}  // namespace tegel

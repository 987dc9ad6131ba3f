// Image files through OpenImageIO (the only file that includes it).
// The formats (imageFormats(): the one list --help, the error message and the README give):
// PNG/JPEG/PPM/BMP sRGB-encoded 8-bit; EXR/TIFF/HDR linear float. The format follows the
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

struct ImageFormat {
  const char* ext;  // ".png"
  bool linear;      // linear float; else sRGB-encoded 8-bit
};
// Every output format, in the order messages list them.
const std::vector<ImageFormat>& imageFormats();
// "8-bit sRGB: .png .jpg .jpeg .ppm .bmp; linear float: .exr .tif .tiff .hdr"
std::string imageFormatList();

bool isLinearFormat(const std::filesystem::path& p);  // exr, tif, tiff, hdr
// Throws InputError on unknown extension or unwritable path (nothing is left behind).
// With `staged`, the image stays in its temporary until staged->commit() (files.h).
void writeImage(const std::filesystem::path& p, const Image& img, StagedOutputs* staged = nullptr);
// With fb.aovs (core/aov.h): an EXR gets the layers as named channels (float; uint32 for
// cost and the ids); any other format gets one file per layer beside it (aovSidecars), of
// the same format: linear formats the values (as float, three channels), 8-bit formats a
// picture of them (docs/aov.md).
void writeImage(const std::filesystem::path& p, const Framebuffer& fb, StagedOutputs* staged = nullptr);
// The files writeImage(p, fb) writes besides p for the AOV layers `aovs`: "out.png" ->
// "out.depth.png", "out.normal.png", ... (aovLayers() order); none for an EXR.
std::vector<std::filesystem::path> aovSidecars(const std::filesystem::path& p, uint32_t aovs);
// Writes 8-bit RGB exactly as given (already encoded): for heatmaps, error maps, plots.
void writeImage8(const std::filesystem::path& p, int width, int height, const std::vector<uint8_t>& rgb8,
                 StagedOutputs* staged = nullptr);
// Reads any OIIO format into linear RGB (8-bit formats are sRGB-decoded). Throws InputError.
Image readImage(const std::filesystem::path& p);
Image toImage(const Framebuffer& fb);
// Every channel of an image file by name, as float (uint32 channels converted exactly up to
// 2^24), with the file's per-channel format ("float", "uint", "half", "uint8"): for reading
// the AOV layers back. InputError when the file cannot be read.
struct ImageChannels {
  int width = 0, height = 0;
  std::vector<std::string> names, formats;
  std::vector<std::vector<float>> data;  // per channel, width * height values
  const std::vector<float>* find(const std::string& name) const;
};
ImageChannels readChannels(const std::filesystem::path& p);
// Validates an output path before rendering (extension known, folder exists and writable,
// not a folder: checkWritable in files.h): InputError.
void checkOutputPath(const std::filesystem::path& p);

}  // namespace tegel

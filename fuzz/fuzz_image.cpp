// Image reading for `tegel compare` (core/image_io.cpp readImage, OpenImageIO): the first
// byte picks the extension OIIO starts from, the rest is the file.
#include "core/image_io.h"
#include "fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  static const char* const ext[] = {".png", ".jpg", ".ppm", ".exr", ".tif", ".pfm", ".hdr", ".bmp"};
  const auto p = tegel::fuzz::writeInput(std::string("image") + ext[data[0] % 8], data + 1, size - 1);
  try {
    const tegel::Image img = tegel::readImage(p);
    if (img.rgb.size() != size_t(img.width) * img.height * 3) __builtin_trap();
  } catch (const tegel::InputError&) {
  }
  return 0;
}

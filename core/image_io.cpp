#include "image_io.h"

#include "files.h"

#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <cmath>
#include <new>

namespace tegel {
namespace fs = std::filesystem;

// Largest width or height readImage accepts: the renderer's own limit (1..16384).
constexpr int kMaxImageSide = 16384;

float srgbEncode(float v) {
  v = std::clamp(v, 0.f, 1.f);
  return v <= 0.0031308f ? 12.92f * v : 1.055f * std::pow(v, 1.f / 2.4f) - 0.055f;
}
float srgbDecode(float v) {
  return v <= 0.04045f ? v / 12.92f : std::pow((v + 0.055f) / 1.055f, 2.4f);
}
uint8_t toSrgb8(float v) {
  if (!(v == v)) v = 0.f;  // NaN -> black
  return uint8_t(std::lround(srgbEncode(v) * 255.f));
}

static std::string lowerExt(const fs::path& p) {
  std::string e = p.extension().string();
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return std::tolower(c); });
  return e;
}

bool isLinearFormat(const fs::path& p) {
  const std::string e = lowerExt(p);
  return e == ".exr" || e == ".tif" || e == ".tiff" || e == ".pfm" || e == ".hdr";
}
static bool is8bitFormat(const fs::path& p) {
  const std::string e = lowerExt(p);
  return e == ".png" || e == ".jpg" || e == ".jpeg" || e == ".ppm" || e == ".bmp";
}

void checkOutputPath(const fs::path& p) {
  if (!isLinearFormat(p) && !is8bitFormat(p))
    throw InputError(p.string() + ": unknown image format '" + p.extension().string() +
                     "' (use .png, .jpg, .ppm, .exr, .tif, .pfm)");
  checkWritable(p);
}

// Writes pixels through OIIO into a temporary file next to `p`, then renames it (or leaves
// that to `staged`).
static void writeRaw(const fs::path& p, int w, int h, OIIO::TypeDesc type, const void* data, bool srgb,
                     StagedOutputs* staged) {
  checkOutputPath(p);
  const fs::path tmp = staged ? staged->temporary(p) : temporaryFor(p);
  auto out = OIIO::ImageOutput::create(p.string());
  if (!out) throw InputError(p.string() + ": cannot create a writer: " + OIIO::geterror());
  OIIO::ImageSpec spec(w, h, 3, type);
  if (srgb) spec.attribute("oiio:ColorSpace", "sRGB");
  else spec.attribute("oiio:ColorSpace", "Linear");
  bool ok = out->open(tmp.string(), spec) && out->write_image(type, data) && out->close();
  if (!ok) {
    std::string err = out->geterror();
    std::error_code ec;
    fs::remove(tmp, ec);
    throw InputError(p.string() + ": cannot write image: " + err);
  }
  if (!staged) renameOver(tmp, p);
}

void writeImage8(const fs::path& p, int w, int h, const std::vector<uint8_t>& rgb8, StagedOutputs* staged) {
  writeRaw(p, w, h, OIIO::TypeDesc::UINT8, rgb8.data(), true, staged);
}

void writeImage(const fs::path& p, const Image& img, StagedOutputs* staged) {
  checkOutputPath(p);
  if (isLinearFormat(p)) {
    writeRaw(p, img.width, img.height, OIIO::TypeDesc::FLOAT, img.rgb.data(), false, staged);
  } else {
    std::vector<uint8_t> px(img.rgb.size());
    for (size_t i = 0; i < px.size(); ++i) px[i] = toSrgb8(img.rgb[i]);
    writeImage8(p, img.width, img.height, px, staged);
  }
}

Image toImage(const Framebuffer& fb) {
  Image img;
  img.width = fb.width;
  img.height = fb.height;
  img.rgb.assign(fb.rgb.begin(), fb.rgb.end());
  return img;
}

void writeImage(const fs::path& p, const Framebuffer& fb, StagedOutputs* staged) {
  writeImage(p, toImage(fb), staged);
}

Image readImage(const fs::path& p) {
  // Colour as stored: OIIO premultiplies unassociated alpha (PNG's, TIFF's, TGA's) by
  // default, so an RGBA reference at alpha 0.5 read as half its colour (black at alpha 0)
  // and `compare` measured its alpha. Alpha itself is not read; formats that store
  // associated alpha (EXR) are read as stored either way.
  OIIO::ImageSpec config;
  config.attribute("oiio:UnassociatedAlpha", 1);
  auto in = OIIO::ImageInput::open(p.string(), &config);
  if (!in) throw InputError(p.string() + ": cannot read image: " + OIIO::geterror());
  const OIIO::ImageSpec& spec = in->spec();
  // The header's size is checked before the pixel buffer is allocated: a 100-byte file may
  // claim 100000x100000 pixels (a 120 GB buffer). Colour comes from the first 3 channels;
  // 1 or 2 channels are grey (and alpha): the grey value is R, G and B (alpha used to be G, B).
  if (spec.width < 1 || spec.height < 1 || spec.width > kMaxImageSide || spec.height > kMaxImageSide ||
      spec.nchannels < 1)
    throw InputError(p.string() + ": cannot read image: its header says " + std::to_string(spec.width) + "x" +
                     std::to_string(spec.height) + " pixels, " + std::to_string(spec.nchannels) +
                     " channels (at most " + std::to_string(kMaxImageSide) + " pixels a side)");
  const int w = spec.width, h = spec.height, nc = spec.nchannels >= 3 ? 3 : 1;
  std::vector<float> buf;
  try {
    buf.resize(size_t(w) * h * nc);
  } catch (const std::bad_alloc&) {
    throw InputError(p.string() + ": cannot read image: no memory for " + std::to_string(w) + "x" +
                     std::to_string(h) + " pixels");
  }
  if (!in->read_image(0, 0, 0, nc, OIIO::TypeDesc::FLOAT, buf.data())) {
    const std::string err = in->geterror();
    throw InputError(p.string() + ": cannot read pixels: " + (err.empty() ? "truncated or corrupt file" : err));
  }
  const bool encoded = spec.format.basetype == OIIO::TypeDesc::UINT8 ||
                       spec.format.basetype == OIIO::TypeDesc::UINT16;
  in->close();
  Image img;
  img.width = w;
  img.height = h;
  img.rgb.resize(size_t(w) * h * 3);
  for (size_t i = 0; i < size_t(w) * h; ++i)
    for (int c = 0; c < 3; ++c) {
      float v = buf[i * nc + std::min(c, nc - 1)];
      img.rgb[3 * i + c] = encoded ? srgbDecode(v) : v;
    }
  return img;
}

}  // namespace tegel

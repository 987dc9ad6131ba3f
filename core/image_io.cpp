#include "image_io.h"

#include "aov.h"
#include "files.h"
#include "sampling.h"

#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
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

const std::vector<ImageFormat>& imageFormats() {
  static const std::vector<ImageFormat> formats = {
      {".png", false}, {".jpg", false}, {".jpeg", false}, {".ppm", false}, {".bmp", false},
      {".exr", true},  {".tif", true},  {".tiff", true},  {".hdr", true},
      // not .pfm: OpenImageIO 2.4 reads PFM but has no writer for it
  };
  return formats;
}

std::string imageFormatList() {
  std::string srgb, lin;
  for (const ImageFormat& f : imageFormats()) (f.linear ? lin : srgb) += std::string(" ") + f.ext;
  return "8-bit sRGB:" + srgb + "; linear float:" + lin;
}

static const ImageFormat* formatOf(const fs::path& p) {
  const std::string e = lowerExt(p);
  for (const ImageFormat& f : imageFormats())
    if (e == f.ext) return &f;
  return nullptr;
}

bool isLinearFormat(const fs::path& p) {
  const ImageFormat* f = formatOf(p);
  return f && f->linear;
}

void checkOutputPath(const fs::path& p) {
  if (!formatOf(p))
    throw InputError(p.string() + ": unknown image format '" + p.extension().string() + "' (" + imageFormatList() + ")");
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

static bool isExr(const fs::path& p) { return lowerExt(p) == ".exr"; }

std::vector<fs::path> aovSidecars(const fs::path& p, uint32_t aovs) {
  std::vector<fs::path> out;
  if (isExr(p)) return out;
  for (const AovInfo& a : aovLayers())
    if (aovs & a.layer) {
      fs::path q = p;
      q.replace_filename(p.stem().string() + "." + a.name + p.extension().string());
      out.push_back(q);
    }
  return out;
}

// The float values of one layer at pixel i, 1 or 3 channels (cost and ids as float).
static int layerValues(const Framebuffer& fb, AovLayer layer, size_t i, float* v) {
  switch (layer) {
    case kAovDepth: v[0] = fb.aovDepth[i]; return 1;
    case kAovNormal: for (int k = 0; k < 3; ++k) v[k] = fb.aovNormal[3 * i + k]; return 3;
    case kAovAlbedo: for (int k = 0; k < 3; ++k) v[k] = fb.aovAlbedo[3 * i + k]; return 3;
    case kAovCost: v[0] = float(fb.cost[i]); return 1;
    case kAovObjectId: v[0] = float(fb.objectId[i]); return 1;
    case kAovTriangleId: v[0] = float(fb.triangleId[i]); return 1;
    default: return 0;
  }
}

// The EXR with the colour and the AOV layers as named channels, in the native per-channel
// formats (OIIO ImageSpec::channelformats): float, and uint32 for cost and the ids.
static void writeExrLayers(const fs::path& p, const Framebuffer& fb, StagedOutputs* staged) {
  checkOutputPath(p);
  OIIO::ImageSpec spec(fb.width, fb.height, 3, OIIO::TypeDesc::FLOAT);
  spec.channelnames = {"R", "G", "B"};
  spec.channelformats = {OIIO::TypeDesc::FLOAT, OIIO::TypeDesc::FLOAT, OIIO::TypeDesc::FLOAT};
  for (const AovInfo& a : aovLayers())
    if (fb.aovs & a.layer)
      for (const char* c : a.channels) {
        spec.channelnames.push_back(c);
        spec.channelformats.push_back(a.integer ? OIIO::TypeDesc::UINT32 : OIIO::TypeDesc::FLOAT);
      }
  spec.nchannels = int(spec.channelnames.size());
  spec.z_channel = -1;
  for (int c = 0; c < spec.nchannels; ++c)
    if (spec.channelnames[size_t(c)] == "Z") spec.z_channel = c;
  spec.attribute("oiio:ColorSpace", "Linear");
  const size_t n = size_t(fb.width) * fb.height, pixelBytes = 4 * size_t(spec.nchannels);
  std::vector<unsigned char> data(n * pixelBytes);
  for (size_t i = 0; i < n; ++i) {
    unsigned char* o = &data[i * pixelBytes];
    std::memcpy(o, &fb.rgb[3 * i], 12);
    o += 12;
    for (const AovInfo& a : aovLayers()) {
      if (!(fb.aovs & a.layer)) continue;
      if (a.integer) {
        const uint32_t v = a.layer == kAovCost ? fb.cost[i] : a.layer == kAovObjectId ? fb.objectId[i] : fb.triangleId[i];
        std::memcpy(o, &v, 4);
        o += 4;
      } else {
        float v[3];
        const int nc = layerValues(fb, a.layer, i, v);
        std::memcpy(o, v, 4 * size_t(nc));
        o += 4 * nc;
      }
    }
  }
  const fs::path tmp = staged ? staged->temporary(p) : temporaryFor(p);
  auto out = OIIO::ImageOutput::create(p.string());
  if (!out) throw InputError(p.string() + ": cannot create a writer: " + OIIO::geterror());
  // TypeUnknown: the buffer holds every channel in its own format, pixel after pixel
  const bool ok = out->open(tmp.string(), spec) && out->write_image(OIIO::TypeDesc::UNKNOWN, data.data()) &&
                  out->close();
  if (!ok) {
    const std::string err = out->geterror();
    std::error_code ec;
    fs::remove(tmp, ec);
    throw InputError(p.string() + ": cannot write image: " + err);
  }
  if (!staged) renameOver(tmp, p);
}

// A colour for id v (0: black): a hash, so neighbouring ids differ.
static void idColour(uint32_t v, uint8_t* o) {
  if (v == 0) {
    o[0] = o[1] = o[2] = 0;
    return;
  }
  const uint64_t h = mix64(v);
  for (int k = 0; k < 3; ++k) o[k] = uint8_t(64 + ((h >> (16 * k)) & 0xff) * 191 / 255);
}

// One layer beside the image: its values (linear formats) or a picture of them (8-bit).
static void writeSidecar(const fs::path& q, const Framebuffer& fb, AovLayer layer, StagedOutputs* staged) {
  const size_t n = size_t(fb.width) * fb.height;
  if (isLinearFormat(q)) {
    Image img;
    img.width = fb.width;
    img.height = fb.height;
    img.rgb.resize(3 * n);
    for (size_t i = 0; i < n; ++i) {
      float v[3];
      const int nc = layerValues(fb, layer, i, v);
      for (int k = 0; k < 3; ++k) img.rgb[3 * i + k] = v[nc == 3 ? k : 0];
    }
    writeImage(q, img, staged);
    return;
  }
  std::vector<uint8_t> px(3 * n, 0);
  float lo = std::numeric_limits<float>::infinity(), hi = 0;  // depth range / cost maximum
  for (size_t i = 0; i < n; ++i) {
    float v[3];
    layerValues(fb, layer, i, v);
    if (layer == kAovDepth && std::isfinite(v[0])) lo = std::min(lo, v[0]), hi = std::max(hi, v[0]);
    if (layer == kAovCost) hi = std::max(hi, v[0]);
  }
  for (size_t i = 0; i < n; ++i) {
    float v[3];
    layerValues(fb, layer, i, v);
    uint8_t* o = &px[3 * i];
    switch (layer) {
      case kAovDepth:  // near white, far dark grey, nothing black
        if (std::isfinite(v[0])) {
          const float f = hi > lo ? (v[0] - lo) / (hi - lo) : 0.f;
          o[0] = o[1] = o[2] = uint8_t(std::lround(255.f - 200.f * f));
        }
        break;
      case kAovNormal:  // 0.5 + 0.5 n, not sRGB-encoded (the normal-map convention)
        if (v[0] != 0 || v[1] != 0 || v[2] != 0)
          for (int k = 0; k < 3; ++k) o[k] = uint8_t(std::lround(std::clamp(0.5f + 0.5f * v[k], 0.f, 1.f) * 255.f));
        break;
      case kAovAlbedo:
        for (int k = 0; k < 3; ++k) o[k] = toSrgb8(v[k]);
        break;
      case kAovCost:  // 0 .. the frame's maximum, grey
        o[0] = o[1] = o[2] = uint8_t(hi > 0 ? std::lround(v[0] / hi * 255.f) : 0);
        break;
      default:
        idColour(layer == kAovObjectId ? fb.objectId[i] : fb.triangleId[i], o);
    }
  }
  writeImage8(q, fb.width, fb.height, px, staged);
}

void writeImage(const fs::path& p, const Framebuffer& fb, StagedOutputs* staged) {
  if (fb.aovs && isExr(p)) {
    writeExrLayers(p, fb, staged);
    return;
  }
  writeImage(p, toImage(fb), staged);
  if (!fb.aovs) return;
  const std::vector<fs::path> side = aovSidecars(p, fb.aovs);
  size_t k = 0;
  for (const AovInfo& a : aovLayers())
    if (fb.aovs & a.layer) writeSidecar(side[k++], fb, a.layer, staged);
}

const std::vector<float>* ImageChannels::find(const std::string& name) const {
  for (size_t c = 0; c < names.size(); ++c)
    if (names[c] == name) return &data[c];
  return nullptr;
}

ImageChannels readChannels(const fs::path& p) {
  auto in = OIIO::ImageInput::open(p.string());
  if (!in) throw InputError(p.string() + ": cannot read image: " + OIIO::geterror());
  const OIIO::ImageSpec& spec = in->spec();
  if (spec.width < 1 || spec.height < 1 || spec.width > kMaxImageSide || spec.height > kMaxImageSide ||
      spec.nchannels < 1 || spec.nchannels > 64)
    throw InputError(p.string() + ": cannot read image: unsupported size or channel count");
  ImageChannels out;
  out.width = spec.width;
  out.height = spec.height;
  const size_t n = size_t(spec.width) * spec.height;
  std::vector<float> buf(n * size_t(spec.nchannels));
  if (!in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, buf.data()))
    throw InputError(p.string() + ": cannot read pixels: " + in->geterror());
  for (int c = 0; c < spec.nchannels; ++c) {
    out.names.push_back(spec.channelnames[size_t(c)]);
    out.formats.push_back(spec.channelformat(c).c_str());
    std::vector<float> v(n);
    for (size_t i = 0; i < n; ++i) v[i] = buf[i * size_t(spec.nchannels) + size_t(c)];
    out.data.push_back(std::move(v));
  }
  in->close();
  return out;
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

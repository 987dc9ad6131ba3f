// Side-by-side timing of tegel's ray backend and Tachyon 0.99 (Debian's `tachyon-bin-nox`, a
// multithreaded Whitted-style ray tracer) on Tachyon's own scene files, printing both
// figures and the ratio from one run, and comparing the two images.
//
// Each Tachyon .dat scene is converted to a tegel scene (JSON, written beside the images).
// The subset: BEGIN_SCENE/END_SCENE, RESOLUTION (replaced by --size), CAMERA (ZOOM,
// ASPECTRATIO 1, ANTIALIASING 0, RAYDEPTH, CENTER, VIEWDIR, UPDIR, PROJECTION PERSPECTIVE),
// BACKGROUND, LIGHT (point; RAD is only the light's own size), TEXDEF (AMBIENT, DIFFUSE,
// SPECULAR, OPACITY, optional PHONG PLASTIC|METAL with PHONG_SIZE, COLOR, TEXFUNC 0) referred
// to by name, SPHERE, PLANE (a quad 1e3 times the scene's size), TRI (face normal) and STRI
// (vertex normals). Anything else is an error naming the file and line (exit 2).
//
// Tachyon's shading rule (its full shader with the default Blinn highlight), mapped onto
// tegel's lighting model (docs/scene-format.md):
//   Tachyon: c = C (kd sum_l L_l max(0, n.l) vis_l + ka) + sum_l S_l ph (n.h)^e vis_l + ks c_refl
//   with C the texture colour, kd DIFFUSE, ka AMBIENT, ph PHONG, e PHONG_SIZE, ks SPECULAR
//   (a mirror weight in Tachyon), S_l the light colour (PLASTIC) or C (METAL: the light's
//   colour does not enter).
//   tegel: diffuse cr = kd C, the material's ambient ca = ka / kd (so cr ca = ka C), specular
//   ph (grey, PLASTIC) or ph C / L (METAL, where every light has the colour L), shininess e, "specular": "blinn", reflect ks, lights
//   point lights of Tachyon's colour with shadows, max_depth = RAYDEPTH - 1 (Tachyon's
//   camera ray has depth RAYDEPTH; a surface at depth 1 reflects only the background).
// What cannot match is named and not checked: OPACITY < 1 (Tachyon adds the transmitted
// colour without scaling the surface's own) and AMBIENT > 0 with DIFFUSE 0. Named, and
// checked: where the ray depth runs out Tachyon reflects the background, tegel nothing.
//
// The camera: Tachyon's image plane lies at distance 1 along VIEWDIR, 1 / ZOOM high, its
// right vector is UPDIR x VIEWDIR: its image is mirrored left to right against tegel's (a
// right-handed camera), so its image is mirrored back before the comparison. Tachyon
// samples pixel x (1-based) at x pixel widths from the plane's left edge, half a pixel
// beside a pixel centre: tegel renders one row and column more at the same pitch, whose
// centres are Tachyon's samples, and the extra row and column are cropped (0.2% more
// pixels at 1024x1024, in tegel's time).
// Tachyon writes a 48-bit PPM of linear values (no gamma), compared in linear terms.
//
// What the figures compare: Tachyon's own "Ray Tracing Time" (rendering only; it prints
// parsing and preprocessing apart) against tegel's renderFrame (rendering only; the BVH is
// built in prepare), medians of `reps` runs, interleaved so that other load on a shared
// machine falls on both alike; ratio = Tachyon / tegel (above 1: tegel is faster). Tachyon
// runs as a separate process with -numthreads T, tegel with --threads T.
//
// Usage: bench_tachyon_compare [--reps N] [--size S] [--threads T] [--min-psnr DB] [--out DIR] scene.dat ...
//        (defaults: 3 reps, 1024x1024, 2 threads, 35 dB)
// Exit status: 0; 1 when a scene that the conversion can match is below --min-psnr, or
// Tachyon fails; 2 for bad usage or a scene file outside the subset.
#include "core/backend.h"
#include "core/files.h"
#include "core/framebuffer.h"
#include "core/image_io.h"
#include "core/image_metrics.h"
#include "core/render.h"
#include "core/scene.h"
#include "core/shading.h"
#include "raytrace/ray_backend.h"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace {

using namespace tegel;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using nlohmann::json;

// ---------------------------------------------------------------------------------------
// The .dat subset

struct V3 {
  double x = 0, y = 0, z = 0;
};
V3 operator+(V3 a, V3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
V3 operator-(V3 a, V3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
V3 operator*(double s, V3 a) { return {s * a.x, s * a.y, s * a.z}; }
double dot(V3 a, V3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
V3 cross(V3 a, V3 b) { return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x}; }
V3 normalized(V3 a) {
  const double l = std::sqrt(dot(a, a));
  return l > 0 ? (1.0 / l) * a : a;
}
json js(V3 a) { return json::array({a.x, a.y, a.z}); }

struct TexDef {
  double ambient = 0, diffuse = 0, specular = 0, opacity = 1, phong = 0, phongSize = 1;
  bool metal = false;
  V3 color{1, 1, 1};
};

struct Tri {
  V3 v[3];
  V3 n[3];
  bool smooth = false;
};

struct DatScene {
  double zoom = 1, aspect = 1;
  int rayDepth = 3, antialiasing = 0;
  V3 center{0, 0, 0}, viewDir{0, 0, 1}, upDir{0, 1, 0};
  V3 background{0, 0, 0};
  struct Light {
    V3 pos, color;
  };
  std::vector<Light> lights;
  std::vector<std::pair<std::string, TexDef>> textures;  // in order
  std::map<std::string, size_t> textureIndex;
  struct Sph {
    V3 c;
    double r;
    size_t tex;
  };
  std::vector<Sph> spheres;
  struct Plane {
    V3 c, n;
    size_t tex;
  };
  std::vector<Plane> planes;
  std::vector<std::pair<size_t, Tri>> tris;  // texture, triangle
};

// Whitespace-separated tokens with their line numbers; errors name file:line.
class Tokens {
 public:
  Tokens(const fs::path& file, const std::string& text) : file_(file) {
    int line = 1;
    size_t i = 0;
    while (i < text.size()) {
      if (text[i] == '\n') ++line;
      if (std::isspace(static_cast<unsigned char>(text[i]))) {
        ++i;
        continue;
      }
      size_t j = i;
      while (j < text.size() && !std::isspace(static_cast<unsigned char>(text[j]))) ++j;
      tok_.push_back({text.substr(i, j - i), line});
      i = j;
    }
  }
  bool done() const { return at_ >= tok_.size(); }
  [[noreturn]] void fail(const std::string& what) const {
    const int line = tok_.empty() ? 1 : tok_[std::min(at_, tok_.size() - 1)].line;
    throw InputError(file_.string() + ":" + std::to_string(line) + ": " + what);
  }
  std::string peekUpper() const {
    if (done()) return "";
    std::string s = tok_[at_].text;
    for (char& c : s) c = char(std::toupper(static_cast<unsigned char>(c)));
    return s;
  }
  std::string word() {
    if (done()) fail("unexpected end of file");
    return tok_[at_++].text;
  }
  std::string keyword() {
    std::string s = peekUpper();
    word();
    return s;
  }
  void expect(const char* kw) {
    if (done()) fail(std::string("expected ") + kw + " at the end of the file");
    const std::string k = peekUpper();
    if (k != kw) fail(std::string("expected ") + kw + ", found '" + tok_[at_].text + "'");
    ++at_;
  }
  double number(double lo = -1e30, double hi = 1e30) {
    if (done()) fail("expected a number at the end of the file");
    const std::string& s = tok_[at_].text;
    char* end = nullptr;
    const double v = std::strtod(s.c_str(), &end);
    if (end == s.c_str() || *end != '\0' || !std::isfinite(v)) fail("expected a number, found '" + s + "'");
    if (v < lo || v > hi) fail("the value " + s + " is outside [" + fmt(lo) + ", " + fmt(hi) + "]");
    ++at_;
    return v;
  }
  V3 vec() {
    V3 v;
    v.x = number();
    v.y = number();
    v.z = number();
    return v;
  }

 private:
  static std::string fmt(double v) {
    char b[32];
    std::snprintf(b, sizeof b, "%g", v);
    return b;
  }
  struct Tok {
    std::string text;
    int line;
  };
  fs::path file_;
  std::vector<Tok> tok_;
  size_t at_ = 0;
};

// A TEXDEF body after its name.
TexDef parseTexture(Tokens& t) {
  TexDef d;
  t.expect("AMBIENT");
  d.ambient = t.number(0, 1e6);
  t.expect("DIFFUSE");
  d.diffuse = t.number(0, 1e6);
  t.expect("SPECULAR");
  d.specular = t.number(0, 1);
  t.expect("OPACITY");
  d.opacity = t.number(0, 1);
  if (t.peekUpper() == "PHONG") {
    t.word();
    const std::string kind = t.keyword();
    if (kind != "PLASTIC" && kind != "METAL") t.fail("PHONG needs PLASTIC or METAL, found '" + kind + "'");
    d.metal = kind == "METAL";
    d.phong = t.number(0, 1e6);
    t.expect("PHONG_SIZE");
    d.phongSize = t.number(0, 1e6);
  }
  t.expect("COLOR");
  d.color.x = t.number(0, 1e6);
  d.color.y = t.number(0, 1e6);
  d.color.z = t.number(0, 1e6);
  t.expect("TEXFUNC");
  const double f = t.number();
  if (f != 0) t.fail("TEXFUNC " + std::to_string(int(f)) + " is outside the subset (only 0, a constant colour)");
  return d;
}

// An object's texture: the name of an earlier TEXDEF.
size_t textureRef(Tokens& t, DatScene& s) {
  const std::string name = t.word();
  const auto it = s.textureIndex.find(name);
  if (it == s.textureIndex.end()) t.fail("unknown texture '" + name + "' (TEXDEF it first)");
  return it->second;
}

DatScene parseDat(const fs::path& file) {
  const std::string text = readTextFile(file);
  Tokens t(file, text);
  DatScene s;
  t.expect("BEGIN_SCENE");
  bool ended = false;
  while (!t.done() && !ended) {
    const std::string k = t.keyword();
    if (k == "END_SCENE") {
      ended = true;
    } else if (k == "RESOLUTION") {
      t.number(1, 1e5);
      t.number(1, 1e5);
    } else if (k == "CAMERA") {
      while (true) {
        const std::string c = t.keyword();
        if (c == "END_CAMERA") break;
        if (c == "ZOOM") s.zoom = t.number(1e-6, 1e6);
        else if (c == "ASPECTRATIO") s.aspect = t.number(1e-6, 1e6);
        else if (c == "ANTIALIASING") s.antialiasing = int(t.number(0, 1e6));
        else if (c == "RAYDEPTH") s.rayDepth = int(t.number(1, 65));
        else if (c == "CENTER") s.center = t.vec();
        else if (c == "VIEWDIR") s.viewDir = t.vec();
        else if (c == "UPDIR") s.upDir = t.vec();
        else if (c == "PROJECTION") {
          const std::string p = t.keyword();
          if (p != "PERSPECTIVE") t.fail("PROJECTION " + p + " is outside the subset (only PERSPECTIVE)");
        } else t.fail("camera keyword '" + c + "' is outside the subset");
      }
      if (s.aspect != 1.0) t.fail("ASPECTRATIO other than 1 is outside the subset");
      if (s.antialiasing != 0) t.fail("ANTIALIASING other than 0 is outside the subset");
      if (dot(s.viewDir, s.viewDir) == 0 || dot(cross(s.upDir, s.viewDir), cross(s.upDir, s.viewDir)) == 0)
        t.fail("VIEWDIR must be non-zero and not parallel to UPDIR");
    } else if (k == "BACKGROUND") {
      s.background.x = t.number(0, 1e6);
      s.background.y = t.number(0, 1e6);
      s.background.z = t.number(0, 1e6);
    } else if (k == "LIGHT") {
      DatScene::Light l;
      t.expect("CENTER");
      l.pos = t.vec();
      t.expect("RAD");
      t.number(0, 1e30);
      t.expect("COLOR");
      l.color.x = t.number(0, 1e6);
      l.color.y = t.number(0, 1e6);
      l.color.z = t.number(0, 1e6);
      s.lights.push_back(l);
    } else if (k == "TEXDEF") {
      const std::string name = t.word();
      const TexDef d = parseTexture(t);
      if (s.textureIndex.count(name)) t.fail("texture '" + name + "' is defined twice");
      s.textureIndex[name] = s.textures.size();
      s.textures.push_back({name, d});
    } else if (k == "SPHERE") {
      DatScene::Sph sp;
      t.expect("CENTER");
      sp.c = t.vec();
      t.expect("RAD");
      sp.r = t.number(1e-30, 1e30);
      sp.tex = textureRef(t, s);
      s.spheres.push_back(sp);
    } else if (k == "PLANE") {
      DatScene::Plane p;
      t.expect("CENTER");
      p.c = t.vec();
      t.expect("NORMAL");
      p.n = t.vec();
      if (dot(p.n, p.n) == 0) t.fail("a PLANE's NORMAL must not be zero");
      p.tex = textureRef(t, s);
      s.planes.push_back(p);
    } else if (k == "TRI" || k == "STRI") {
      Tri tr;
      tr.smooth = k == "STRI";
      for (int i = 0; i < 3; ++i) {
        t.expect(i == 0 ? "V0" : i == 1 ? "V1" : "V2");
        tr.v[i] = t.vec();
      }
      if (tr.smooth)
        for (int i = 0; i < 3; ++i) {
          t.expect(i == 0 ? "N0" : i == 1 ? "N1" : "N2");
          tr.n[i] = t.vec();
        }
      s.tris.push_back({textureRef(t, s), tr});
    } else {
      t.fail("'" + k + "' is outside the subset (BEGIN_SCENE, RESOLUTION, CAMERA, BACKGROUND, LIGHT, TEXDEF, "
             "SPHERE, PLANE, TRI, STRI, END_SCENE)");
    }
  }
  if (!ended) t.fail("no END_SCENE");
  if (s.spheres.empty() && s.planes.empty() && s.tris.empty()) t.fail("the scene has no objects");
  return s;
}

// The tegel scene (JSON) of a parsed .dat scene at size x size pixels; `why` receives what
// the conversion cannot match.
json toTegel(const DatScene& s, int size, std::vector<std::string>& why, std::vector<std::string>& notes) {
  json j;
  j["version"] = 1;
  j["description"] = "converted from a Tachyon .dat scene by bench_tachyon_compare";
  // Tachyon's camera basis (camera_init): right = up x view, up = view x right
  const V3 view = normalized(s.viewDir);
  const V3 right = normalized(cross(s.upDir, view));
  const V3 up = normalized(cross(view, right));
  // image plane at distance 1, 1 / zoom high (square images). Tachyon samples pixel x
  // (1-based) at x pixel widths from the plane's edge, half a pixel beside tegel's centres:
  // tegel renders (size + 1)^2 pixels of the same pitch, whose centres 0..size-1 are
  // Tachyon's samples exactly (after the mirror), and its image is cropped to them
  const double plane = (1.0 / s.zoom) * double(size + 1) / double(size);
  const V3 dir = view;
  const double fovY = 2.0 * std::atan(0.5 * plane) * 180.0 / M_PI;
  j["camera"] = {{"eye", js(s.center)}, {"target", js(s.center + dir)}, {"up", js(up)}, {"fov_y", fovY}};
  j["image"] = {{"width", size + 1}, {"height", size + 1}, {"background", js(s.background)}};
  j["render"] = {{"backend", "ray"},        {"shading", "phong"}, {"specular", "blinn"},
                 {"max_depth", std::max(0, s.rayDepth - 1)}, {"spp", 1},       {"cull_backfaces", false}};
  j["ambient"] = 0.0;
  json lights = json::array();
  for (const auto& l : s.lights)
    lights.push_back({{"type", "point"}, {"position", js(l.pos)}, {"color", js(l.color)}, {"intensity", 1.0},
                      {"shadows", true}});
  j["lights"] = lights;
  // the lights' common colour, if they have one with every component > 0 (METAL highlights)
  bool oneLight = !s.lights.empty();
  const V3 L = oneLight ? s.lights[0].color : V3{1, 1, 1};
  for (const auto& l : s.lights) oneLight = oneLight && l.color.x == L.x && l.color.y == L.y && l.color.z == L.z;
  oneLight = oneLight && L.x > 0 && L.y > 0 && L.z > 0;
  json mats = json::object();
  bool reflective = false;
  for (const auto& [name, d] : s.textures) {
    json m;
    m["diffuse"] = js(d.diffuse * d.color);
    if (d.diffuse > 0) m["ambient"] = std::min(1e6, d.ambient / d.diffuse);
    else m["ambient"] = 0.0;
    if (d.ambient > 0 && d.diffuse == 0)
      why.push_back("texture '" + name + "' has AMBIENT without DIFFUSE, which tegel's ambient term (cr ca) cannot carry");
    if (d.phong > 0) {
      // METAL: Tachyon's highlight is the texture colour, not the light's: with lights of one
      // colour L, tegel's ks cl = (ph C / L) L
      if (d.metal && oneLight)
        m["specular"] = json::array({d.phong * d.color.x / L.x, d.phong * d.color.y / L.y, d.phong * d.color.z / L.z});
      else if (d.metal) why.push_back("texture '" + name + "' has a METAL highlight (the texture's colour, not the "
                                      "light's), which tegel can carry only when every light has one colour");
      else m["specular"] = d.phong;
      if (!d.metal || oneLight) m["shininess"] = d.phongSize;
    }
    if (d.specular > 0) {
      m["reflect"] = d.specular;
      reflective = true;
    }
    if (d.opacity < 1)
      why.push_back("texture '" + name + "' has OPACITY < 1: Tachyon adds the transmitted colour to the surface's "
                    "own, unlike tegel's refraction");
    mats[name] = m;
  }
  if (reflective && s.rayDepth > 1 && (s.background.x > 0 || s.background.y > 0 || s.background.z > 0))
    notes.push_back("where the ray depth runs out, Tachyon reflects the background and tegel nothing (rays of "
                    "depth " + std::to_string(s.rayDepth) + " only)");
  j["materials"] = mats;
  json objs = json::array();
  for (const auto& sp : s.spheres)
    objs.push_back({{"type", "sphere"}, {"center", js(sp.c)}, {"radius", sp.r}, {"material", s.textures[sp.tex].first}});
  // scene size, for the planes' quads
  V3 lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
  auto grow = [&](V3 p, double r) {
    lo = {std::min(lo.x, p.x - r), std::min(lo.y, p.y - r), std::min(lo.z, p.z - r)};
    hi = {std::max(hi.x, p.x + r), std::max(hi.y, p.y + r), std::max(hi.z, p.z + r)};
  };
  for (const auto& sp : s.spheres) grow(sp.c, sp.r);
  for (const auto& [tex, tr] : s.tris)
    for (const V3& v : tr.v) grow(v, 0);
  for (const auto& p : s.planes) grow(p.c, 0);
  grow(s.center, 0);
  const double extent = std::max({1.0, hi.x - lo.x, hi.y - lo.y, hi.z - lo.z});
  for (const auto& p : s.planes) {
    const V3 n = normalized(p.n);
    const V3 a = std::fabs(n.x) < 0.9 ? V3{1, 0, 0} : V3{0, 1, 0};
    const V3 u = normalized(cross(a, n)), v = cross(n, u);
    const double r = 1e3 * extent;
    json corners = json::array({js(p.c - r * u - r * v), js(p.c + r * u - r * v), js(p.c + r * u + r * v),
                                js(p.c - r * u + r * v)});
    objs.push_back({{"type", "quad"}, {"corners", corners}, {"material", s.textures[p.tex].first}});
  }
  // triangles: one inline mesh per texture, three vertices per triangle; TRI vertices carry
  // a zero normal (tegel: the face normal), STRI its vertex normals
  std::map<size_t, json> meshes;
  for (const auto& [tex, tr] : s.tris) {
    json& m = meshes[tex];
    if (m.is_null()) m = {{"type", "triangles"}, {"positions", json::array()}, {"normals", json::array()},
                          {"indices", json::array()}, {"material", s.textures[tex].first}};
    const size_t base = m["positions"].size();
    for (int i = 0; i < 3; ++i) {
      m["positions"].push_back(js(tr.v[i]));
      m["normals"].push_back(js(tr.smooth ? tr.n[i] : V3{0, 0, 0}));
    }
    m["indices"].push_back({base, base + 1, base + 2});
  }
  for (auto& [tex, m] : meshes) objs.push_back(std::move(m));
  j["objects"] = objs;
  return j;
}

// ---------------------------------------------------------------------------------------
// Running Tachyon

// A 48-bit (or 24-bit) binary PPM as linear values in [0, 1] (Tachyon writes no gamma).
Image readPpmLinear(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  if (!f) throw std::runtime_error("cannot open " + p.string());
  std::string magic;
  int w = 0, h = 0, maxv = 0;
  f >> magic;
  auto skip = [&] {
    while (f && std::isspace(f.peek())) f.get();
    while (f && f.peek() == '#') {
      std::string line;
      std::getline(f, line);
      while (f && std::isspace(f.peek())) f.get();
    }
  };
  skip();
  f >> w;
  skip();
  f >> h;
  skip();
  f >> maxv;
  f.get();
  if (magic != "P6" || w <= 0 || h <= 0 || w > 16384 || h > 16384 || maxv <= 0 || maxv > 65535)
    throw std::runtime_error(p.string() + ": not a binary PPM");
  const int bytes = maxv > 255 ? 2 : 1;
  std::vector<unsigned char> buf(size_t(w) * h * 3 * bytes);
  f.read(reinterpret_cast<char*>(buf.data()), std::streamsize(buf.size()));
  if (f.gcount() != std::streamsize(buf.size())) throw std::runtime_error(p.string() + ": truncated PPM");
  Image img;
  img.width = w;
  img.height = h;
  img.rgb.resize(size_t(w) * h * 3);
  for (size_t i = 0; i < img.rgb.size(); ++i) {
    const unsigned v = bytes == 2 ? (unsigned(buf[2 * i]) << 8) | buf[2 * i + 1] : buf[i];
    img.rgb[i] = float(v) / float(maxv);
  }
  return img;
}

Image mirrored(const Image& in) {
  Image out = in;
  for (int y = 0; y < in.height; ++y)
    for (int x = 0; x < in.width; ++x)
      for (int c = 0; c < 3; ++c) out.at(x, y)[c] = in.at(in.width - 1 - x, y)[c];
  return out;
}

// The top-left size x size pixels.
Image cropped(const Image& in, int size) {
  Image out;
  out.width = out.height = size;
  out.rgb.resize(size_t(size) * size * 3);
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < size; ++x)
      for (int c = 0; c < 3; ++c) out.at(x, y)[c] = in.at(x, y)[c];
  return out;
}

struct TachyonRun {
  double parse = 0, preprocess = 0, trace = 0;
};

double tachyonSeconds(const std::string& log, const std::string& label) {
  const std::regex re(label + R"(:\s+([0-9.]+) seconds)");
  std::smatch m;
  return std::regex_search(log, m, re) ? std::stod(m[1]) : -1.0;
}

// Runs Tachyon on dir/name.dat in dir (no shell), writing dir/name.ppm (48-bit) and its
// output to dir/name.log; throws std::runtime_error with the end of the log on failure.
TachyonRun runTachyon(const fs::path& dir, const fs::path& dat, const std::string& name, int size, int threads) {
  const fs::path log = dir / (name + ".log");
  std::vector<std::string> args = {TEGEL_TACHYON, dat.string(), "-res", std::to_string(size), std::to_string(size),
                                   "-numthreads", std::to_string(threads), "-fullshade", "-shade_blinn",
                                   "-format", "PPM48", "-o", name + ".ppm"};
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addchdir_np(&fa, dir.c_str());
  posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&fa, 1, 2);
  std::fflush(stdout);
  pid_t pid = 0;
  const int err = posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  if (err != 0) throw std::runtime_error(std::string("cannot run " TEGEL_TACHYON ": ") + std::strerror(err));
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  std::string text;
  try {
    text = readTextFile(log);
  } catch (const InputError&) {
  }
  TachyonRun r;
  r.trace = tachyonSeconds(text, "Ray Tracing Time");
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0 || r.trace < 0)
    throw std::runtime_error("Tachyon failed on " + dat.string() + ":\n" +
                             text.substr(text.size() > 2000 ? text.size() - 2000 : 0));
  r.parse = tachyonSeconds(text, "Scene Parsing Time");
  r.preprocess = tachyonSeconds(text, "Preprocessing Time");
  return r;
}

std::string fileName(size_t i, const fs::path& scene) {
  std::string stem = scene.stem().string();
  for (char& ch : stem)
    if (!std::isalnum(static_cast<unsigned char>(ch)) && ch != '-' && ch != '_') ch = '_';
  return std::to_string(i) + "_" + stem;
}

// Converts and checks every scene first (a bad file fails before any timing: exit 2), then
// renders each with both and prints one line each.
int compareScenes(const std::vector<fs::path>& scenes, const fs::path& dir, int reps, int size, int threads,
                  double minPsnr) {
  struct Converted {
    fs::path dat, json;
    std::string name;
    std::vector<std::string> why, notes;
    size_t spheres, tris, lights;
  };
  std::vector<Converted> conv;
  for (size_t i = 0; i < scenes.size(); ++i) {
    Converted c;
    c.dat = fs::absolute(scenes[i]);
    c.name = fileName(i, scenes[i]);
    c.json = dir / (c.name + ".json");
    try {
      const DatScene s = parseDat(c.dat);
      const json j = toTegel(s, size, c.why, c.notes);
      writeTextAtomic(c.json, j.dump(1));
      c.spheres = s.spheres.size();
      c.tris = s.tris.size();
      c.lights = s.lights.size();
    } catch (const InputError& e) {
      std::fprintf(stderr, "bench_tachyon_compare: %s\n", e.what());
      return 2;
    }
    conv.push_back(std::move(c));
  }
  bool failures = false;
  for (const Converted& c : conv) {
    const Scene sc = loadScene(c.json);
    RenderOptions opt = optionsFromScene(sc);
    opt.threads = threads;
    for (const std::string& r : c.why) std::printf("(%s: %s)\n", c.name.c_str(), r.c_str());
    for (const std::string& r : c.notes) std::printf("(%s: note: %s)\n", c.name.c_str(), r.c_str());
    const auto t0 = Clock::now();
    Renderer renderer(sc, opt, createRayBackend());
    const double prepare = std::chrono::duration<double>(Clock::now() - t0).count();
    Framebuffer fb;
    RenderStats stats;
    renderer.renderFrame(sc.camera, fb, stats);            // warm-up
    runTachyon(dir, c.dat, c.name, size, threads);         // warm-up
    std::vector<double> tt, gt;
    TachyonRun last;
    for (int r = 0; r < reps; ++r) {
      last = runTachyon(dir, c.dat, c.name, size, threads);
      tt.push_back(last.trace);
      const auto f0 = Clock::now();
      renderer.renderFrame(sc.camera, fb, stats);
      gt.push_back(std::chrono::duration<double>(Clock::now() - f0).count());
    }
    const Image tach = mirrored(readPpmLinear(dir / (c.name + ".ppm")));
    const Image mine = cropped(toImage(fb), size);
    writeImage(dir / (c.name + "_tegel.png"), mine);
    writeImage(dir / (c.name + "_tachyon.png"), tach);
    const SimpleMetrics m = computeSimpleMetrics(clampedImage(tach), clampedImage(mine), c.name);
    const double tm = median(tt), gm = median(gt);
    std::printf("%-14s %9.1f ms %9.1f ms %7.2fx %6.1f dB %7.3f%%   (%zu spheres, %zu triangles, %zu lights; Tachyon "
                "parse + preprocess %.1f ms / tegel prepare %.1f ms; tegel rays %.2fM)\n",
                c.name.c_str(), 1e3 * tm, 1e3 * gm, tm / gm, m.psnr, 100.0 * m.off, c.spheres, c.tris, c.lights,
                1e3 * (last.parse + last.preprocess), 1e3 * prepare, 1e-6 * double(stats.counters.rays()));
    std::fflush(stdout);
    if (m.psnr < minPsnr) {
      if (c.why.empty()) {
        std::fprintf(stderr, "bench_tachyon_compare: %s: tegel's image is %.1f dB from Tachyon's, below %.1f dB "
                             "(images in %s)\n", c.dat.c_str(), m.psnr, minPsnr, dir.c_str());
        failures = true;
      } else {
        std::printf("(%s: %.1f dB, below %.1f dB: the converted scene cannot match, see above)\n", c.name.c_str(),
                    m.psnr, minPsnr);
      }
    }
  }
  return failures ? 1 : 0;
}

int usageError(const std::string& msg, const char* usage) {
  std::fprintf(stderr, "bench_tachyon_compare: %s\n%s", msg.c_str(), usage);
  return 2;
}

bool parseInt(const char* s, int lo, int hi, int& out) {
  char* end = nullptr;
  const long v = std::strtol(s, &end, 10);
  if (end == s || *end != '\0' || v < lo || v > hi) return false;
  out = int(v);
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  const char* usage =
      "usage: bench_tachyon_compare [--reps N] [--size S] [--threads T] [--min-psnr DB] [--out DIR] scene.dat ...\n"
      "  defaults: 3 reps, 1024x1024, 2 threads, 35 dB\n";
  int reps = 3, size = 1024, threads = 2;
  double minPsnr = 35.0;
  std::string outDir;
  std::vector<fs::path> scenes;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::fputs(usage, stdout);
      return 0;
    }
    const bool takesValue = a == "--reps" || a == "--size" || a == "--threads" || a == "--out" || a == "--min-psnr";
    if (takesValue && i + 1 >= argc) return usageError(a + " needs a value", usage);
    if (a == "--reps") {
      if (!parseInt(argv[++i], 1, 1000, reps)) return usageError("--reps must be an integer in [1, 1000]", usage);
    } else if (a == "--size") {
      if (!parseInt(argv[++i], 1, 16384, size)) return usageError("--size must be an integer in [1, 16384]", usage);
    } else if (a == "--threads") {
      if (!parseInt(argv[++i], 1, 1024, threads)) return usageError("--threads must be an integer in [1, 1024]", usage);
    } else if (a == "--min-psnr") {
      char* end = nullptr;
      minPsnr = std::strtod(argv[++i], &end);
      if (*end != '\0' || !(minPsnr >= 0 && minPsnr <= 200)) return usageError("--min-psnr must be in [0, 200]", usage);
    } else if (a == "--out") {
      outDir = argv[++i];
    } else if (!a.empty() && a[0] == '-') {
      return usageError("unknown option " + a, usage);
    } else {
      scenes.emplace_back(a);
    }
  }
  if (scenes.empty()) return usageError("no scene files", usage);

  fs::path dir;
  bool removeDir = false;
  std::error_code ec;
  if (outDir.empty()) {
    char tmpl[] = "/tmp/tegel-tachyon-XXXXXX";
    if (!mkdtemp(tmpl)) {
      std::perror("bench_tachyon_compare: mkdtemp");
      return 1;
    }
    dir = tmpl;
    removeDir = true;
  } else {
    dir = fs::absolute(outDir);
    fs::create_directories(dir, ec);
    if (ec || !fs::is_directory(dir)) return usageError("--out: cannot create folder " + dir.string(), usage);
  }
  std::printf("tegel ray backend (--threads %d, %s) vs %s (-numthreads %d, -shade_blinn), %dx%d, median of %d "
              "interleaved runs\n", threads, currentSimdTarget().c_str(), TEGEL_TACHYON, threads, size, size, reps);
  std::printf("%-14s %12s %12s %8s %9s %8s\n", "scene", "Tachyon", "tegel", "ratio", "PSNR", "off");
  int rc = 1;
  try {
    rc = compareScenes(scenes, dir, reps, size, threads, minPsnr);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_tachyon_compare: %s\n", e.what());
    rc = 1;
  }
  if (removeDir && rc == 0) fs::remove_all(dir, ec);
  else if (rc != 2) std::printf("images, logs and converted scenes in %s\n", dir.c_str());
  else if (removeDir) fs::remove_all(dir, ec);
  return rc;
}

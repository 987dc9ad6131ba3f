#include "options.h"

#include "backends.h"

#include <algorithm>
#include <charconv>
#include <cstdint>

namespace tegel {
namespace {
constexpr int64_t kMaxTiles = int64_t(1) << 20;
}  // namespace

CLI::Validator nonEmpty() {
  return CLI::Validator([](std::string& v) { return v.empty() ? std::string("must not be empty") : std::string(); },
                        "", "NONEMPTY");
}

void CliRenderFlags::add(CLI::App& cmd) {
  std::string names;
  for (const BackendEntry& e : backendRegistry()) names += (names.empty() ? "" : "; ") + e.name + ": " + e.description;
  cmd.add_option("--backend", backend, names + " (default: the scene's)");
  cmd.add_option("--shading", shading, "flat | gouraud | phong (overrides scene and materials)");
  cmd.add_option("--specular", specular, "phong (reflection vector) | blinn (halfway vector)");
  cmd.add_option("--threads", threads, "worker threads; 0 = one per hardware thread (all cores, the default)");
  cmd.add_option("--tile", tile, "tile size in pixels (default 32)");
  cmd.add_option("--tile-order", tileOrder, "row | morton (default row)");
  cmd.add_option("--spp", spp, "samples per pixel");
  cmd.add_option("--max-depth", maxDepth, "recursion depth (0 = ray casting)");
  cmd.add_option("--width", width, "image width");
  cmd.add_option("--height", height, "image height");
  cmd.add_option("--effects", effects, "auto (only what the scene needs) | all (general kernel)");
  cmd.add_option("--aa", aa, "stratified (jittered strata, the ray tracers' default) | fixed (the rasterizer's pattern) sample positions for spp > 1");
  cmd.add_option("--math", math, "exact | fast (approximate rsqrt and pow in the lighting kernel)");
  cmd.add_option("--min-weight", minWeight, "ray weight below which secondary rays stop (1/256)");
  cmd.add_flag("--no-cull", noCull, "disable back-face culling (render.cull_backfaces false)");
  for (const KnobUse& u : allKnobs()) {
    const BackendKnob& k = *u.knob;
    std::string users;
    for (const std::string& b : u.backends) users += (users.empty() ? "" : ", ") + b;
    const std::string help = k.help + " (" + users + ")";
    std::optional<int>* slot = &knobs[k.name];  // map nodes stay put
    if (k.kind == BackendKnob::Kind::Int) cmd.add_option(k.flag, *slot, help);
    else cmd.add_flag_callback(k.flag, [slot, on = k.kind == BackendKnob::Kind::FlagOn] { *slot = on ? 1 : 0; }, help);
  }
  cmd.add_flag("--validate", validate, "check every buffer for NaN/Inf; report the first bad pixel (exit 1)");
  cmd.add_option("--crop", crop, "x,y,w,h: render only this rectangle (the rest stays background)");
  cmd.add_option("--pixel", pixel, "x,y: render only this pixel (same as --crop x,y,1,1)");
  cmd.add_option("--camera", camera,
                 "an imported scene file's camera: its index (0 is the first, the default) or its name; "
                 "a file without cameras is framed automatically (docs/scene-format.md)")
      ->check(nonEmpty());
}

RenderOptions CliRenderFlags::resolve(const Scene& scene) const {
  RenderOptions o = optionsFromScene(scene);
  if (backend) o.backend = parseBackend(*backend, "--backend");
  else o.backend = parseBackend(o.backend, scene.file.string() + ": render.backend");
  const BackendEntry& entry = *findBackend(o.backend);
  if (shading) {
    o.shading = parseShading(*shading, "--shading");
    o.shadingForced = true;
  }
  if (specular) o.specular = parseSpecular(*specular, "--specular");
  if (math) o.math = parseMath(*math, "--math");
  if (aa) {
    if (*aa != "stratified" && *aa != "fixed") throw InputError("--aa: unknown value '" + *aa + "' (stratified, fixed)");
    o.aa = *aa == "fixed" ? AaPattern::Fixed : AaPattern::Stratified;
  }
  if (effects) {
    if (*effects == "all") o.effectsAll = true;
    else if (*effects != "auto") throw InputError("--effects: unknown value '" + *effects + "' (auto, all)");
  }
  if (tileOrder) {
    if (*tileOrder == "morton") o.tileOrder = TileOrder::Morton;
    else if (*tileOrder != "row") throw InputError("--tile-order: unknown value '" + *tileOrder + "' (row, morton)");
  }
  if (threads) o.threads = *threads;
  if (tile) o.tile = *tile;
  if (spp) o.spp = *spp;
  if (maxDepth) o.maxDepth = *maxDepth;
  if (width) o.width = *width;
  if (height) o.height = *height;
  if (minWeight) o.minWeight = *minWeight;
  if (noCull) o.cull = CullMode::Off;
  // every knob given is checked, whether or not the chosen backend has it; it is passed on
  // only to a backend that does
  for (const KnobUse& u : allKnobs()) {
    const auto it = knobs.find(u.knob->name);
    if (it == knobs.end() || !it->second) continue;
    const int v = *it->second;
    if (u.knob->kind == BackendKnob::Kind::Int && (v < u.knob->min || v > u.knob->max))
      throw InputError(u.knob->flag + ": must be in " + std::to_string(u.knob->min) + ".." +
                       std::to_string(u.knob->max) + ", got " + std::to_string(v));
    if (entry.knob(u.knob->name)) o.knobs[u.knob->name] = v;
  }
  o.validate = validate;
  auto parseInts = [](const std::string& s, size_t n, const char* flag) {
    std::vector<int> v;
    size_t pos = 0;
    while (pos <= s.size() && v.size() < n + 1) {
      const size_t comma = s.find(',', pos);
      const std::string part = s.substr(pos, comma == std::string::npos ? std::string::npos : comma - pos);
      int x = 0;  // from_chars: no leading space or '+', out of int range is an error
      const auto r = std::from_chars(part.data(), part.data() + part.size(), x);
      if (r.ec != std::errc() || r.ptr != part.data() + part.size())
        throw InputError(std::string(flag) + ": '" + s + "' is not " + std::to_string(n) + " comma-separated integers");
      v.push_back(x);
      if (comma == std::string::npos) break;
      pos = comma + 1;
    }
    if (v.size() != n)
      throw InputError(std::string(flag) + ": '" + s + "' is not " + std::to_string(n) + " comma-separated integers");
    return v;
  };
  // inside the image, in 64 bits: x + w of two large ints overflows int (and wrapped
  // negative, passed validateOptions' check, rendering nothing)
  auto checkInside = [&o](const std::string& flag, const std::string& given) {
    if (o.cropX < 0 || o.cropY < 0 || int64_t(o.cropX) + o.cropW > o.width || int64_t(o.cropY) + o.cropH > o.height)
      throw InputError(flag + ": " + given + " is not inside the " + std::to_string(o.width) + "x" +
                       std::to_string(o.height) + " image");
  };
  if (crop) {
    const auto v = parseInts(*crop, 4, "--crop");
    o.cropX = v[0]; o.cropY = v[1]; o.cropW = v[2]; o.cropH = v[3];
    if (o.cropW <= 0 || o.cropH <= 0) throw InputError("--crop: width and height must be > 0");
    checkInside("--crop", *crop);
  }
  if (pixel) {
    const auto v = parseInts(*pixel, 2, "--pixel");
    o.cropX = v[0]; o.cropY = v[1]; o.cropW = 1; o.cropH = 1;
    checkInside("--pixel", *pixel);
  }
  validateOptions(o, "command line");
  // Each tile costs about 3 KB of records and scheduling besides its pixels: --tile 1 at
  // 1024x1024 (1M tiles) took gigabytes and hundreds of times the frame's own time, at
  // 16384x16384 it would be 268M tiles (~800 GB). 2^20 tiles allow the default tile of 32 up to 32768 pixels a side.
  const int64_t tiles = (int64_t(o.width) + o.tile - 1) / o.tile * ((int64_t(o.height) + o.tile - 1) / o.tile);
  if (tiles > kMaxTiles)
    throw InputError("--tile: " + std::to_string(o.tile) + " cuts the " + std::to_string(o.width) + "x" +
                     std::to_string(o.height) + " image into " + std::to_string(tiles) + " tiles, more than " +
                     std::to_string(kMaxTiles) + " (use a larger tile)");
  if (entry.check) entry.check(scene, o);
  return o;
}

}  // namespace tegel

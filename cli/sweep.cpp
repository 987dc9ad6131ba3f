#include "sweep.h"
#include "distributed.h"

#include "backends.h"
#include "sweep_internal.h"

#include "core/files.h"
#include "core/image_io.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>

namespace tegel {
namespace fs = std::filesystem;

std::vector<const BackendKnob*> sweep_detail::knobAxes() {
  std::vector<const BackendKnob*> out;
  for (const KnobUse& u : allKnobs())
    if (!u.knob->axisValues.empty()) out.push_back(u.knob);
  return out;
}

using namespace sweep_detail;
namespace {

// Above this many triangles a prepared backend per point is not kept alive (memory), and
// the points are timed one after another instead of round-robin.
constexpr size_t kInterleaveMaxTriangles = 300000;
// At most this many points in one sweep (each one is rendered reps times).
constexpr uint64_t kMaxSweepPoints = 10000;

std::string canonicalAxis(std::string name) {
  std::replace(name.begin(), name.end(), '-', '_');
  std::transform(name.begin(), name.end(), name.begin(), [](unsigned char c) { return std::tolower(c); });
  return name;
}

int parseIntValue(const std::string& axis, const std::string& v) {
  int out = 0;
  const auto r = std::from_chars(v.data(), v.data() + v.size(), out);
  if (r.ec != std::errc() || r.ptr != v.data() + v.size())
    throw InputError("--axis " + axis + "=" + v + ": '" + v + "' is not an integer");
  return out;
}

double parseDoubleValue(const std::string& axis, const std::string& v) {
  char* end = nullptr;
  const double d = std::strtod(v.c_str(), &end);
  if (v.empty() || end != v.c_str() + v.size() || !std::isfinite(d))
    throw InputError("--axis " + axis + "=" + v + ": '" + v + "' is not a number");
  return d;
}

// Backends in which an axis acts (empty: all of them): a backend knob in the backends that
// have it, a core option in those that do not ignore it (BackendEntry::ignores).
std::vector<std::string> axisBackends(const std::string& axis) {
  std::vector<std::string> having, notIgnoring;
  bool isKnob = false;
  for (const BackendEntry& e : backendRegistry()) {
    if (e.knob(axis)) {
      isKnob = true;
      having.push_back(e.name);
    }
    if (std::find(e.ignores.begin(), e.ignores.end(), axis) == e.ignores.end()) notIgnoring.push_back(e.name);
  }
  if (isKnob) return having;
  if (notIgnoring.size() == backendRegistry().size()) return {};
  return notIgnoring;
}

const BackendKnob* knobAxis(const std::string& axis) {
  for (const BackendKnob* k : knobAxes())
    if (k->name == axis) return k;
  return nullptr;
}

// Everything that changes the image or the time of a render: equal keys render once.
std::string optionsKey(const RenderOptions& o) {
  std::ostringstream s;
  s << o.backend << '|' << int(o.shading) << o.shadingForced << '|' << int(o.specular) << '|'
    << o.maxDepth << '|' << o.spp << '|' << toString(o.cull) << '|' << int(o.aa) << '|' << o.width << 'x' << o.height << '|'
    << o.threads << '|' << o.tile << '|' << int(o.tileOrder) << '|' << o.effectsAll << '|' << int(o.math)
    << '|' << o.minWeight;
  for (const auto& [k, v] : o.knobs) s << '|' << k << '=' << v;
  return s.str();
}

std::string slug(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '-' || c == '_') out += c;
    else if (c == '=') out += '-';
    else out += '_';
  }
  return out;
}

// FNV-1a of the scene file: the cached ground truth is tied to the scene's content.
std::string contentHash(const fs::path& p) {
  const std::string text = readTextFile(p);
  uint32_t h = 2166136261u;
  for (unsigned char c : text) h = (h ^ c) * 16777619u;
  char buf[16];
  std::snprintf(buf, sizeof buf, "%08x", h);
  return buf;
}

double loadAverage() {
  std::ifstream f("/proc/loadavg");
  double v = -1;
  f >> v;
  return v;
}

std::string cpuName() {
  std::ifstream f("/proc/cpuinfo");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind("model name", 0) == 0) {
      const auto colon = line.find(':');
      if (colon != std::string::npos) return line.substr(line.find_first_not_of(" \t", colon + 1));
    }
  return "unknown CPU";
}

struct Rendered {
  double prepare = 0, render = 0, renderMin = 0;
  Framebuffer fb;
  std::vector<std::string> dropped;
  int threads = 0;
};

// Prepares the backend `reps` times (median prepare time), then renders one untimed
// warm-up frame (thread start-up, caches) and `reps` timed frames (median render time).
Rendered renderReps(const Scene& scene, const RenderOptions& opt, int reps) {
  std::vector<double> prep, rend;
  Rendered r;
  std::unique_ptr<Renderer> renderer;
  for (int i = 0; i < reps; ++i) {
    renderer = std::make_unique<Renderer>(scene, opt, createBackend(opt));
    prep.push_back(renderer->baseStats().seconds.prepare);
  }
  for (const auto& d : renderer->baseStats().effects.dropped)
    r.dropped.push_back(std::string(effectName(d.first)) + ": " + d.second);
  RenderStats stats;
  renderer->renderFrame(scene.camera, r.fb, stats);
  for (int i = 0; i < reps; ++i) {
    renderer->renderFrame(scene.camera, r.fb, stats);
    rend.push_back(stats.seconds.render);
  }
  r.threads = stats.threads;
  r.prepare = median(prep);
  r.render = median(rend);
  r.renderMin = *std::min_element(rend.begin(), rend.end());
  return r;
}

// scripts/plot_sweep.py: TEGEL_PLOT_SCRIPT, else beside the build folder of the binary,
// else under the current folder.
fs::path findPlotScript() {
  if (const char* env = std::getenv("TEGEL_PLOT_SCRIPT")) return env;
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  std::vector<fs::path> candidates;
  if (!ec) {
    candidates.push_back(exe.parent_path().parent_path() / "scripts/plot_sweep.py");
    candidates.push_back(exe.parent_path().parent_path().parent_path() / "scripts/plot_sweep.py");
  }
  candidates.push_back(fs::current_path(ec) / "scripts/plot_sweep.py");
  for (const auto& c : candidates)
    if (fs::exists(c, ec)) return c;
  return {};
}

std::string shellQuote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

}  // namespace

const std::vector<std::string>& sweepAxisNames() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n = {"backend", "shading", "specular", "spp", "max_depth", "min_weight"};
    for (const BackendKnob* k : knobAxes()) n.push_back(k->name);  // tessellation, sah_bins, ...
    n.push_back("math");
    n.push_back("tile");
    return n;
  }();
  return names;
}

std::vector<std::string> defaultAxisValues(const std::string& axis) {
  if (axis == "backend") {
    std::vector<std::string> all;
    for (const BackendEntry& e : backendRegistry()) all.push_back(e.name);
    return all;
  }
  if (axis == "shading") return {"flat", "gouraud", "phong"};
  if (axis == "specular") return {"phong", "blinn"};
  if (axis == "spp") return {"1", "2", "4", "8", "16", "64"};
  if (axis == "max_depth") return {"0", "1", "2", "3", "5", "8"};
  if (axis == "min_weight") return {"0", "0.001", "0.0039", "0.01", "0.05", "0.2"};
  if (axis == "math") return {"exact", "fast"};
  if (axis == "tile") return {"8", "16", "32", "64", "128"};
  if (const BackendKnob* k = knobAxis(axis)) return k->axisValues;
  throw InputError("--axis: unknown axis '" + axis + "' (" + joinNames(sweepAxisNames()) + ")");
}

SweepAxis parseAxisSpec(const std::string& spec) {
  SweepAxis a;
  const auto eq = spec.find('=');
  a.name = canonicalAxis(spec.substr(0, eq));
  const auto& names = sweepAxisNames();
  if (std::find(names.begin(), names.end(), a.name) == names.end())
    throw InputError("--axis " + spec + ": unknown axis '" + spec.substr(0, eq) + "' (" + joinNames(names) + ")");
  if (eq == std::string::npos) {
    a.values = defaultAxisValues(a.name);
    return a;
  }
  std::stringstream ss(spec.substr(eq + 1));
  std::string v;
  while (std::getline(ss, v, ',')) {
    if (v.empty()) throw InputError("--axis " + spec + ": empty value");
    a.values.push_back(v);
  }
  if (a.values.empty()) throw InputError("--axis " + spec + ": no values (NAME=V1,V2,...)");
  return a;
}

void applyAxisValue(CliRenderFlags& f, const std::string& axis, const std::string& v) {
  if (axis == "backend") f.backend = v;
  else if (axis == "shading") f.shading = v;
  else if (axis == "specular") f.specular = v;
  else if (axis == "math") f.math = v;
  else if (axis == "spp") f.spp = parseIntValue(axis, v);
  else if (axis == "max_depth") f.maxDepth = parseIntValue(axis, v);
  else if (axis == "tile") f.tile = parseIntValue(axis, v);
  else if (axis == "min_weight") f.minWeight = parseDoubleValue(axis, v);
  else if (knobAxis(axis)) f.knobs[axis] = parseIntValue(axis, v);
  else throw InputError("--axis: unknown axis '" + axis + "' (" + joinNames(sweepAxisNames()) + ")");
}

std::vector<bool> paretoFront(const std::vector<std::pair<double, double>>& te) {
  std::vector<bool> front(te.size(), true);
  for (size_t i = 0; i < te.size(); ++i)
    for (size_t j = 0; j < te.size() && front[i]; ++j) {
      if (i == j) continue;
      const bool noWorse = te[j].first <= te[i].first && te[j].second <= te[i].second;
      const bool better = te[j].first < te[i].first || te[j].second < te[i].second;
      if (noWorse && better) front[i] = false;
    }
  return front;
}

namespace {

using Clock = std::chrono::steady_clock;

// "tegel sweep: ..." on stderr unless --quiet.
struct SweepLog {
  bool quiet = false;
  void operator()(const std::string& s) const {
    if (!quiet) std::cerr << "tegel sweep: " << s << "\n";
  }
};

void checkSweepConfig(const SweepConfig& cfg) {
  if (cfg.reps < 1 || cfg.reps > 1000) throw InputError("--reps: must be in 1..1000");
  if (cfg.truthSpp < 1 || cfg.truthSpp > 4096) throw InputError("--truth-spp: must be in 1..4096");
  if (cfg.truthDepth < 0 || cfg.truthDepth > 64) throw InputError("--truth-depth: must be in 0..64");
  if (!(cfg.ppd > 0 && cfg.ppd < 1e4)) throw InputError("--ppd: must be in (0, 10000)");
  if (cfg.grid && cfg.axes.empty()) throw InputError("--grid: name the axes to cross with --axis");
}

// The axes given, or every axis with its default values; refuses more than kMaxSweepPoints
// points, counted before the points are built: --grid over 4 axes of 100 values is 10^8
// points (gigabytes of options, then 10^8 renders).
std::vector<SweepAxis> sweepAxes(const SweepConfig& cfg) {
  std::vector<SweepAxis> axes = cfg.axes;
  if (axes.empty())
    for (const auto& n : sweepAxisNames()) axes.push_back({n, defaultAxisValues(n)});
  uint64_t count = cfg.grid ? 1 : 0;
  for (const SweepAxis& a : axes)
    count = cfg.grid ? std::min<uint64_t>(count * a.values.size(), kMaxSweepPoints + 1) : count + a.values.size();
  if (count > kMaxSweepPoints)
    throw InputError(std::string(cfg.grid ? "--grid" : "--axis") + ": more than " + std::to_string(kMaxSweepPoints) +
                     " points to render");
  return axes;
}

// The point's options from its flags; an InputError names the point's axis settings.
void resolvePoint(SweepPoint& p, const CliRenderFlags& flags, const Scene& scene) {
  try {
    p.opt = flags.resolve(scene);
  } catch (const InputError& e) {
    std::string where;
    for (const auto& [k, v] : p.settings) where += (where.empty() ? "" : " ") + k + "=" + v;
    throw InputError("--axis " + where + ": " + e.what());
  }
}

// One axis at a time around the base settings; an axis that does not act in the base
// backend is swept on the first backend in which it does.
void addOneAxisPoints(const SweepConfig& cfg, const Scene& scene, const RenderOptions& base,
                      const std::vector<SweepAxis>& axes, std::vector<SweepPoint>& points) {
  for (const SweepAxis& a : axes) {
    const std::vector<std::string> acting = axisBackends(a.name);
    for (const std::string& v : a.values) {
      SweepPoint p;
      p.series = a.name;
      p.label = a.name + "=" + v;
      p.settings = {{a.name, v}};
      CliRenderFlags flags = cfg.base;
      if (!acting.empty() && std::find(acting.begin(), acting.end(), base.backend) == acting.end()) {
        flags.backend = acting.front();
        p.note = "on " + acting.front();
      }
      applyAxisValue(flags, a.name, v);
      resolvePoint(p, flags, scene);
      points.push_back(p);
    }
  }
}

// The cross product of the axes: the last axis varies fastest and labels the point, the
// others name its series.
void addGridPoints(const SweepConfig& cfg, const Scene& scene, const std::vector<SweepAxis>& axes,
                   std::vector<SweepPoint>& points) {
  std::vector<size_t> idx(axes.size(), 0);
  while (true) {
    SweepPoint p;
    CliRenderFlags flags = cfg.base;
    for (size_t k = 0; k < axes.size(); ++k) {
      const std::string& v = axes[k].values[idx[k]];
      p.settings.push_back({axes[k].name, v});
      applyAxisValue(flags, axes[k].name, v);
      const std::string kv = axes[k].name + "=" + v;
      if (k + 1 < axes.size()) p.series += (p.series.empty() ? "" : " ") + kv;
      else p.label = kv;
    }
    if (p.series.empty()) p.series = axes.back().name;
    resolvePoint(p, flags, scene);
    points.push_back(p);
    size_t k = axes.size();
    while (k > 0 && ++idx[k - 1] == axes[k - 1].values.size()) idx[--k] = 0;
    if (k == 0) break;
  }
}

// Every point, all validated before anything renders: the base settings first, as a row
// of their own only where no axis point has their options (an axis value equal to the
// base's, such as spp=1, is marked `base` instead: the same render listed twice was two
// identical rows).
std::vector<SweepPoint> buildPoints(const SweepConfig& cfg, const Scene& scene, const RenderOptions& base) {
  const std::vector<SweepAxis> axes = sweepAxes(cfg);
  std::vector<SweepPoint> points;
  SweepPoint b;
  b.series = "base";
  b.label = "base settings";
  b.opt = base;
  b.base = true;
  points.push_back(b);
  if (cfg.grid) addGridPoints(cfg, scene, axes, points);
  else addOneAxisPoints(cfg, scene, base, axes, points);
  const std::string key = optionsKey(base);
  bool covered = false;
  for (size_t i = 1; i < points.size(); ++i)
    if (optionsKey(points[i].opt) == key) {
      points[i].base = true;
      covered = true;
    }
  if (covered) points.erase(points.begin());
  return points;
}

// Every output folder and file checked before the truth and the points render (a file
// named maps, or a folder named results.csv, used to fail only at the end).
void prepareOutputFolder(const SweepConfig& cfg) {
  std::error_code ec;
  fs::create_directories(cfg.out, ec);
  if (!fs::is_directory(cfg.out, ec)) throw InputError("--out " + cfg.out.string() + ": cannot create the folder");
  for (const auto& [wanted, sub] : {std::pair{cfg.maps, "maps"}, std::pair{cfg.saveImages, "images"}}) {
    if (!wanted) continue;
    fs::create_directories(cfg.out / sub, ec);
    if (!fs::is_directory(cfg.out / sub, ec))
      throw InputError("--out " + cfg.out.string() + ": cannot create the folder " + (cfg.out / sub).string());
  }
  for (const char* f : {"results.csv", "results.json", "results.md", "plot.png"}) {
    checkWritable(cfg.out / f);
    if (fs::equivalent(cfg.out / f, cfg.scene, ec))  // `tegel sweep results.json --out .`
      throw InputError("--out " + cfg.out.string() + ": " + (cfg.out / f).string() + " is the input scene file " +
                       cfg.scene.string() + " (it would be overwritten)");
  }
}

// The ground truth: the reference backend with many samples and deep recursion, cached in
// the sweep folder under a name that holds its settings and the scene's content hash.
// Fills res.truthFile, res.truthSettings and res.truthSeconds.
Image groundTruth(const SweepConfig& cfg, const Scene& scene, RenderOptions& truthOpt, SweepResult& res,
                  const SweepLog& log) {
  CliRenderFlags tf = cfg.base;
  tf.backend = "reference";
  tf.spp = cfg.truthSpp;
  tf.maxDepth = cfg.truthDepth;
  tf.minWeight = 0.0;
  tf.shading = "phong";
  tf.math = "exact";
  truthOpt = tf.resolve(scene);
  res.truthSettings = "reference backend (double precision), " + std::to_string(cfg.truthSpp) +
                      " spp, max_depth " + std::to_string(cfg.truthDepth) +
                      ", min_weight 0 (no ray-weight cutoff), Phong shading on every material, specular " +
                      toString(truthOpt.specular) + ", exact math";
  const std::string truthName = "truth_" + slug(cfg.scene.stem().string()) + "_" + std::to_string(truthOpt.width) +
                                "x" + std::to_string(truthOpt.height) + "_spp" + std::to_string(cfg.truthSpp) +
                                "_d" + std::to_string(cfg.truthDepth) + "_w0_phong_" + toString(truthOpt.specular) +
                                "_" + contentHash(cfg.scene) + ".exr";
  res.truthFile = truthName;
  Image truth;
  std::error_code ec;
  if (fs::exists(cfg.out / truthName, ec)) {
    try {
      truth = readImage(cfg.out / truthName);
    } catch (const InputError& e) {
      throw InputError(std::string(e.what()) + " (the cached ground truth: delete it to render it again)");
    }
    log("ground truth from the cache: " + (cfg.out / truthName).string());
  } else {
    log("rendering the ground truth: " + res.truthSettings);
    std::unique_ptr<Backend> ref;
    try {
      ref = createBackend(truthOpt);
    } catch (const InputError& e) {
      throw InputError(std::string("sweep: the ground truth needs the reference backend: ") + e.what());
    }
    const auto t0 = Clock::now();
    Renderer renderer(scene, truthOpt, std::move(ref));
    Framebuffer fb;
    RenderStats stats;
    renderer.renderFrame(scene.camera, fb, stats);
    res.truthSeconds = std::chrono::duration<double>(Clock::now() - t0).count();
    truth = toImage(fb);
    writeImage(cfg.out / truthName, truth);
    writeImage(cfg.out / (fs::path(truthName).stem().string() + ".png"), truth);
    log("ground truth rendered in " + fmt("%.2f", res.truthSeconds) + " s");
  }
  if (truth.width != truthOpt.width || truth.height != truthOpt.height)
    throw InputError((cfg.out / truthName).string() + ": cached ground truth has the wrong size");
  return truth;
}

// A point being measured: its last prepared Renderer (round-robin timing only) and times.
struct Live {
  size_t point;
  std::unique_ptr<Renderer> renderer;
  Rendered r;
  std::vector<double> prep, rend;
};

// Prepares the point `reps` times (median prepare time) and keeps the last Renderer after
// one untimed warm-up frame, or (interleave false) times the point on its own.
Live prepareLive(const Scene& scene, size_t i, const RenderOptions& opt, int reps, bool interleave) {
  Live l;
  l.point = i;
  if (!interleave) {
    l.r = renderReps(scene, opt, reps);
    return l;
  }
  for (int k = 0; k < reps; ++k) {
    l.renderer = std::make_unique<Renderer>(scene, opt, createBackend(opt));
    l.prep.push_back(l.renderer->baseStats().seconds.prepare);
  }
  for (const auto& d : l.renderer->baseStats().effects.dropped)
    l.r.dropped.push_back(std::string(effectName(d.first)) + ": " + d.second);
  RenderStats stats;
  l.renderer->renderFrame(scene.camera, l.r.fb, stats);  // warm-up
  l.r.threads = stats.threads;
  return l;
}

// Pass 1: dedupe (dupOf: the index of the point with equal options), skip unavailable
// backends and points a backend refuses, prepare the rest (prepareLive).
std::vector<Live> preparePoints(const Scene& scene, std::vector<SweepPoint>& points, std::vector<size_t>& dupOf,
                                int reps, bool interleave, const SweepLog& log) {
  std::vector<Live> live;
  std::map<std::string, size_t> measured;  // options key -> index of the measured point
  dupOf.assign(points.size(), SIZE_MAX);
  std::map<std::string, std::string> unavailable;  // backend -> why
  for (size_t i = 0; i < points.size(); ++i) {
    SweepPoint& p = points[i];
    const std::string key = optionsKey(p.opt);
    if (auto it = measured.find(key); it != measured.end()) {
      dupOf[i] = it->second;
      continue;
    }
    measured[key] = i;
    if (auto u = unavailable.find(p.opt.backend); u != unavailable.end()) {
      p.skipped = true;
      p.skipReason = u->second;
      continue;
    }
    try {
      (void)createBackend(p.opt);
    } catch (const InputError& e) {
      p.skipped = true;
      p.skipReason = e.what();
      unavailable[p.opt.backend] = e.what();
      log("warning: skipping the " + p.opt.backend + " points: " + e.what());
      continue;
    }
    try {
      live.push_back(prepareLive(scene, i, p.opt, reps, interleave));
    } catch (const InputError& e) {  // a backend refusing a setting: skip the point, keep sweeping
      p.skipped = true;
      p.skipReason = e.what();
      log("warning: skipping " + p.label + ": " + e.what());
    }
  }
  return live;
}

// Pass 2: the timed frames, round-robin over the points, so that a burst of load from other
// processes spreads over all points instead of hitting one point's every rep.
void timeRoundRobin(const Scene& scene, std::vector<Live>& live, int reps) {
  for (int k = 0; k < reps; ++k)
    for (Live& l : live) {
      RenderStats stats;
      l.renderer->renderFrame(scene.camera, l.r.fb, stats);
      l.rend.push_back(stats.seconds.render);
    }
  for (Live& l : live) {
    l.r.prepare = median(l.prep);
    l.r.render = median(l.rend);
    l.r.renderMin = *std::min_element(l.rend.begin(), l.rend.end());
    l.renderer.reset();
  }
}

// Pass 3: times, error against the truth, FLIP map and image of every measured point.
void scorePoints(const SweepConfig& cfg, const Image& truth, std::vector<Live>& live, std::vector<SweepPoint>& points,
                 SweepResult& res, const SweepLog& log) {
  for (Live& l : live) {
    SweepPoint& p = points[l.point];
    const Rendered& r = l.r;
    res.threads = r.threads;
    p.reps = cfg.reps;
    p.prepareSeconds = r.prepare;
    p.renderSeconds = r.render;
    p.renderMinSeconds = r.renderMin;
    p.totalSeconds = r.prepare + r.render;
    p.dropped = r.dropped;
    const Image img = toImage(r.fb);
    FlipResult flip;
    p.metrics = compareImages(truth, img, cfg.ppd, &flip, p.label);
    const std::string name = p.series == "base" ? "base" : slug(p.series == p.settings.front().first
                                                                     ? p.label
                                                                     : p.series + "_" + p.label);
    if (cfg.maps) {
      p.mapFile = "maps/" + name + ".png";
      writeFlipMap(cfg.out / p.mapFile, flip);
    }
    if (cfg.saveImages) writeImage(cfg.out / ("images/" + name + ".png"), img);
    log(p.label + (p.note.empty() ? "" : " (" + p.note + ")") + ": render " + fmt("%.2f", 1e3 * p.renderSeconds) +
        " ms, prepare " + fmt("%.2f", 1e3 * p.prepareSeconds) + " ms, FLIP " + fmt("%.4f", p.metrics.flipMean) +
        ", PSNR " + fmt("%.2f", p.metrics.simple.psnr) + " dB");
  }
}

// A point with the options of an earlier one takes its results.
void copyDuplicates(std::vector<SweepPoint>& points, const std::vector<size_t>& dupOf) {
  for (size_t i = 0; i < points.size(); ++i) {
    if (dupOf[i] == SIZE_MAX) continue;
    const SweepPoint& src = points[dupOf[i]];
    SweepPoint& p = points[i];
    p.skipped = src.skipped;
    p.skipReason = src.skipReason;
    p.reps = src.reps;
    p.prepareSeconds = src.prepareSeconds;
    p.renderSeconds = src.renderSeconds;
    p.renderMinSeconds = src.renderMinSeconds;
    p.totalSeconds = src.totalSeconds;
    p.metrics = src.metrics;
    p.mapFile = src.mapFile;
    p.dropped = src.dropped;
  }
}

// Under mpirun: the points dealt across the ranks (dist::dealItems), each timed on its own
// (renderReps; no round-robin across ranks) and its image sent to rank 0, which scores them
// all. Dedupe and the skipped backends are decided alike on every rank.
std::vector<Live> measureDistributed(const SweepConfig& cfg, const Scene& scene, std::vector<SweepPoint>& points,
                                     std::vector<size_t>& dupOf, const SweepLog& log) {
  std::vector<size_t> todo;
  std::map<std::string, size_t> measured;
  std::map<std::string, std::string> unavailable;
  dupOf.assign(points.size(), SIZE_MAX);
  for (size_t i = 0; i < points.size(); ++i) {
    SweepPoint& p = points[i];
    const std::string key = optionsKey(p.opt);
    if (auto it = measured.find(key); it != measured.end()) {
      dupOf[i] = it->second;
      continue;
    }
    measured[key] = i;
    if (auto u = unavailable.find(p.opt.backend); u != unavailable.end()) {
      p.skipped = true;
      p.skipReason = u->second;
      continue;
    }
    try {
      (void)createBackend(p.opt);
    } catch (const InputError& e) {
      p.skipped = true;
      p.skipReason = e.what();
      unavailable[p.opt.backend] = e.what();
      log("warning: skipping the " + p.opt.backend + " points: " + e.what());
      continue;
    }
    todo.push_back(i);
  }
  // one point: a JSON header line, then the image's rgb floats
  auto work = [&](int k) -> std::string {
    const SweepPoint& p = points[todo[size_t(k)]];
    nlohmann::json h;
    Rendered r;
    try {
      r = renderReps(scene, p.opt, cfg.reps);
    } catch (const InputError& e) {  // a backend refusing a setting: the point is skipped
      return nlohmann::json{{"skip", e.what()}}.dump() + "\n";
    }
    h = {{"prepare", r.prepare}, {"render", r.render},   {"render_min", r.renderMin},
         {"threads", r.threads}, {"dropped", r.dropped}, {"width", r.fb.width},
         {"height", r.fb.height}, {"rank", dist::rank()}};
    std::string out = h.dump() + "\n";
    out.append(reinterpret_cast<const char*>(r.fb.rgb.data()), r.fb.rgb.size() * sizeof(float));
    return out;
  };
  const std::vector<std::string> results = dist::dealItems(int(todo.size()), work);
  std::vector<Live> live;
  for (size_t k = 0; k < results.size(); ++k) {
    const std::string& msg = results[k];
    const size_t nl = msg.find('\n');
    const nlohmann::json h = nlohmann::json::parse(msg.substr(0, nl));
    SweepPoint& p = points[todo[k]];
    if (h.contains("skip")) {
      p.skipped = true;
      p.skipReason = h["skip"].get<std::string>();
      log("warning: skipping " + p.label + ": " + p.skipReason);
      continue;
    }
    Live l;
    l.point = todo[k];
    l.r.prepare = h["prepare"];
    l.r.render = h["render"];
    l.r.renderMin = h["render_min"];
    l.r.threads = h["threads"];
    l.r.dropped = h["dropped"].get<std::vector<std::string>>();
    l.r.fb.resize(h["width"], h["height"]);
    if (msg.size() - nl - 1 != l.r.fb.rgb.size() * sizeof(float)) throw std::runtime_error("sweep: a damaged result");
    std::memcpy(l.r.fb.rgb.data(), msg.data() + nl + 1, l.r.fb.rgb.size() * sizeof(float));
    live.push_back(std::move(l));
  }
  return live;
}

// Measures every point (equal options render once) and scores it against the truth.
// Scenes too big to keep a prepared backend per point alive are timed point by point.
void measurePoints(const SweepConfig& cfg, const Scene& scene, const Image& truth, std::vector<SweepPoint>& points,
                   SweepResult& res, const SweepLog& log) {
  // one untimed frame first, so that the first point does not pay for process-wide start-up
  try {
    (void)renderReps(scene, res.baseOptions, 1);
  } catch (const InputError&) {  // base backend unavailable: its points are skipped below
  }
  const bool interleave = scene.triangleCount() <= kInterleaveMaxTriangles;
  std::vector<size_t> dupOf;
  std::vector<Live> live = preparePoints(scene, points, dupOf, cfg.reps, interleave, log);
  if (interleave) timeRoundRobin(scene, live, cfg.reps);
  scorePoints(cfg, truth, live, points, res, log);
  copyDuplicates(points, dupOf);
}

// Pareto front over the measured points (render time, the table's and the plot's time, and
// mean FLIP).
void markPareto(std::vector<SweepPoint>& points) {
  std::vector<std::pair<double, double>> te;
  std::vector<size_t> which;
  for (size_t i = 0; i < points.size(); ++i)
    if (!points[i].skipped) {
      te.push_back({points[i].renderSeconds, points[i].metrics.flipMean});
      which.push_back(i);
    }
  const std::vector<bool> front = paretoFront(te);
  for (size_t k = 0; k < which.size(); ++k) points[which[k]].pareto = front[k];
}

// plot.png through scripts/plot_sweep.py (a warning, not an error, when it cannot run).
void plotResults(const SweepConfig& cfg, const SweepLog& log) {
  const fs::path script = findPlotScript();
  if (script.empty()) {
    log("warning: scripts/plot_sweep.py not found (set TEGEL_PLOT_SCRIPT); no plot.png");
    return;
  }
  std::error_code ec;
  const std::string python = fs::exists("/usr/bin/python3", ec) ? "/usr/bin/python3" : "python3";
  const std::string cmd = python + " " + shellQuote(script.string()) + " " +
                          shellQuote((cfg.out / "results.json").string()) + " " +
                          shellQuote((cfg.out / "plot.png").string());
  if (std::system(cmd.c_str()) != 0)
    log("warning: the plot failed (is python3-matplotlib installed? scripts/setup.sh installs it): " + cmd);
  else
    log("wrote " + (cfg.out / "plot.png").string());
}

}  // namespace

SweepResult runSweep(const SweepConfig& cfg) {
  const bool rank0 = dist::rank() == 0;
  const SweepLog log{cfg.quiet || !rank0};
  // under mpirun: rank 0 loads and checks, the other ranks load from its bytes
  Scene scene;
  SweepResult res;
  std::vector<SweepPoint> points;
  dist::planEverywhere([&](bool) {
    checkSweepConfig(cfg);
    scene = loadScene(cfg.scene, cfg.base.importOptions());
    res.baseOptions = cfg.base.resolve(scene);
    points = buildPoints(cfg, scene, res.baseOptions);
    if (rank0) prepareOutputFolder(cfg);
  });
  const double loadStart = loadAverage();
  for (const std::string& w : scene.warnings) log("warning: " + w);
  res.scene = cfg.scene.string();
  res.width = res.baseOptions.width;
  res.height = res.baseOptions.height;

  RenderOptions truthOpt;
  Image truth;
  if (dist::active()) {
    // the points first (dealt across the ranks), then rank 0 renders the truth and scores
    std::vector<size_t> dupOf;
    std::vector<Live> live = measureDistributed(cfg, scene, points, dupOf, log);
    if (!rank0) return res;
    truth = groundTruth(cfg, scene, truthOpt, res, log);
    scorePoints(cfg, truth, live, points, res, log);
    copyDuplicates(points, dupOf);
  } else {
    truth = groundTruth(cfg, scene, truthOpt, res, log);
    measurePoints(cfg, scene, truth, points, res, log);
  }
  if (res.threads == 0) res.threads = truthOpt.threads > 0 ? truthOpt.threads : hardwareThreads();
  markPareto(points);
  res.points = std::move(points);
  res.loadStart = loadStart;
  res.loadEnd = loadAverage();

  writeOutputs(cfg, res, cpuName(), cfg.reps);
  log("wrote " + (cfg.out / "results.csv").string() + ", results.json, results.md");
  if (cfg.plot) plotResults(cfg, log);
  return res;
}

}  // namespace tegel

#include "sweep.h"

#include "backends.h"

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
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>

namespace tegel {
namespace fs = std::filesystem;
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

std::string joinNames(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
  return s;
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

// Backends in which a knob acts (empty: all of them).
std::vector<BackendKind> axisBackends(const std::string& axis) {
  if (axis == "tessellation") return {BackendKind::Raster};
  if (axis == "sah_bins") return {BackendKind::Ray};
  if (axis == "math") return {BackendKind::Raster, BackendKind::Ray};
  if (axis == "max_depth" || axis == "min_weight") return {BackendKind::Ray, BackendKind::Reference};
  return {};
}

// Everything that changes the image or the time of a render: equal keys render once.
std::string optionsKey(const RenderOptions& o) {
  std::ostringstream s;
  s << int(o.backend) << '|' << int(o.shading) << o.shadingForced << '|' << int(o.specular) << '|'
    << o.maxDepth << '|' << o.spp << '|' << toString(o.cull) << '|' << int(o.aa) << '|' << o.width << 'x' << o.height << '|'
    << o.threads << '|' << o.tile << '|' << int(o.tileOrder) << '|' << o.effectsAll << '|' << int(o.math)
    << '|' << o.minWeight << '|' << o.sahBins << '|' << o.tessellation << '|' << o.hiz << o.coverageDebug
    << o.terminatorFix;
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

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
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

std::string fmt(const char* f, double v) {
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

std::string shadingText(const RenderOptions& o) {
  return o.shadingForced ? std::string(toString(o.shading)) : std::string("scene:") + toString(o.shading);
}
std::string tessellationText(const RenderOptions& o) {
  return o.tessellation < 0 ? std::string("scene") : std::to_string(o.tessellation);
}

std::string describeOptions(const RenderOptions& o) {
  std::ostringstream s;
  s << "backend " << toString(o.backend) << ", shading " << shadingText(o) << ", specular "
    << toString(o.specular) << ", spp " << o.spp << ", max_depth " << o.maxDepth << ", min_weight "
    << fmt("%g", o.minWeight) << ", tessellation " << tessellationText(o) << ", math " << toString(o.math)
    << ", sah_bins " << o.sahBins << ", tile " << o.tile;
  return s.str();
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
    renderer = std::make_unique<Renderer>(scene, opt, createBackend(opt.backend));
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

nlohmann::json finiteOrNull(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

void writeOutputs(const SweepConfig& cfg, const SweepResult& res, const std::string& cpu, int reps) {
  // CSV: measured points only, so that every row has a time and every metric
  std::ostringstream csv;
  csv << "series,label,backend,shading,specular,spp,max_depth,min_weight,tessellation,math,sah_bins,tile,"
         "threads,width,height,reps,prepare_s,render_s,render_min_s,total_s,flip_mean,psnr_db,mre,max_error,diff2,pareto,map\n";
  for (const SweepPoint& p : res.points) {
    if (p.skipped) continue;
    const RenderOptions& o = p.opt;
    csv << p.series << ',' << p.label << ',' << toString(o.backend) << ',' << shadingText(o) << ','
        << toString(o.specular) << ',' << o.spp << ',' << o.maxDepth << ',' << fmt("%g", o.minWeight) << ','
        << tessellationText(o) << ',' << toString(o.math) << ',' << o.sahBins << ',' << o.tile << ','
        << res.threads << ',' << o.width << ',' << o.height << ',' << p.reps << ','
        << fmt("%.6g", p.prepareSeconds) << ',' << fmt("%.6g", p.renderSeconds) << ','
        << fmt("%.6g", p.renderMinSeconds) << ','
        << fmt("%.6g", p.totalSeconds) << ',' << fmt("%.6f", p.metrics.flipMean) << ','
        << fmt("%.4f", p.metrics.simple.psnr) << ',' << fmt("%.6f", p.metrics.simple.mre) << ','
        << fmt("%.6f", p.metrics.simple.maxError) << ',' << fmt("%.6f", p.metrics.simple.diff2) << ','
        << (p.pareto ? 1 : 0) << ',' << p.mapFile << '\n';
  }
  writeTextAtomic(cfg.out / "results.csv", csv.str());

  nlohmann::json j;
  j["scene"] = res.scene;
  j["width"] = res.width;
  j["height"] = res.height;
  j["threads"] = res.threads;
  j["reps"] = reps;
  j["cpu"] = cpu;
  j["hardware_threads"] = hardwareThreads();
  j["ppd"] = cfg.ppd;
  j["load_average"] = {{"start", res.loadStart}, {"end", res.loadEnd}};
  j["mode"] = cfg.grid ? "grid" : "one-axis";
  j["truth"] = {{"file", res.truthFile}, {"settings", res.truthSettings},
                {"render_s", res.truthSeconds < 0 ? nlohmann::json(nullptr) : nlohmann::json(res.truthSeconds)}};
  j["base"] = describeOptions(res.baseOptions);
  j["points"] = nlohmann::json::array();
  for (const SweepPoint& p : res.points) {
    nlohmann::json q;
    q["series"] = p.series;
    q["label"] = p.label;
    q["settings"] = nlohmann::json::object();
    for (const auto& [k, v] : p.settings) q["settings"][k] = v;
    q["options"] = describeOptions(p.opt);
    if (!p.note.empty()) q["note"] = p.note;
    if (p.skipped) {
      q["skipped"] = p.skipReason;
    } else {
      q["reps"] = p.reps;
      q["prepare_s"] = p.prepareSeconds;
      q["render_s"] = p.renderSeconds;
      q["render_min_s"] = p.renderMinSeconds;
      q["total_s"] = p.totalSeconds;
      q["flip_mean"] = p.metrics.flipMean;
      q["psnr_db"] = finiteOrNull(p.metrics.simple.psnr);
      q["mre"] = p.metrics.simple.mre;
      q["max_error"] = p.metrics.simple.maxError;
      q["diff2"] = p.metrics.simple.diff2;
      q["pareto"] = p.pareto;
      if (!p.mapFile.empty()) q["map"] = p.mapFile;
      if (!p.dropped.empty()) q["dropped_effects"] = p.dropped;
    }
    j["points"].push_back(q);
  }
  writeTextAtomic(cfg.out / "results.json", j.dump(2) + "\n");

  std::ostringstream md;
  md << "# tegel sweep: " << fs::path(res.scene).filename().string() << " at " << res.width << "x"
     << res.height << "\n\n";
  md << "- Ground truth: " << res.truthSettings << " (`" << res.truthFile << "`"
     << (res.truthSeconds >= 0 ? ", rendered in " + fmt("%.2f", res.truthSeconds) + " s" : ", from the cache")
     << ").\n";
  md << "- Base settings (the scene's, with the sweep's flags): " << describeOptions(res.baseOptions) << ".\n";
  md << "- Times: median of " << reps << " runs, " << res.threads << " threads on " << cpu << " ("
     << hardwareThreads() << " hardware threads; 1-minute load average " << fmt("%.1f", res.loadStart) << " at the start, "
     << fmt("%.1f", res.loadEnd) << " at the end); render = one frame after a warm-up frame (min = fastest run), "
        "prepare = backend set-up (BVH build etc.), timed separately.\n";
  md << "- Error against the ground truth: mean LDR-FLIP at " << fmt("%.4f", cfg.ppd)
     << " ppd, PSNR on sRGB 8-bit values, MRE = mean |t-r|/(r+0.01), max = largest channel "
        "difference (linear, clamped), diff>2 = pixels with an 8-bit channel off by more than 2.\n";
  md << "- **P** marks the Pareto front (no other point is both faster and more accurate).\n\n";
  md << "| axis | setting | render ms | min ms | prepare ms | mean FLIP | PSNR dB | MRE | max err | diff>2 % | P |\n";
  md << "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|:-:|\n";
  for (const SweepPoint& p : res.points) {
    std::string setting = p.label;
    if (!p.note.empty()) setting += " (" + p.note + ")";
    if (p.skipped) {
      md << "| " << p.series << " | " << setting << " | skipped: " << p.skipReason << " | | | | | | | | |\n";
      continue;
    }
    md << "| " << p.series << " | " << setting << " | " << fmt("%.2f", 1e3 * p.renderSeconds) << " | "
       << fmt("%.2f", 1e3 * p.renderMinSeconds) << " | "
       << fmt("%.2f", 1e3 * p.prepareSeconds) << " | " << fmt("%.4f", p.metrics.flipMean) << " | "
       << fmt("%.2f", p.metrics.simple.psnr) << " | " << fmt("%.4f", p.metrics.simple.mre) << " | "
       << fmt("%.3f", p.metrics.simple.maxError) << " | " << fmt("%.2f", 100.0 * p.metrics.simple.diff2)
       << " | " << (p.pareto ? "**P**" : "") << " |\n";
  }
  bool anyDropped = false;
  for (const SweepPoint& p : res.points)
    if (!p.skipped && !p.dropped.empty()) {
      if (!anyDropped) md << "\nEffects not simulated by a point's backend (they count as error):\n\n";
      anyDropped = true;
      md << "- " << p.label << ": " << joinNames(p.dropped) << "\n";
    }
  writeTextAtomic(cfg.out / "results.md", md.str());
}

}  // namespace

const std::vector<std::string>& sweepAxisNames() {
  static const std::vector<std::string> names = {"backend", "shading", "specular", "spp",
                                                 "max_depth", "min_weight", "tessellation", "math",
                                                 "sah_bins", "tile"};
  return names;
}

std::vector<std::string> defaultAxisValues(const std::string& axis) {
  if (axis == "backend") return {"raster", "ray", "reference"};
  if (axis == "shading") return {"flat", "gouraud", "phong"};
  if (axis == "specular") return {"phong", "blinn"};
  if (axis == "spp") return {"1", "2", "4", "8", "16", "64"};
  if (axis == "max_depth") return {"0", "1", "2", "3", "5", "8"};
  if (axis == "min_weight") return {"0", "0.001", "0.0039", "0.01", "0.05", "0.2"};
  if (axis == "tessellation") return {"0", "1", "2", "3", "4", "5"};
  if (axis == "math") return {"exact", "fast"};
  if (axis == "sah_bins") return {"2", "4", "8", "16", "32"};
  if (axis == "tile") return {"8", "16", "32", "64", "128"};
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
  else if (axis == "tessellation") f.tessellation = parseIntValue(axis, v);
  else if (axis == "sah_bins") f.sahBins = parseIntValue(axis, v);
  else if (axis == "tile") f.tile = parseIntValue(axis, v);
  else if (axis == "min_weight") f.minWeight = parseDoubleValue(axis, v);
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

SweepResult runSweep(const SweepConfig& cfg) {
  using Clock = std::chrono::steady_clock;
  if (cfg.reps < 1 || cfg.reps > 1000) throw InputError("--reps: must be in 1..1000");
  if (cfg.truthSpp < 1 || cfg.truthSpp > 4096) throw InputError("--truth-spp: must be in 1..4096");
  if (cfg.truthDepth < 0 || cfg.truthDepth > 64) throw InputError("--truth-depth: must be in 0..64");
  if (!(cfg.ppd > 0 && cfg.ppd < 1e4)) throw InputError("--ppd: must be in (0, 10000)");
  if (cfg.grid && cfg.axes.empty()) throw InputError("--grid: name the axes to cross with --axis");
  auto log = [&](const std::string& s) {
    if (!cfg.quiet) std::cerr << "tegel sweep: " << s << "\n";
  };

  const Scene scene = loadScene(cfg.scene);
  const double loadStart = loadAverage();
  for (const std::string& w : scene.warnings) log("warning: " + w);
  SweepResult res;
  res.scene = cfg.scene.string();
  res.baseOptions = cfg.base.resolve(scene);
  res.width = res.baseOptions.width;
  res.height = res.baseOptions.height;

  // ---- the points (all validated before anything is rendered) ----------------------
  std::vector<SweepAxis> axes = cfg.axes;
  if (axes.empty())
    for (const auto& n : sweepAxisNames()) axes.push_back({n, defaultAxisValues(n)});
  {
    // counted before the points are built: --grid over 4 axes of 100 values is 10^8 points
    // (gigabytes of options, then 10^8 renders)
    uint64_t count = cfg.grid ? 1 : 0;
    for (const SweepAxis& a : axes)
      count = cfg.grid ? std::min<uint64_t>(count * a.values.size(), kMaxSweepPoints + 1) : count + a.values.size();
    if (count > kMaxSweepPoints)
      throw InputError(std::string(cfg.grid ? "--grid" : "--axis") + ": more than " + std::to_string(kMaxSweepPoints) +
                       " points to render");
  }
  auto resolvePoint = [&](SweepPoint& p, const CliRenderFlags& flags) {
    try {
      p.opt = flags.resolve(scene);
    } catch (const InputError& e) {
      std::string where;
      for (const auto& [k, v] : p.settings) where += (where.empty() ? "" : " ") + k + "=" + v;
      throw InputError("--axis " + where + ": " + e.what());
    }
  };
  std::vector<SweepPoint> points;
  {
    SweepPoint base;
    base.series = "base";
    base.label = "base settings";
    base.opt = res.baseOptions;
    points.push_back(base);
  }
  if (!cfg.grid) {
    for (const SweepAxis& a : axes) {
      const auto acting = axisBackends(a.name);
      for (const std::string& v : a.values) {
        SweepPoint p;
        p.series = a.name;
        p.label = a.name + "=" + v;
        p.settings = {{a.name, v}};
        CliRenderFlags flags = cfg.base;
        if (!acting.empty() && std::find(acting.begin(), acting.end(), res.baseOptions.backend) == acting.end()) {
          flags.backend = toString(acting.front());
          p.note = std::string("on ") + toString(acting.front());
        }
        applyAxisValue(flags, a.name, v);
        resolvePoint(p, flags);
        points.push_back(p);
      }
    }
  } else {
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
      resolvePoint(p, flags);
      points.push_back(p);
      size_t k = axes.size();
      while (k > 0 && ++idx[k - 1] == axes[k - 1].values.size()) idx[--k] = 0;
      if (k == 0) break;
    }
  }

  std::error_code ec;
  fs::create_directories(cfg.out, ec);
  if (!fs::is_directory(cfg.out, ec)) throw InputError("--out " + cfg.out.string() + ": cannot create the folder");
  // every output folder and file checked before the truth and the points render (a file
  // named maps, or a folder named results.csv, used to fail only at the end)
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

  // ---- ground truth: reference backend, many samples, deep recursion, cached --------
  CliRenderFlags tf = cfg.base;
  tf.backend = "reference";
  tf.spp = cfg.truthSpp;
  tf.maxDepth = cfg.truthDepth;
  tf.minWeight = 0.0;
  tf.shading = "phong";
  tf.math = "exact";
  const RenderOptions truthOpt = tf.resolve(scene);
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
      ref = createBackend(BackendKind::Reference);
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

  // ---- measure every point (equal options are rendered once) ------------------------
  // one untimed frame first, so that the first point does not pay for process-wide start-up
  try {
    (void)renderReps(scene, res.baseOptions, 1);
  } catch (const InputError&) {  // base backend unavailable: its points are skipped below
  }
  // Pass 1: dedupe, skip unavailable backends, prepare each remaining point `reps` times
  // (median prepare time) and keep its last Renderer with one untimed warm-up frame.
  // Pass 2: the timed frames, round-robin over the points, so that a burst of load from
  // other processes spreads over all points instead of hitting one point's every rep.
  // Scenes too big to keep a prepared backend per point alive are timed point by point.
  const bool interleave = scene.triangleCount() <= kInterleaveMaxTriangles;
  struct Live {
    size_t point;
    std::unique_ptr<Renderer> renderer;
    Rendered r;
    std::vector<double> prep, rend;
  };
  std::vector<Live> live;
  std::map<std::string, size_t> measured;  // options key -> index of the measured point
  std::vector<size_t> dupOf(points.size(), SIZE_MAX);
  std::map<BackendKind, std::string> unavailable;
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
      (void)createBackend(p.opt.backend);
    } catch (const InputError& e) {
      p.skipped = true;
      p.skipReason = e.what();
      unavailable[p.opt.backend] = e.what();
      log(std::string("warning: skipping the ") + toString(p.opt.backend) + " points: " + e.what());
      continue;
    }
    Live l;
    l.point = i;
    try {
      if (interleave) {
        for (int k = 0; k < cfg.reps; ++k) {
          l.renderer = std::make_unique<Renderer>(scene, p.opt, createBackend(p.opt.backend));
          l.prep.push_back(l.renderer->baseStats().seconds.prepare);
        }
        for (const auto& d : l.renderer->baseStats().effects.dropped)
          l.r.dropped.push_back(std::string(effectName(d.first)) + ": " + d.second);
        RenderStats stats;
        l.renderer->renderFrame(scene.camera, l.r.fb, stats);  // warm-up
        l.r.threads = stats.threads;
      } else {
        l.r = renderReps(scene, p.opt, cfg.reps);
      }
    } catch (const InputError& e) {  // a backend refusing a setting: skip the point, keep sweeping
      p.skipped = true;
      p.skipReason = e.what();
      log("warning: skipping " + p.label + ": " + e.what());
      continue;
    }
    live.push_back(std::move(l));
  }
  if (interleave) {
    for (int k = 0; k < cfg.reps; ++k)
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
  // Pass 3: errors, maps, progress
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
  if (res.threads == 0) res.threads = truthOpt.threads > 0 ? truthOpt.threads : hardwareThreads();

  // ---- Pareto front over the measured points ---------------------------------------
  std::vector<std::pair<double, double>> te;
  std::vector<size_t> which;
  for (size_t i = 0; i < points.size(); ++i)
    if (!points[i].skipped) {
      te.push_back({points[i].totalSeconds, points[i].metrics.flipMean});
      which.push_back(i);
    }
  const std::vector<bool> front = paretoFront(te);
  for (size_t k = 0; k < which.size(); ++k) points[which[k]].pareto = front[k];
  res.points = std::move(points);
  res.loadStart = loadStart;
  res.loadEnd = loadAverage();

  writeOutputs(cfg, res, cpuName(), cfg.reps);
  log("wrote " + (cfg.out / "results.csv").string() + ", results.json, results.md");

  if (cfg.plot) {
    const fs::path script = findPlotScript();
    if (script.empty()) {
      log("warning: scripts/plot_sweep.py not found (set TEGEL_PLOT_SCRIPT); no plot.png");
    } else {
      const std::string python = fs::exists("/usr/bin/python3", ec) ? "/usr/bin/python3" : "python3";
      const std::string cmd = python + " " + shellQuote(script.string()) + " " +
                              shellQuote((cfg.out / "results.json").string()) + " " +
                              shellQuote((cfg.out / "plot.png").string());
      if (std::system(cmd.c_str()) != 0)
        log("warning: the plot failed (is python3-matplotlib installed? scripts/setup.sh installs it): " + cmd);
      else
        log("wrote " + (cfg.out / "plot.png").string());
    }
  }
  return res;
}

}  // namespace tegel

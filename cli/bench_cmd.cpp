// `tegel bench SCENE.json... [--backend raster|ray|reference|all|a,b] [--reps N] [--warmup N]
// [--json] [--scaling]` + the shared render flags. For every scene and backend: `warmup`
// untimed runs, then `reps` timed runs, each a full prepare (new Renderer: effect analysis,
// BVH build / static geometry) plus one frame. Reports per phase (prepare, render, total)
// the median, minimum and maximum seconds, and throughput from the median render time:
// Mrays/s (all rays traced: primary, shadow, reflect, refract), Mtriangles/s (triangles /
// render time: the rasterizer's input triangles, which include tessellated spheres, where
// the backend counts them, else the scene's triangles) and Mpixels/s (width x height /
// render time).
// `--scaling` repeats the measurement for 1, 2, ... threads up to hardwareThreads() (more
// than 16 cores: powers of two and the core count) and adds speed-up (render median at 1
// thread / at n) and parallel efficiency (speed-up / n). `--json`: one JSON object on
// stdout instead of the table. The scene's camera (frame 0 of an animation) is rendered.
#include "backends.h"
#include "commands.h"
#include "distributed.h"
#include "options.h"

#include <algorithm>
#include <chrono>
#include <ctime>
#include <cstdio>
#include <iostream>
#include <sstream>

namespace tegel {
namespace {

using Clock = std::chrono::steady_clock;
using nlohmann::json;

struct BenchArgs {
  std::vector<std::string> scenes;
  int reps = 5;
  int warmup = 1;
  bool json = false;
  bool scaling = false;
  CliRenderFlags flags;
};

struct Summary {
  double median = 0, min = 0, max = 0;
};

Summary summarize(std::vector<double> v) {
  Summary s;
  if (v.empty()) return s;
  s.median = median(v);
  s.min = *std::min_element(v.begin(), v.end());
  s.max = *std::max_element(v.begin(), v.end());
  return s;
}

json toJson(const Summary& s) { return {{"median", s.median}, {"min", s.min}, {"max", s.max}}; }

double processCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

struct Measurement {
  Summary prepare, render, total;
  Summary renderCpu;  // CPU seconds of all threads during the frame
  RenderStats last;  // stats of the last timed run (counters, tiles)
};

Measurement measure(const Scene& scene, const RenderOptions& opt, int warmup, int reps) {
  std::vector<double> prep, rend, tot, cpu;
  Measurement m;
  const Camera cam = scene.animation.frames > 0 ? scene.cameraAtFrame(0) : scene.camera;
  Framebuffer fb;
  for (int i = 0; i < warmup + reps; ++i) {
    const auto t0 = Clock::now();
    Renderer renderer(scene, opt, createBackend(opt));
    const auto t1 = Clock::now();
    RenderStats stats;
    const double c0 = processCpuSeconds();
    renderer.renderFrame(cam, fb, stats);
    const double c1 = processCpuSeconds();
    const auto t2 = Clock::now();
    if (i < warmup) continue;
    prep.push_back(std::chrono::duration<double>(t1 - t0).count());
    rend.push_back(stats.seconds.render);
    tot.push_back(std::chrono::duration<double>(t2 - t0).count());
    cpu.push_back(c1 - c0);
    m.last = std::move(stats);
  }
  m.prepare = summarize(prep);
  m.render = summarize(rend);
  m.total = summarize(tot);
  m.renderCpu = summarize(cpu);
  return m;
}

std::vector<int> scalingThreads() {
  const int hw = hardwareThreads();
  std::vector<int> t;
  if (hw <= 16) {
    for (int i = 1; i <= hw; ++i) t.push_back(i);
  } else {
    for (int i = 1; i < hw; i *= 2) t.push_back(i);
    t.push_back(hw);
  }
  return t;
}

std::vector<std::string> backendList(const std::optional<std::string>& given, bool& all) {
  all = false;
  if (!given) return {};
  if (*given == "all") {
    all = true;
    std::vector<std::string> names;
    for (const BackendEntry& e : backendRegistry()) names.push_back(e.name);
    return names;
  }
  std::vector<std::string> out;
  std::stringstream ss(*given);
  for (std::string b; std::getline(ss, b, ',');)
    if (!b.empty()) out.push_back(b);
  if (out.empty()) throw InputError("--backend: empty list");
  return out;
}

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

int runBench(const BenchArgs& a) {
  if (a.reps < 1 || a.reps > 100000) throw InputError("--reps: must be in 1..100000, got " + std::to_string(a.reps));
  if (a.warmup < 0 || a.warmup > 100000)
    throw InputError("--warmup: must be in 0..100000, got " + std::to_string(a.warmup));
  bool all = false;
  const std::vector<std::string> backends = backendList(a.flags.backend, all);
  for (const std::string& b : backends) parseBackend(b, "--backend");  // validate names first

  // load and resolve everything first: bad input fails before any timing
  struct Config {
    std::string file;
    const Scene* scene;
    RenderOptions opt;
  };
  std::vector<Scene> scenes;
  scenes.reserve(a.scenes.size());
  std::vector<Config> configs;
  // distributed: rank 0 loads and checks, the other ranks load from its bytes (distributed.h)
  dist::planEverywhere([&](bool) {
    for (const std::string& f : a.scenes) scenes.push_back(loadScene(f, a.flags.importOptions()));
  });
  for (size_t i = 0; i < scenes.size(); ++i) {
    if (backends.empty()) {
      configs.push_back({a.scenes[i], &scenes[i], a.flags.resolve(scenes[i])});
      continue;
    }
    for (const std::string& b : backends) {
      CliRenderFlags fl = a.flags;
      fl.backend = b;
      configs.push_back({a.scenes[i], &scenes[i], fl.resolve(scenes[i])});
    }
  }

  json out;
  out["command"] = "tegel bench";
  out["reps"] = a.reps;
  out["warmup"] = a.warmup;
  out["hardware_threads"] = hardwareThreads();
  out["results"] = json::array();
  out["skipped"] = json::array();
  if (dist::active()) out["ranks"] = dist::size();
  // one configuration (scene x backend): {"result": ...} or {"skipped": ...}; under mpirun the
  // configurations are dealt across the ranks and rank 0 reports them in order
  auto runConfig = [&](int index) -> std::string {
    const Config& c = configs[size_t(index)];
    try {
      (void)createBackend(c.opt);
    } catch (const InputError& e) {
      if (!all) throw;
      std::cerr << "tegel bench: skipping backend " << c.opt.backend << ": " << e.what() << "\n";
      return json{{"skipped", {{"scene", c.file}, {"backend", c.opt.backend}, {"reason", e.what()}}}}.dump();
    }
    if (!a.json && dist::rank() == 0) std::cerr << "tegel bench: " << c.file << " " << c.opt.backend << " ...\n";
    const Measurement m = measure(*c.scene, c.opt, a.warmup, a.reps);
    const RenderStats& s = m.last;
    const double rt = m.render.median;
    const double pixels = double(c.opt.width) * c.opt.height;
    json r;
    r["scene"] = c.file;
    r["backend"] = s.backend;
    r["shading"] = s.shading;
    r["threads"] = s.threads;
    r["tile"] = s.tile;
    r["width"] = s.width;
    r["height"] = s.height;
    r["spp"] = s.spp;
    r["max_depth"] = s.maxDepth;
    r["triangles"] = s.triangles;
    // triangles after tessellation where the backend counts them (its counter group's
    // triangles_in), else the scene's
    const CounterGroup* group = findBackend(c.opt.backend)->counters;
    uint64_t trianglesIn = 0;
    if (group && group->has("triangles_in"))
      trianglesIn = group->value(s.counters, "triangles_in");
    r["triangles_in"] = trianglesIn;
    const double tris = trianglesIn > 0 ? double(trianglesIn) : double(s.triangles);
    r["spheres"] = s.spheres;
    r["rays"] = s.counters.rays();
    r["samples_shaded"] = s.counters.samplesShaded;
    r["seconds"] = {{"prepare", toJson(m.prepare)}, {"render", toJson(m.render)}, {"total", toJson(m.total)}};
    // CPU time of all threads during the frame: threads x render when nothing else runs;
    // less than that where workers waited (imbalance) or were preempted (a loaded machine)
    r["cpu_seconds"] = {{"render", toJson(m.renderCpu)}};
    r["throughput"] = {{"mrays_per_s", rt > 0 ? s.counters.rays() / rt * 1e-6 : 0.0},
                       {"mtriangles_per_s", rt > 0 ? tris / rt * 1e-6 : 0.0},
                       {"mpixels_per_s", rt > 0 ? pixels / rt * 1e-6 : 0.0}};
    const json tiles = s.toJson()["tiles"];
    r["tiles"] = tiles;
    if (a.scaling) {
      json sc = json::array();
      double base = 0, baseTotal = 0;
      for (int n : scalingThreads()) {
        RenderOptions o = c.opt;
        o.threads = n;
        if (!a.json && dist::rank() == 0) std::cerr << "tegel bench:   scaling, " << n << " thread(s)\n";
        const Measurement mn = measure(*c.scene, o, a.warmup, a.reps);
        if (n == 1) {
          base = mn.render.median;
          baseTotal = mn.total.median;
        }
        const double speedup = mn.render.median > 0 ? base / mn.render.median : 0.0;
        sc.push_back({{"threads", n},
                      {"render_median", mn.render.median},
                      {"prepare_median", mn.prepare.median},
                      {"total_median", mn.total.median},
                      {"speedup", speedup},
                      {"total_speedup", mn.total.median > 0 ? baseTotal / mn.total.median : 0.0},
                      {"efficiency", speedup / n},
                      {"load_imbalance", mn.last.toJson()["tiles"]["load_imbalance"]}});
      }
      r["scaling"] = sc;
    }
    if (dist::active()) r["rank"] = dist::rank();
    return json{{"result", r}}.dump();
  };
  for (const std::string& one : dist::dealItems(int(configs.size()), runConfig)) {
    json j = json::parse(one);
    if (j.contains("skipped")) out["skipped"].push_back(j["skipped"]);
    else out["results"].push_back(j["result"]);
  }
  if (dist::rank() != 0) return 0;

  if (a.json) {
    std::cout << out.dump(2) << "\n";
    return 0;
  }
  for (const json& r : out["results"]) {
    std::cout << r["scene"].get<std::string>() << "  backend " << r["backend"].get<std::string>() << ", "
              << r["shading"].get<std::string>() << ", " << r["width"] << "x" << r["height"] << ", "
              << r["threads"] << " threads, " << r["triangles"] << " triangles, " << a.reps << " reps after "
              << a.warmup << " warm-up\n";
    std::cout << "  phase        median [s]     min [s]     max [s]\n";
    for (const char* ph : {"prepare", "render", "total"}) {
      const json& p = r["seconds"][ph];
      char line[128];
      std::snprintf(line, sizeof line, "  %-10s  %10.6f  %10.6f  %10.6f\n", ph, p["median"].get<double>(),
                    p["min"].get<double>(), p["max"].get<double>());
      std::cout << line;
    }
    {
      const json& p = r["cpu_seconds"]["render"];
      char line[128];
      std::snprintf(line, sizeof line, "  %-10s  %10.6f  %10.6f  %10.6f  (CPU time, all threads)\n", "render cpu",
                    p["median"].get<double>(), p["min"].get<double>(), p["max"].get<double>());
      std::cout << line;
    }
    const json& t = r["throughput"];
    std::cout << "  throughput " << fmt("%.3g", t["mrays_per_s"].get<double>()) << " Mrays/s, "
              << fmt("%.3g", t["mtriangles_per_s"].get<double>()) << " Mtriangles/s, "
              << fmt("%.3g", t["mpixels_per_s"].get<double>()) << " Mpixels/s  (" << r["rays"] << " rays, "
              << (r["triangles_in"].get<uint64_t>() > 0 ? r["triangles_in"] : r["triangles"]) << " triangles)\n";
    if (r.contains("scaling")) {
      std::cout << "  threads  render [s]  speed-up  efficiency\n";
      for (const json& s : r["scaling"]) {
        char line[128];
        std::snprintf(line, sizeof line, "  %7d  %10.6f  %8.2f  %9.0f%%\n", s["threads"].get<int>(),
                      s["render_median"].get<double>(), s["speedup"].get<double>(),
                      100.0 * s["efficiency"].get<double>());
        std::cout << line;
      }
    }
  }
  for (const json& s : out["skipped"])
    std::cout << "skipped: " << s["scene"].get<std::string>() << " " << s["backend"].get<std::string>() << ": "
              << s["reason"].get<std::string>() << "\n";
  return 0;
}

}  // namespace

void registerBenchCommand(CLI::App& app, int& exitCode) {
  auto args = std::make_shared<BenchArgs>();
  auto* cmd = app.add_subcommand("bench", "time prepare and render of scenes (median/min/max, throughput, scaling)");
  cmd->add_option("scene", args->scenes, "scene file(s)")->required()->check(nonEmpty());
  cmd->add_option("--reps", args->reps, "timed repetitions (default 5)");
  cmd->add_option("--warmup", args->warmup, "untimed warm-up runs first (default 1)");
  cmd->add_flag("--json", args->json, "print one JSON object on stdout instead of the table");
  cmd->add_flag("--scaling", args->scaling,
                "repeat for 1, 2, ... threads up to all cores: speed-up and parallel efficiency");
  args->flags.add(*cmd);
  // --backend takes a comma list or `all` here (unavailable backends are skipped with `all`)
  if (auto* o = cmd->get_option_no_throw("--backend"))
    o->description(backendNames(" | ") + ", a comma list, or all (default: the scene's)");
  cmd->callback([args, &exitCode] { exitCode = dist::runRanked("bench", [&] { return runBench(*args); }); });
}

}  // namespace tegel

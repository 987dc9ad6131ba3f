// Macro benchmarks: whole frames of the bundled scenes (scenes/*.json) per backend, shading
// model and thread count, in ms/frame (real time) with rate counters Mpixels, Mrays and
// Mtriangles (printed as "Mpixels=12.3/s": millions per second of real time).
// Names: scene/backend/shading/threads:N, e.g. cornell/ray/phong/threads:2.
// Scene load and backend prepare (BVH build, static geometry) happen before the timed loop
// and are cached across the runs Google Benchmark makes of one benchmark; only
// Renderer::renderFrame (camera setup, binning, tiles) is timed. Unavailable backends are
// skipped with a note on stderr. The Time column is real time; the CPU column is the CPU
// time of the whole process (every worker), so Time * threads > CPU shows waiting or, on a
// loaded machine, preemption.
//
// Own flags (before or after the --benchmark_* ones):
//   --tegel_scenes=quick,cornell   scene stems in scenes/ or paths (default: every bundled scene)
//   --tegel_backends=raster,ray    (default raster,ray; add reference for the scalar oracle)
//   --tegel_shadings=flat,gouraud,phong   (default all three)
//   --tegel_threads=1,2            (default 1 and all cores)
//   --tegel_size=WxH               override every scene's image size
//   --tegel_dump=DIR               write each benchmark's last frame as DIR/<name>.png
// Output: --benchmark_format=json or --benchmark_out=FILE --benchmark_out_format=json, for
// compare.py (docs/benchmarking.md).
#include "cli/backends.h"
#include "core/image_io.h"
#include "core/render.h"

#include <benchmark/benchmark.h>
#include <hwy/targets.h>

#include <algorithm>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>
#include <sstream>

namespace tegel {
namespace {

namespace fs = std::filesystem;

struct Config {
  fs::path scene;
  std::string stem;
  std::string backend;
  ShadingModel shading;
  int threads = 1;
  int width = 0, height = 0;  // 0: the scene's
  std::string name;
};

std::vector<std::string> splitList(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  for (std::string x; std::getline(ss, x, ',');)
    if (!x.empty()) out.push_back(x);
  return out;
}

Scene& sceneFor(const fs::path& p) {
  static std::map<std::string, std::unique_ptr<Scene>> cache;
  auto& s = cache[p.string()];
  if (!s) s = std::make_unique<Scene>(loadScene(p));
  return *s;
}

struct Prepared {
  std::string key;
  std::unique_ptr<Renderer> renderer;
  double prepareSeconds = 0;
};

// One prepared Renderer at a time (big scenes hold BVHs of a million triangles).
Prepared& rendererFor(const Config& c) {
  static Prepared p;
  if (p.key == c.name && p.renderer) return p;
  p.renderer.reset();
  Scene& scene = sceneFor(c.scene);
  RenderOptions opt = optionsFromScene(scene);
  opt.backend = c.backend;
  opt.shading = c.shading;
  opt.shadingForced = true;
  opt.threads = c.threads;
  if (c.width > 0) {
    opt.width = c.width;
    opt.height = c.height;
  }
  validateOptions(opt, c.name);
  p.renderer = std::make_unique<Renderer>(scene, opt, createBackend(opt));
  p.prepareSeconds = p.renderer->baseStats().seconds.prepare;
  p.key = c.name;
  return p;
}

std::string dumpDir;

void benchFrame(benchmark::State& state, const Config& c) {
  Prepared* prepared = nullptr;
  try {
    prepared = &rendererFor(c);  // load + prepare: outside the timed loop
  } catch (const std::exception& e) {
    state.SkipWithError(e.what());
    return;
  }
  Renderer& r = *prepared->renderer;
  const Scene& scene = sceneFor(c.scene);
  const Camera cam = scene.animation.frames > 0 ? scene.cameraAtFrame(0) : scene.camera;
  Framebuffer fb;
  RenderStats stats;
  for (auto _ : state) {
    r.renderFrame(cam, fb, stats);
    benchmark::DoNotOptimize(fb.rgb.data());
    benchmark::ClobberMemory();
  }
  using benchmark::Counter;
  const RenderOptions& o = r.options();
  state.counters["Mpixels"] = Counter(double(o.width) * o.height * 1e-6, Counter::kIsIterationInvariantRate);
  state.counters["Mrays"] = Counter(double(stats.counters.rays()) * 1e-6, Counter::kIsIterationInvariantRate);
  // the rasterizer's input triangles (tessellated spheres included) where counted, else the scene's
  const CounterGroup* group = stats.counterGroup;
  const uint64_t in = group && group->has("triangles_in") ? group->value(stats.counters, "triangles_in") : 0;
  const double tris = in > 0 ? double(in) : double(stats.triangles);
  state.counters["Mtriangles"] = Counter(tris * 1e-6, Counter::kIsIterationInvariantRate);
  state.counters["triangles"] = double(stats.triangles);
  state.counters["prepare_ms"] = prepared->prepareSeconds * 1e3;
  state.SetLabel(std::to_string(o.width) + "x" + std::to_string(o.height));
  if (!dumpDir.empty()) {
    std::string file = c.name;
    std::replace(file.begin(), file.end(), '/', '_');
    std::replace(file.begin(), file.end(), ':', '-');
    writeImage(fs::path(dumpDir) / (file + ".png"), fb);
  }
}

bool backendAvailable(const std::string& k, std::string& why) {
  try {
    (void)createBackend(k);
    return true;
  } catch (const std::exception& e) {
    why = e.what();
    return false;
  }
}

}  // namespace
}  // namespace tegel

int main(int argc, char** argv) {
  using namespace tegel;
  std::string scenesArg, backendsArg = "raster,ray", shadingsArg = "flat,gouraud,phong", threadsArg, sizeArg;
  // strip our own flags, leave the rest to Google Benchmark
  std::vector<char*> rest;
  for (int i = 0; i < argc; ++i) {
    const std::string a = argv[i];
    auto take = [&](const char* flag, std::string& into) {
      const std::string f = std::string(flag) + "=";
      if (a.rfind(f, 0) != 0) return false;
      into = a.substr(f.size());
      return true;
    };
    if (take("--tegel_scenes", scenesArg) || take("--tegel_backends", backendsArg) ||
        take("--tegel_shadings", shadingsArg) || take("--tegel_threads", threadsArg) ||
        take("--tegel_size", sizeArg) || take("--tegel_dump", dumpDir))
      continue;
    rest.push_back(argv[i]);
  }
  int n = int(rest.size());
  benchmark::Initialize(&n, rest.data());
  if (benchmark::ReportUnrecognizedArguments(n, rest.data())) return 1;

  try {
    const fs::path sceneDir = fs::path(TEGEL_SOURCE_DIR) / "scenes";
    std::vector<fs::path> scenes;
    if (scenesArg.empty()) {
      for (const auto& e : fs::directory_iterator(sceneDir))
        if (e.path().extension() == ".json") scenes.push_back(e.path());
      std::sort(scenes.begin(), scenes.end());
    } else {
      for (const std::string& s : splitList(scenesArg)) {
        scenes.push_back(fs::exists(s) ? fs::path(s) : sceneDir / (s + ".json"));
        if (!fs::exists(scenes.back())) {
          std::cerr << "bench_frames: --tegel_scenes: no scene '" << s << "' (neither a file nor " << scenes.back().string() << ")\n";
          return 2;
        }
      }
    }
    std::vector<int> threads;
    if (threadsArg.empty()) threads = {1, hardwareThreads()};
    else
      for (const std::string& t : splitList(threadsArg)) {
        char* end = nullptr;
        const long n = std::strtol(t.c_str(), &end, 10);
        if (t.empty() || *end != '\0' || n < 1 || n > 1024) {
          std::cerr << "bench_frames: --tegel_threads expects a list of integers in [1, 1024], got '" << t << "'\n";
          return 2;
        }
        threads.push_back(int(n));
      }
    std::sort(threads.begin(), threads.end());
    threads.erase(std::unique(threads.begin(), threads.end()), threads.end());
    int width = 0, height = 0;
    char tail = 0;
    if (!sizeArg.empty() && (std::sscanf(sizeArg.c_str(), "%dx%d%c", &width, &height, &tail) != 2 || width < 1 ||
                             height < 1 || width > 16384 || height > 16384)) {
      std::cerr << "bench_frames: --tegel_size expects WxH with 1 <= W, H <= 16384, got " << sizeArg << "\n";
      return 2;
    }

    std::string targets;
    for (int64_t t : hwy::SupportedAndGeneratedTargets()) targets += std::string(targets.empty() ? "" : ",") + hwy::TargetName(t);
    benchmark::AddCustomContext("tegel_hardware_threads", std::to_string(hardwareThreads()));
    benchmark::AddCustomContext("tegel_compiler", __VERSION__);
#ifdef NDEBUG
    benchmark::AddCustomContext("tegel_build", "release (NDEBUG)");
#else
    benchmark::AddCustomContext("tegel_build", "debug (asserts on)");
#endif
    benchmark::AddCustomContext("tegel_highway_targets", targets);
    if (width > 0) benchmark::AddCustomContext("tegel_size", sizeArg);

    for (const std::string& b : splitList(backendsArg)) {
      const std::string kind = parseBackend(b, "--tegel_backends");
      std::string why;
      if (!backendAvailable(kind, why)) {
        std::cerr << "bench_frames: skipping backend " << b << ": " << why << "\n";
        continue;
      }
      for (const fs::path& scene : scenes)
        for (const std::string& sh : splitList(shadingsArg))
          for (int t : threads) {
            Config c;
            c.scene = scene;
            c.stem = scene.stem().string();
            c.backend = kind;
            c.shading = parseShading(sh, "--tegel_shadings");
            c.threads = t;
            c.width = width;
            c.height = height;
            c.name = c.stem + "/" + b + "/" + sh + "/threads:" + std::to_string(t);
            benchmark::RegisterBenchmark(c.name.c_str(), [c](benchmark::State& s) { benchFrame(s, c); })
                ->Unit(benchmark::kMillisecond)
                ->MeasureProcessCPUTime()  // the CPU column: all worker threads, not just main
                ->UseRealTime();
          }
    }
  } catch (const std::exception& e) {
    std::cerr << "bench_frames: " << e.what() << "\n";
    return 2;
  }
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}

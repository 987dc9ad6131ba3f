// Google Benchmark of the raster backend at 1920x1080 with 2 threads: terrain.json (1M
// triangles), the bunny (69k) and a 1.3M-triangle icosphere (subdivision 8, the mesh of the
// llvmpipe comparison in bench/peers/), for each shading model and depth-only.
// Scene load and backend prepare happen once per benchmark (outside the timed loop); only
// frames are timed. Counters: ms/frame and Mtriangles/s (scene triangles per second).
// scene/raster_front/...: the front end alone (beginFrame: vertex stage and binning).
// Names: scene/raster/shading/threads. TEGEL_BENCH_DUMP=dir writes one PNG per benchmark.
#include "bench/icosphere_scene.h"
#include "core/image_io.h"
#include "core/render.h"
#include "core/shading.h"
#include "raster/raster_backend.h"

#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <memory>

namespace tegel {
namespace {

using bench::kIcosphereScene;  // the mesh of the llvmpipe comparison (bench/icosphere_scene.h)

const Scene& sceneNamed(const std::string& name) {
  static std::map<std::string, std::unique_ptr<Scene>> cache;
  auto& s = cache[name];
  if (!s) {
    if (name == "icosphere8")
      s = std::make_unique<Scene>(loadSceneFromString(kIcosphereScene, "icosphere8.json"));
    else
      s = std::make_unique<Scene>(loadScene(std::string(TEGEL_SOURCE_DIR "/scenes/") + name + ".json"));
  }
  return *s;
}

// The options of every raster benchmark: 1920x1080, spp 1, state.range(0) threads, the
// shading model of `mode` forced (0 flat, 1 gouraud, 2 phong, 3 depth-only).
RenderOptions benchOptions(const benchmark::State& state, const Scene& sc, int mode) {
  RenderOptions opt = optionsFromScene(sc);
  opt.backend = "raster";
  opt.width = 1920;
  opt.height = 1080;
  opt.threads = int(state.range(0));
  opt.spp = 1;
  opt.shading = mode == 0 ? ShadingModel::Flat : mode == 1 ? ShadingModel::Gouraud : ShadingModel::Phong;
  opt.shadingForced = true;
  return opt;
}

// mode: 0 flat, 1 gouraud, 2 phong, 3 depth-only
void benchRaster(benchmark::State& state, const std::string& scene, int mode) {
  const Scene& sc = sceneNamed(scene);
  const RenderOptions opt = benchOptions(state, sc, mode);
  RasterConfig cfg;
  cfg.depthOnly = mode == 3;
  Renderer renderer(sc, opt, createRasterBackend(cfg));
  Framebuffer fb;
  RenderStats stats;
  renderer.renderFrame(sc.camera, fb, stats);  // warm-up (allocations, first-touch)
  for (auto _ : state) {
    renderer.renderFrame(sc.camera, fb, stats);
    benchmark::DoNotOptimize(fb.rgb.data());
  }
  const double tris = double(sc.triangleCount());
  state.counters["ms_per_frame"] = benchmark::Counter(double(state.iterations()) * 1e-3,
                                                      benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  state.counters["Mtriangles_per_s"] =
      benchmark::Counter(tris * 1e-6, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["pixels_shaded"] = double(stats.counters.backend[kPixelsShaded]);
  state.counters["tris_binned"] = stats.extra["raster"].value("bin_entries", 0.0);
  // phase split of the last frame: vertex stage, binning (both in beginFrame), tiles
  state.counters["vertex_ms"] = 1e3 * stats.extra["raster"].value("vertex_seconds", 0.0);
  state.counters["bin_ms"] = 1e3 * stats.extra["raster"].value("binning_seconds", 0.0);
  double busy = 0;
  for (const TileRecord& t : stats.tiles) busy += t.seconds;
  state.counters["tiles_ms_per_thread"] = 1e3 * busy / opt.threads;
  state.SetLabel(currentSimdTarget());
  if (const char* dir = std::getenv("TEGEL_BENCH_DUMP")) {
    const char* names[] = {"flat", "gouraud", "phong", "depth"};
    std::filesystem::create_directories(dir);
    writeImage(std::filesystem::path(dir) / (scene + "_raster_" + names[mode] + ".png"), fb);
  }
}

// The front end alone (vertex stage, Gouraud vertex shading, culling, clipping, binning:
// Backend::beginFrame), timed without the tiles, so A/B runs of front-end changes are not
// drowned in tile-stage noise. mode as above (3: depth-only, no vertex shading).
void benchFrontEnd(benchmark::State& state, const std::string& scene, int mode) {
  const Scene& sc = sceneNamed(scene);
  const RenderOptions opt = benchOptions(state, sc, mode);
  RasterConfig cfg;
  cfg.depthOnly = mode == 3;
  auto backend = createRasterBackend(cfg);
  Scheduler sched(opt.threads);
  RenderStats stats;
  EffectSet effects = analyzeEffects(sc, opt.maxDepth, opt.spp);
  backend->prepare(sc, opt, effects, stats);
  const CameraFrame cam = CameraFrame::make(sc.camera, opt.width, opt.height);
  backend->beginFrame(cam, sched, stats);  // warm-up (allocations, first-touch)
  for (auto _ : state) {
    RenderStats frame;
    backend->beginFrame(cam, sched, frame);
    benchmark::DoNotOptimize(frame.counters.backend[kTrianglesIn]);
    stats = frame;
  }
  state.counters["ms_per_frame"] = benchmark::Counter(double(state.iterations()) * 1e-3,
                                                      benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  state.counters["tris_binned"] = stats.extra["raster"].value("bin_entries", 0.0);
  state.counters["vertex_ms"] = 1e3 * stats.extra["raster"].value("vertex_seconds", 0.0);
  state.counters["bin_ms"] = 1e3 * stats.extra["raster"].value("binning_seconds", 0.0);
  state.SetLabel(currentSimdTarget());
}

// TEGEL_BENCH_ITERS=n fixes the iteration count (for instruction counts with perf stat);
// TEGEL_BENCH_SIMD=target (AVX2, SSE4, ...) runs the kernels of that SIMD target.
void registerAll() {
  const char* modes[] = {"flat", "gouraud", "phong", "depth"};
  const char* iters = std::getenv("TEGEL_BENCH_ITERS");
  if (const char* simd = std::getenv("TEGEL_BENCH_SIMD"); simd && !forceSimdTarget(simd)) {
    std::fprintf(stderr, "TEGEL_BENCH_SIMD: unknown or unsupported target %s\n", simd);
    std::exit(2);
  }
  for (const char* scene : {"icosphere8", "terrain", "bunny"})
    for (int m = 0; m < 4; ++m) {
      auto* b = benchmark::RegisterBenchmark((std::string(scene) + "/raster/" + modes[m]).c_str(),
                                             [scene = std::string(scene), m](benchmark::State& st) { benchRaster(st, scene, m); })
                    ->Arg(1)
                    ->Arg(2)
                    ->ArgName("threads")
                    ->UseRealTime()
                    ->Unit(benchmark::kMillisecond);
      if (iters) b->Iterations(std::max(1, std::atoi(iters)));
      auto* f = benchmark::RegisterBenchmark((std::string(scene) + "/raster_front/" + modes[m]).c_str(),
                                             [scene = std::string(scene), m](benchmark::State& st) { benchFrontEnd(st, scene, m); })
                    ->Arg(1)
                    ->Arg(2)
                    ->ArgName("threads")
                    ->UseRealTime()
                    ->Unit(benchmark::kMillisecond);
      if (iters) f->Iterations(std::max(1, std::atoi(iters)));
    }
}

const int registered = (registerAll(), 0);

}  // namespace
}  // namespace tegel

BENCHMARK_MAIN();

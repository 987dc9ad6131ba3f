// Ray backend benchmarks (Google Benchmark, real time): BVH build (Mtriangles/s), primary
// and shadow ray throughput at 1920x1080 with packets of 16 and with single rays (Mrays/s),
// on terrain.json (1M triangles) and bunny.json (the Stanford bunny, 69k triangles), and
// a full frame with the effect-specialised kernel against `--effects all`.
// Names: scene/what/threads. Workloads (scene load, BVH, rays) are built once, outside the
// timed loops. Thread count 2 (this machine's core count; the Embree comparison in
// bench/embree uses the same).
#include "core/render.h"
#include "core/shading.h"
#include "raytrace/ray_backend.h"
#include "raytrace/ray_workload.h"

#include <benchmark/benchmark.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <filesystem>
#include <map>
#include <memory>

namespace tegel {
namespace {

constexpr int kThreads = 2;
constexpr int kWidth = 1920, kHeight = 1080;

const Scene& scene(const std::string& name) {
  static std::map<std::string, std::unique_ptr<Scene>> cache;
  auto& s = cache[name];
  if (!s)
    s = std::make_unique<Scene>(
        loadScene(std::filesystem::path(TEGEL_SOURCE_DIR) / "scenes" / (name + ".json")));
  return *s;
}

const RayWorkload& workload(const std::string& name) {
  static std::map<std::string, std::unique_ptr<RayWorkload>> cache;
  auto& w = cache[name];
  if (!w) w = std::make_unique<RayWorkload>(RayWorkload::make(scene(name), kWidth, kHeight, 16, kThreads));
  return *w;
}

tbb::task_arena& arena() {
  static tbb::task_arena a(kThreads);
  return a;
}

void BM_BvhBuild(benchmark::State& state, const std::string& name) {
  const RayWorkload& w = workload(name);
  for (auto _ : state) {
    Bvh8 bvh;
    bvh.build(w.input, 16, kThreads);
    benchmark::DoNotOptimize(bvh.nodes().data());
  }
  const double prims = double(w.input.triangles() + w.input.spheres());
  state.counters["Mtris/s"] = benchmark::Counter(prims * 1e-6, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["triangles"] = prims;
}

void tracePackets(benchmark::State& state, const std::string& name, bool shadow) {
  const RayWorkload& w = workload(name);
  const auto& packets = shadow ? w.shadow : w.primary;
  const auto& active = shadow ? w.shadowActive : w.primaryActive;
  for (auto _ : state) {
    arena().execute([&] {
      tbb::parallel_for(tbb::blocked_range<size_t>(0, packets.size(), 256), [&](const tbb::blocked_range<size_t>& r) {
        TraversalCounters tc;
        HitPacket hp;
        for (size_t i = r.begin(); i != r.end(); ++i) {
          if (shadow) benchmark::DoNotOptimize(occludedPacket(w.bvh, packets[i], active[i], tc));
          else intersectPacket(w.bvh, packets[i], active[i], hp, tc);
        }
        benchmark::DoNotOptimize(hp);
      });
    });
  }
  const double rays = double(shadow ? w.shadowRays : w.primaryRays);
  state.counters["Mrays/s"] = benchmark::Counter(rays * 1e-6, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["rays"] = rays;
}

void traceSingle(benchmark::State& state, const std::string& name, bool shadow) {
  const RayWorkload& w = workload(name);
  static std::map<std::string, std::vector<Ray1>> cache;
  auto& rays = cache[name + (shadow ? "/s" : "/p")];
  if (rays.empty())
    rays = shadow ? RayWorkload::flatten(w.shadow, w.shadowActive) : RayWorkload::flatten(w.primary, w.primaryActive);
  for (auto _ : state) arena().execute([&] { RayWorkload::traceSingle(w.bvh, rays, shadow); });
  state.counters["Mrays/s"] = benchmark::Counter(double(rays.size()) * 1e-6, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["rays"] = double(rays.size());
}

// A whole frame through the backend (shading included), effect-specialised kernel vs the
// general one (`--effects all`).
void BM_Frame(benchmark::State& state, const std::string& name, bool effectsAll) {
  const Scene& s = scene(name);
  RenderOptions o = optionsFromScene(s);
  o.width = kWidth;
  o.height = kHeight;
  o.threads = kThreads;
  o.effectsAll = effectsAll;
  Renderer r(s, o, createRayBackend());
  Framebuffer fb;
  RenderStats st;
  for (auto _ : state) r.renderFrame(s.camera, fb, st);
  state.counters["Mrays/s"] =
      benchmark::Counter(double(st.counters.rays()) * 1e-6, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["rays"] = double(st.counters.rays());
  state.SetLabel(st.extra["ray"]["kernel"].get<std::string>());
}

void registerAll() {
  for (const std::string name : {"terrain", "bunny"}) {
    const std::string t = "/threads:" + std::to_string(kThreads);
    benchmark::RegisterBenchmark((name + "/bvh_build" + t).c_str(), BM_BvhBuild, name)
        ->UseRealTime()->Unit(benchmark::kMillisecond)->MinTime(1.0);
    benchmark::RegisterBenchmark((name + "/primary_packet16" + t).c_str(), tracePackets, name, false)
        ->UseRealTime()->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark((name + "/primary_single" + t).c_str(), traceSingle, name, false)
        ->UseRealTime()->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark((name + "/shadow_packet16" + t).c_str(), tracePackets, name, true)
        ->UseRealTime()->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark((name + "/shadow_single" + t).c_str(), traceSingle, name, true)
        ->UseRealTime()->Unit(benchmark::kMillisecond);
  }
  for (const std::string name : {"bunny", "whitted"}) {
    benchmark::RegisterBenchmark((name + "/frame_effects_auto/threads:2").c_str(), BM_Frame, name, false)
        ->UseRealTime()->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark((name + "/frame_effects_all/threads:2").c_str(), BM_Frame, name, true)
        ->UseRealTime()->Unit(benchmark::kMillisecond);
  }
}

}  // namespace
}  // namespace tegel

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  tegel::registerAll();
  benchmark::AddCustomContext("simd_target", tegel::currentSimdTarget());
  benchmark::AddCustomContext("threads", std::to_string(tegel::kThreads));
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}

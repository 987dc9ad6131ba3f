// Micro-benchmarks of the SIMD lighting kernel (core/shading_simd.cpp): shadeBatch on a
// 1024-sample batch (one 32x32 tile), single thread, for every Highway target this CPU
// runs (forced one at a time), exact and fast arithmetic, Blinn and Phong, 1 and 4 lights.
// Names: shade/<target>/<math>/<model>/lights:<n>[/effects:<set>].
// Counters: Gsamples/s; flops/sample (hand count below); GFLOP/s; peak% = the fraction of an
// estimated single-core FMA peak (lanes * 2 FMA units * 2 flops * clock, clock read from
// /proc/cpuinfo "cpu MHz": an estimate, turbo and throttling ignored; on CPUs that split a
// 512-bit operation into two 256-bit halves, such as AMD Zen 4, the real AVX3 peak is half).
//
// Rates use CPU time, not real time: a single-threaded kernel on a shared machine is
// measured best by the CPU time it got (STYLE.md's UseRealTime is for threaded frames).
// Run: build-*/bench/bench_kernels [--benchmark_filter=AVX3]   (about 10 s)
#include "core/effects.h"
#include "core/shading.h"

#include <benchmark/benchmark.h>

#include <cmath>
#include <ctime>
#include <cstdio>
#include <fstream>
#include <random>
#include <string>

namespace tegel {
namespace {

constexpr size_t kBatch = 1024;

// Floating-point operations per sample, counted by hand from the kernel source.
// Convention: FMA = 2; add, sub, mul, min, max, floor = 1; div, sqrt, rsqrt = 1 (although
// they cost far more than an FMA); compares, selects, bit and integer ops, conversions = 0.
//   invSqrt:          Div+Sqrt = 2;  rsqrt + Newton (4 mul/FMA flops) + mul = 6: fast mode
//                     on every target but the one-lane ones, exact mode on AVX3 (16 lanes)
//   normalise vector: dot (mul + 2 FMA = 5) + invSqrt + 3 mul = 10 exact / 14 fast
//   per sample:       normalise e and n (2x), n.e (5), output 3 mul (+ 3 FMA = 6 with ks)
//   per light:        point: 3 sub + normalise; directional: 0
//                     n.l 5, Lambert accumulate 3 FMA = 6
//                     Blinn: e+l 3, invSqrt, 3 NegMulAdd 6, |.|^2 5, *0.5 1, min 1 = 16 + invSqrt
//                     Phong: 2 n.l 1, 3 MulSub 6, 3 sub 3, |.|^2 5, *0.5 1, min 1 = 17
//                     pow exact: 1 - d 1, Fast2Sum rest 2, max 1, rest * 2^-k 1, r 2 FMA 4,
//                       Q degree 4 (4 FMA) 8, k + log2 c_i 1, + r Q (FMA) 2, mul p 1, max 1,
//                       round 1, frac 1, R degree 6 (6 FMA) 12, scale mul 1 = 37
//                     pow fast: 1 - d 1, 1 - m 1, Q degree 5 (5 FMA) 10, NegMulAdd 2, mul p 1,
//                       max 1, floor 1, frac 1, R degree 4 (4 FMA) 8, scale mul 1 = 27
//                     specular accumulate 3 FMA = 6
// (the checker and shadow-mask work of the effects:all variant is not counted: it is
// gathers, selects and integer ops, plus 2 FMA and 2 floor per sample)
double flopsPerSample(SpecularModel model, MathMode math, int pointLights, int dirLights,
                      bool specular, int lanes) {
  const bool fast = math == MathMode::Fast;
  const double invSqrt = (fast && lanes > 1) || lanes == 16 ? 6 : 2;
  const double normalise = 5 + invSqrt + 3;
  double f = 2 * normalise + 5 + 3 + (specular ? 6 : 0);
  double perLight = 5 + 6;
  if (specular) {
    perLight += model == SpecularModel::Blinn ? 16 + invSqrt : 17;
    perLight += (fast ? 27 : 37) + 6;
  }
  f += (pointLights + dirLights) * perLight + pointLights * (3 + normalise);
  return f;
}

double cpuMHz() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("cpu MHz", 0) == 0) {
      const size_t colon = line.find(':');
      if (colon != std::string::npos) return std::stod(line.substr(colon + 1));
    }
  return 0;
}

// CPU time of this thread (the benchmark's own CPU-time clock is not readable from here).
double threadCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

struct BenchData {
  Scene scene;
  SampleBuffer buf;
};

// coherent: materials in runs of 256 samples (as in a tile of one object), else random per sample
BenchData makeData(int lights, bool coherent) {
  BenchData d;
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> u(0, 1);
  std::normal_distribution<double> g;
  for (int i = 0; i < 8; ++i) {
    Material m;
    m.name = "m" + std::to_string(i);
    m.diffuse = Vec3(u(rng), u(rng), u(rng));
    m.specular = Vec3(0.5);
    m.shininess = std::exp(u(rng) * std::log(1000.0));
    d.scene.materials.push_back(m);
  }
  for (int i = 0; i < lights; ++i) {
    Light l;
    l.type = i % 2 == 0 ? Light::Type::Point : Light::Type::Directional;
    l.position = Vec3(g(rng), g(rng) + 5, g(rng)) * 3.0;
    l.direction = glm::normalize(Vec3(g(rng), -1 - u(rng), g(rng)));
    l.color = Vec3(0.8, 0.7, 0.6);
    d.scene.lights.push_back(l);
  }
  d.buf.reserve(kBatch);
  d.buf.count = kBatch;
  for (size_t i = 0; i < kBatch; ++i) {
    d.buf.px[i] = float(g(rng)), d.buf.py[i] = float(g(rng)), d.buf.pz[i] = float(g(rng) - 5);
    d.buf.nx[i] = float(g(rng)), d.buf.ny[i] = float(g(rng)), d.buf.nz[i] = float(g(rng));
    d.buf.ex[i] = -d.buf.px[i], d.buf.ey[i] = -d.buf.py[i], d.buf.ez[i] = -d.buf.pz[i];
    d.buf.material[i] = coherent ? uint32_t(i / 256 % 8) : uint32_t(rng() % 8);
    d.buf.lightMask[i] = ~0u;
  }
  return d;
}

void bmShade(benchmark::State& state, std::string target, MathMode math, SpecularModel model,
             int lights, uint32_t effects, bool coherent) {
  if (!forceSimdTarget(target)) {
    state.SkipWithError("target not available");
    return;
  }
  BenchData d = makeData(lights, coherent);
  const ShadingSetup setup = ShadingSetup::make(d.scene, model, math, Vec3(0));
  const SampleBatch batch = d.buf.batch();
  const double t0 = threadCpuSeconds();
  for (auto _ : state) {
    shadeBatch(setup, batch, effects);
    benchmark::DoNotOptimize(batch.outR[0]);
    benchmark::ClobberMemory();
  }
  const double seconds = threadCpuSeconds() - t0;
  const double samples = double(state.iterations()) * kBatch;
  const int pointLights = (lights + 1) / 2, dirLights = lights / 2;
  const double flops =
      flopsPerSample(model, math, pointLights, dirLights, effects & kSpecular, simdLanes());
  const double peak = simdLanes() * 2.0 * 2.0 * cpuMHz() * 1e6;  // flop/s, estimate
  state.counters["Gsamples/s"] = benchmark::Counter(samples * 1e-9, benchmark::Counter::kIsRate);
  state.counters["flops/sample"] = flops;
  state.counters["GFLOP/s"] = benchmark::Counter(samples * flops * 1e-9, benchmark::Counter::kIsRate);
  state.counters["peak%"] = peak > 0 && seconds > 0 ? samples * flops / seconds / peak * 100 : 0;
  state.counters["lanes"] = simdLanes();
  forceSimdTarget("");
}

}  // namespace
}  // namespace tegel

int main(int argc, char** argv) {
  using namespace tegel;
  const std::vector<std::string> targets = simdTargets();
  std::printf("tegel bench_kernels: batch %zu samples, targets:", kBatch);
  for (const std::string& t : targets) std::printf(" %s", t.c_str());
  std::printf("; clock estimate %.0f MHz (/proc/cpuinfo)\n", cpuMHz());
  for (const std::string& t : targets)
    for (MathMode math : {MathMode::Exact, MathMode::Fast})
      for (SpecularModel model : {SpecularModel::Blinn, SpecularModel::Phong})
        for (int lights : {1, 4}) {
          const std::string name = "shade/" + t + "/" + toString(math) + "/" + toString(model) +
                                   "/lights:" + std::to_string(lights);
          benchmark::RegisterBenchmark(name.c_str(), bmShade, t, math, model, lights, kSpecular,
                                       false)
              ->MinTime(0.1);
        }
  // on the best target, 4 lights, Blinn: the cost of the effect set (no specular: Lambert
  // only; every effect on: the general kernel), and tile-coherent materials (one broadcast
  // instead of per-lane gathers)
  struct Extra {
    const char* label;
    MathMode math;
    uint32_t effects;
    bool coherent;
  };
  for (const Extra& x : {Extra{"effects:lambert", MathMode::Exact, 0u, false},
                         Extra{"effects:all", MathMode::Exact, uint32_t(kAllEffects), false},
                         Extra{"material:coherent", MathMode::Exact, kSpecular, true},
                         Extra{"material:coherent", MathMode::Fast, kSpecular, true}}) {
    const std::string name = "shade/" + targets.front() + "/" + toString(x.math) +
                             "/blinn/lights:4/" + x.label;
    benchmark::RegisterBenchmark(name.c_str(), bmShade, targets.front(), x.math,
                                 SpecularModel::Blinn, 4, x.effects, x.coherent)
        ->MinTime(0.1);
  }
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}

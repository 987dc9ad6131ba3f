// Side-by-side with Embree 3 (optional target, built when libembree-dev is installed):
// the same triangles (BVH space, float), the same camera rays (1920x1080, 4x4 pixel packets
// of 16) and the same shadow rays toward the first light, 2 threads for both (a oneTBB arena
// of 2 around every trace loop; Embree's device created with threads=2). Embree's side:
// default build quality, rtcIntersect16 / rtcOccluded16 with the coherent context flag, and
// rtcIntersect1 / rtcOccluded1 for single rays. Each measurement is the best of `reps`
// runs, tegel and Embree interleaved so that a busy machine slows both alike; the table
// prints both figures and the ratio tegel / Embree from this one run.
//
// Usage: bench_embree [scene ...] [--reps N] [--cpu]   (scenes from scenes/, default: bunny terrain)
#include "core/scene.h"
#include "core/shading.h"
#include "raytrace/ray_workload.h"

#include <embree3/rtcore.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

using namespace tegel;

namespace {

constexpr int kThreads = 2;
constexpr int kWidth = 1920, kHeight = 1080;

// --cpu: time by the process's CPU time divided by the thread count instead of wall time
// (a machine shared with compile jobs slows wall time by whatever else runs; CPU time
// counts only this process, so ratios stay comparable under load).
bool gCpuTime = false;

double now() {
  if (gCpuTime) {
    timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return (double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec)) / kThreads;
  }
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

double bestOf(int reps, const std::function<void()>& fn) {
  double best = 1e30;
  for (int i = 0; i < reps; ++i) {
    const double t0 = now();
    fn();
    best = std::min(best, now() - t0);
  }
  return best;
}

struct Row {
  std::string what;
  double tegel, embree;  // rates
  const char* unit;
};

void print(const std::string& scene, const std::vector<Row>& rows) {
  std::printf("\n%-10s %-22s %14s %14s %8s\n", scene.c_str(), "measure", "tegel", "embree", "ratio");
  for (const Row& r : rows)
    std::printf("%-10s %-22s %10.2f %-3s %10.2f %-3s %8.2f\n", "", r.what.c_str(), r.tegel, r.unit, r.embree,
                r.unit, r.tegel / r.embree);
}

}  // namespace

int main(int argc, char** argv) {
  const char* usage = "usage: bench_embree [scene ...] [--reps N] [--cpu]   (scenes from scenes/, default: bunny terrain)\n";
  std::vector<std::string> scenes;
  int reps = 5;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--help") == 0 || std::strcmp(argv[i], "-h") == 0) {
      std::fputs(usage, stdout);
      return 0;
    } else if (std::strcmp(argv[i], "--reps") == 0) {
      char* end = nullptr;
      const long n = i + 1 < argc ? std::strtol(argv[i + 1], &end, 10) : 0;
      if (i + 1 >= argc || *end != '\0' || n < 1 || n > 1000) {
        std::fprintf(stderr, "bench_embree: --reps needs an integer in [1, 1000]\n%s", usage);
        return 2;
      }
      reps = int(n);
      ++i;
    } else if (std::strcmp(argv[i], "--cpu") == 0) {
      gCpuTime = true;
    } else if (argv[i][0] == '-') {
      std::fprintf(stderr, "bench_embree: unknown option %s\n%s", argv[i], usage);
      return 2;
    } else {
      scenes.emplace_back(argv[i]);
    }
  }
  if (scenes.empty()) scenes = {"bunny", "terrain"};
  // every scene loads before any timing starts: a bad name fails at once (exit 2)
  std::vector<Scene> loaded;
  for (const std::string& name : scenes) {
    try {
      loaded.push_back(loadScene(std::filesystem::path(TEGEL_SOURCE_DIR) / "scenes" / (name + ".json")));
    } catch (const InputError& e) {
      std::fprintf(stderr, "bench_embree: %s\n", e.what());
      return 2;
    }
  }
  std::printf("tegel ray backend vs Embree %s, %dx%d, %d threads, best of %d, %s, tegel SIMD target %s\n",
              RTC_VERSION_STRING, kWidth, kHeight, kThreads, reps,
              gCpuTime ? "process CPU time / threads" : "wall time", currentSimdTarget().c_str());

  RTCDevice device = rtcNewDevice("threads=2");
  if (!device) {
    std::fprintf(stderr, "bench_embree: rtcNewDevice failed\n");
    return 1;
  }
  tbb::task_arena arena(kThreads);

  for (size_t si = 0; si < scenes.size(); ++si) {
    const std::string& name = scenes[si];
    const Scene& scene = loaded[si];
    const RayWorkload w = RayWorkload::make(scene, kWidth, kHeight, 16, kThreads);
    const size_t nTri = w.input.triangles();
    if (w.input.spheres() > 0)
      std::printf("note: %s has %zu analytic spheres, which the Embree side leaves out\n", name.c_str(),
                  w.input.spheres());
    std::vector<Row> rows;

    // --- BVH build
    RTCScene es = nullptr;
    auto buildEmbree = [&] {
      if (es) rtcReleaseScene(es);
      es = rtcNewScene(device);
      RTCGeometry g = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
      float* v = static_cast<float*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                             3 * sizeof(float), 3 * nTri));
      std::memcpy(v, w.input.triVerts.data(), sizeof(float) * 9 * nTri);
      unsigned* ix = static_cast<unsigned*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                                    3 * sizeof(unsigned), nTri));
      for (size_t i = 0; i < 3 * nTri; ++i) ix[i] = unsigned(i);
      rtcCommitGeometry(g);
      rtcAttachGeometry(es, g);
      rtcReleaseGeometry(g);
      rtcCommitScene(es);
    };
    double tBuildT = 1e30, tBuildE = 1e30;
    BvhBuildStats fastest;  // phases of tegel's fastest build
    for (int i = 0; i < reps; ++i) {
      Bvh8 b;
      const double t = bestOf(1, [&] { b.build(w.input, 16, kThreads); });
      if (t < tBuildT) {
        tBuildT = t;
        fastest = b.stats();
      }
      tBuildE = std::min(tBuildE, bestOf(1, buildEmbree));
    }
    rows.push_back({"bvh build", double(nTri) / tBuildT * 1e-6, double(nTri) / tBuildE * 1e-6, "Mt/s"});

    // --- agreement: hits of the primary rays
    std::atomic<size_t> hitsT{0}, hitsE{0};
    arena.execute([&] {
      tbb::parallel_for(tbb::blocked_range<size_t>(0, w.primary.size(), 256), [&](const tbb::blocked_range<size_t>& r) {
        TraversalCounters tc;
        HitPacket hp;
        RTCIntersectContext ctx;
        rtcInitIntersectContext(&ctx);
        size_t ht = 0, he = 0;
        for (size_t p = r.begin(); p != r.end(); ++p) {
          intersectPacket(w.bvh, w.primary[p], w.primaryActive[p], hp, tc);
          for (int i = 0; i < kPacketSize; ++i) {
            if (!((w.primaryActive[p] >> i) & 1)) continue;
            ht += hp.prim[i] != kNoHit;
            RTCRayHit rh{};
            rh.ray.org_x = w.primary[p].o[0][i]; rh.ray.org_y = w.primary[p].o[1][i]; rh.ray.org_z = w.primary[p].o[2][i];
            rh.ray.dir_x = w.primary[p].d[0][i]; rh.ray.dir_y = w.primary[p].d[1][i]; rh.ray.dir_z = w.primary[p].d[2][i];
            rh.ray.tnear = 0; rh.ray.tfar = kRayInf; rh.ray.mask = ~0u;
            rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
            rtcIntersect1(es, &ctx, &rh);
            he += rh.hit.geomID != RTC_INVALID_GEOMETRY_ID;
          }
        }
        hitsT += ht;
        hitsE += he;
      });
    });
    std::printf("\n%s: %zu triangles, %zu primary rays (%zu hits tegel, %zu hits embree), %zu shadow rays\n",
                name.c_str(), nTri, w.primaryRays, hitsT.load(), hitsE.load(), w.shadowRays);

    // --- tegel's work per ray (nodes visited, triangle tests), packets and single rays
    {
      TraversalCounters pc[2], sc[2];
      const std::vector<Ray1> p1 = RayWorkload::flatten(w.primary, w.primaryActive);
      const std::vector<Ray1> s1 = RayWorkload::flatten(w.shadow, w.shadowActive);
      HitPacket hp;
      for (size_t p = 0; p < w.primary.size(); ++p) intersectPacket(w.bvh, w.primary[p], w.primaryActive[p], hp, pc[0]);
      for (size_t p = 0; p < w.shadow.size(); ++p) occludedPacket(w.bvh, w.shadow[p], w.shadowActive[p], pc[1]);
      std::vector<Hit1> h1(p1.size());
      std::vector<uint8_t> o1(s1.size());
      intersectRays(w.bvh, p1.data(), h1.data(), p1.size(), sc[0]);
      occludedRays(w.bvh, s1.data(), o1.data(), s1.size(), sc[1]);
      const double np = double(w.primaryRays), ns = double(std::max<size_t>(w.shadowRays, 1));
      std::printf("tegel per ray (nodes, triangle tests): primary packets %.1f %.1f, single %.1f %.1f; "
                  "shadow packets %.1f %.1f, single %.1f %.1f\n",
                  double(pc[0].nodes) / np, double(pc[0].triangles) / np, double(sc[0].nodes) / np,
                  double(sc[0].triangles) / np, double(pc[1].nodes) / ns, double(pc[1].triangles) / ns,
                  double(sc[1].nodes) / ns, double(sc[1].triangles) / ns);
      const auto& st = w.bvh.stats();
      std::printf("tegel bvh: %zu wide nodes, %zu leaves (%.2f prims/leaf), SAH cost %.2f, depth %d\n", st.nodes,
                  st.leaves, st.avgLeafSize, st.sahCost, st.maxDepth);
      std::printf("tegel fastest build %.2f ms (wall): setup %.2f, binary SAH %.2f, collapse %.2f, leaves %.2f\n",
                  fastest.seconds * 1e3, fastest.setupSeconds * 1e3, fastest.binarySeconds * 1e3,
                  fastest.collapseSeconds * 1e3, fastest.leafSeconds * 1e3);
    }

    // --- packets of 16
    auto embreePackets = [&](bool shadow) {
      const auto& packets = shadow ? w.shadow : w.primary;
      const auto& active = shadow ? w.shadowActive : w.primaryActive;
      arena.execute([&] {
        tbb::parallel_for(tbb::blocked_range<size_t>(0, packets.size(), 256), [&](const tbb::blocked_range<size_t>& r) {
          RTCIntersectContext ctx;
          rtcInitIntersectContext(&ctx);
          ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
          alignas(64) RTCRayHit16 rh;
          alignas(64) int valid[16];
          for (size_t p = r.begin(); p != r.end(); ++p) {
            const RayPacket& pk = packets[p];
            for (int i = 0; i < 16; ++i) {
              valid[i] = ((active[p] >> i) & 1) ? -1 : 0;
              rh.ray.org_x[i] = pk.o[0][i]; rh.ray.org_y[i] = pk.o[1][i]; rh.ray.org_z[i] = pk.o[2][i];
              rh.ray.dir_x[i] = pk.d[0][i]; rh.ray.dir_y[i] = pk.d[1][i]; rh.ray.dir_z[i] = pk.d[2][i];
              rh.ray.tnear[i] = 0; rh.ray.tfar[i] = pk.tmax[i]; rh.ray.time[i] = 0;
              rh.ray.mask[i] = ~0u; rh.ray.id[i] = 0; rh.ray.flags[i] = 0;
              rh.hit.geomID[i] = RTC_INVALID_GEOMETRY_ID;
            }
            if (shadow) rtcOccluded16(valid, es, &ctx, &rh.ray);
            else rtcIntersect16(valid, es, &ctx, &rh);
          }
        });
      });
    };
    auto tegelPackets = [&](bool shadow) {
      const auto& packets = shadow ? w.shadow : w.primary;
      const auto& active = shadow ? w.shadowActive : w.primaryActive;
      arena.execute([&] {
        tbb::parallel_for(tbb::blocked_range<size_t>(0, packets.size(), 256), [&](const tbb::blocked_range<size_t>& r) {
          TraversalCounters tc;
          HitPacket hp;
          volatile uint32_t sink = 0;
          for (size_t p = r.begin(); p != r.end(); ++p) {
            if (shadow) sink = sink + occludedPacket(w.bvh, packets[p], active[p], tc);
            else intersectPacket(w.bvh, packets[p], active[p], hp, tc);
          }
        });
      });
    };
    const std::vector<Ray1> primary1 = RayWorkload::flatten(w.primary, w.primaryActive);
    const std::vector<Ray1> shadow1 = RayWorkload::flatten(w.shadow, w.shadowActive);
    auto embreeSingle = [&](bool shadow) {
      const auto& rays = shadow ? shadow1 : primary1;
      arena.execute([&] {
        tbb::parallel_for(tbb::blocked_range<size_t>(0, rays.size(), 4096), [&](const tbb::blocked_range<size_t>& r) {
          RTCIntersectContext ctx;
          rtcInitIntersectContext(&ctx);
          for (size_t i = r.begin(); i != r.end(); ++i) {
            RTCRayHit rh;
            rh.ray.org_x = rays[i].o[0]; rh.ray.org_y = rays[i].o[1]; rh.ray.org_z = rays[i].o[2];
            rh.ray.dir_x = rays[i].d[0]; rh.ray.dir_y = rays[i].d[1]; rh.ray.dir_z = rays[i].d[2];
            rh.ray.tnear = 0; rh.ray.tfar = rays[i].tmax; rh.ray.time = 0;
            rh.ray.mask = ~0u; rh.ray.id = 0; rh.ray.flags = 0;
            rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
            if (shadow) rtcOccluded1(es, &ctx, &rh.ray);
            else rtcIntersect1(es, &ctx, &rh);
          }
        });
      });
    };
    auto tegelSingle = [&](bool shadow) {
      arena.execute([&] { RayWorkload::traceSingle(w.bvh, shadow ? shadow1 : primary1, shadow); });
    };
    for (bool shadow : {false, true}) {
      const double nr = double(shadow ? w.shadowRays : w.primaryRays);
      double tp = 1e30, ep = 1e30, ts = 1e30, esg = 1e30;
      for (int i = 0; i < reps; ++i) {
        tp = std::min(tp, bestOf(1, [&] { tegelPackets(shadow); }));
        ep = std::min(ep, bestOf(1, [&] { embreePackets(shadow); }));
        ts = std::min(ts, bestOf(1, [&] { tegelSingle(shadow); }));
        esg = std::min(esg, bestOf(1, [&] { embreeSingle(shadow); }));
      }
      const std::string kind = shadow ? "shadow" : "primary";
      rows.push_back({kind + " packet16", nr / tp * 1e-6, nr / ep * 1e-6, "Mr/s"});
      rows.push_back({kind + " single", nr / ts * 1e-6, nr / esg * 1e-6, "Mr/s"});
    }
    print(name, rows);
    rtcReleaseScene(es);
  }
  rtcReleaseDevice(device);
  return 0;
}

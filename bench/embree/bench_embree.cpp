// Side-by-side with Embree 3 (optional target, built when libembree-dev is installed):
// the same triangles (BVH space, float), the same camera rays (1920x1080, 4x4 pixel packets
// of 16) and the same shadow rays toward the first light, 2 threads for both (a oneTBB arena
// of 2 around every trace loop; Embree's device created with threads=2), Embree at its
// default build quality. Every row times the same work on both sides: the BVH build from
// the same vertex array to a BVH ready to trace; packets of 16 (rtcIntersect16 /
// rtcOccluded16, coherent flag); one ray per call (rtcIntersect1 / rtcOccluded1); 64 rays
// per call (tegel's coherent batch calls against rtcIntersect1M / rtcOccluded1M). Before any
// timing, the hits are compared ray by ray (primitive id and t; occlusion), and the
// program exits 1 when they disagree beyond edge ties. Each measurement is the best of
// `reps` runs, tegel and Embree interleaved so that a busy machine slows both alike; the
// table prints both figures and the ratio tegel / Embree from this one run.
//
// Usage: bench_embree [scene ...] [--reps N] [--cpu]   (scenes from scenes/, default: bunny terrain)
#include "core/scene.h"
#include "core/shading.h"
#include "raytrace/ray_workload.h"

#include <embree3/rtcore.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <cmath>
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

constexpr size_t kBatch = 64;  // rays per call in the "64 rays per call" rows

// Ray-by-ray agreement with Embree. t agrees within kTolT relative (two watertight
// intersection tests round differently); a different primitive at the same t is a tie on
// a shared edge or vertex. At most kMaxDiffer of the rays may differ in hit/miss or t (a
// ray through a silhouette edge or vertex), and at most kMaxTies may tie.
constexpr double kTolT = 1e-5;
constexpr double kMaxDiffer = 1e-4;
constexpr double kMaxTies = 1e-3;

struct Agreement {
  size_t same = 0, ties = 0, differ = 0;
  double maxRelT = 0;  // largest relative t difference among rays that both hit
};

Agreement agreement(const std::vector<Hit1>& a, const std::vector<Hit1>& b) {
  Agreement g;
  for (size_t i = 0; i < a.size(); ++i) {
    const bool ha = a[i].prim != kNoHit, hb = b[i].prim != kNoHit;
    if (!ha && !hb) {
      ++g.same;
      continue;
    }
    if (ha != hb) {
      ++g.differ;
      continue;
    }
    const double rel = std::abs(double(a[i].t) - double(b[i].t)) / std::max(1e-30, std::max(double(a[i].t), double(b[i].t)));
    g.maxRelT = std::max(g.maxRelT, rel);
    if (rel > kTolT) ++g.differ;
    else if (a[i].prim != b[i].prim) ++g.ties;
    else ++g.same;
  }
  return g;
}

void setRay(RTCRay& ray, const Ray1& r) {
  ray.org_x = r.o[0]; ray.org_y = r.o[1]; ray.org_z = r.o[2];
  ray.dir_x = r.d[0]; ray.dir_y = r.d[1]; ray.dir_z = r.d[2];
  ray.tnear = 0; ray.tfar = r.tmax; ray.time = 0;
  ray.mask = ~0u; ray.id = 0; ray.flags = 0;
}

struct Row {
  std::string what;
  double tegel, embree;  // rates
  const char* unit;
};

void print(const std::string& scene, const std::vector<Row>& rows) {
  std::printf("\n%-10s %-24s %14s %14s %8s\n", scene.c_str(), "measure", "tegel", "embree", "ratio");
  for (const Row& r : rows)
    std::printf("%-10s %-24s %10.2f %-3s %10.2f %-3s %8.2f\n", "", r.what.c_str(), r.tegel, r.unit, r.embree,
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
  bool failed = false;

  for (size_t si = 0; si < scenes.size(); ++si) {
    const std::string& name = scenes[si];
    const Scene& scene = loaded[si];
    const RayWorkload w = RayWorkload::make(scene, kWidth, kHeight, 16, kThreads);
    const size_t nTri = w.input.triangles();
    if (w.input.spheres() > 0)
      std::printf("note: %s has %zu analytic spheres, which the Embree side leaves out\n", name.c_str(),
                  w.input.spheres());
    std::vector<Row> rows;

    // --- BVH build. Both sides start from the same float vertex array in memory and end
    // with a BVH ready to trace: tegel's build (which copies the triangles into its leaves)
    // against Embree's scene and geometry creation, buffer allocation, vertex and index copy
    // and commit. Releasing the previous BVH is outside both timers.
    RTCScene es = nullptr;
    auto buildEmbree = [&] {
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
      {
        Bvh8 b;
        const double t = bestOf(1, [&] { b.build(w.input, 16, kThreads); });
        if (t < tBuildT) {
          tBuildT = t;
          fastest = b.stats();
        }
      }  // b released here, outside the timer
      if (es) rtcReleaseScene(es);
      es = nullptr;
      tBuildE = std::min(tBuildE, bestOf(1, buildEmbree));
    }
    rows.push_back({"bvh build", double(nTri) / tBuildT * 1e-6, double(nTri) / tBuildE * 1e-6, "Mt/s"});

    const std::vector<Ray1> primary1 = RayWorkload::flatten(w.primary, w.primaryActive);
    const std::vector<Ray1> shadow1 = RayWorkload::flatten(w.shadow, w.shadowActive);

    // --- agreement, ray by ray: tegel's packets and single rays against rtcIntersect1 /
    // rtcOccluded1 (primitive id and t; occluded or not)
    {
      const size_t np = primary1.size(), ns = shadow1.size();
      std::vector<Hit1> tPacket(np), tSingle(np), emb(np);
      std::vector<uint8_t> oPacket(ns), oSingle(ns), oEmb(ns);
      {  // tegel packets, in flatten() order (packets, then active lanes)
        TraversalCounters tc;
        HitPacket hp;
        size_t k = 0;
        for (size_t p = 0; p < w.primary.size(); ++p) {
          intersectPacket(w.bvh, w.primary[p], w.primaryActive[p], hp, tc);
          for (int i = 0; i < kPacketSize; ++i)
            if ((w.primaryActive[p] >> i) & 1) tPacket[k++] = Hit1{hp.t[i], hp.prim[i]};
        }
        k = 0;
        for (size_t p = 0; p < w.shadow.size(); ++p) {
          const uint32_t occ = occludedPacket(w.bvh, w.shadow[p], w.shadowActive[p], tc);
          for (int i = 0; i < kPacketSize; ++i)
            if ((w.shadowActive[p] >> i) & 1) oPacket[k++] = (occ >> i) & 1;
        }
        intersectRays(w.bvh, primary1.data(), tSingle.data(), np, tc);
        occludedRays(w.bvh, shadow1.data(), oSingle.data(), ns, tc);
      }
      arena.execute([&] {
        tbb::parallel_for(tbb::blocked_range<size_t>(0, np, 4096), [&](const tbb::blocked_range<size_t>& r) {
          RTCIntersectContext ctx;
          rtcInitIntersectContext(&ctx);
          for (size_t i = r.begin(); i != r.end(); ++i) {
            RTCRayHit rh;
            setRay(rh.ray, primary1[i]);
            rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
            rtcIntersect1(es, &ctx, &rh);
            emb[i] = rh.hit.geomID == RTC_INVALID_GEOMETRY_ID ? Hit1{} : Hit1{rh.ray.tfar, rh.hit.primID};
          }
        });
        tbb::parallel_for(tbb::blocked_range<size_t>(0, ns, 4096), [&](const tbb::blocked_range<size_t>& r) {
          RTCIntersectContext ctx;
          rtcInitIntersectContext(&ctx);
          for (size_t i = r.begin(); i != r.end(); ++i) {
            RTCRay ray;
            setRay(ray, shadow1[i]);
            rtcOccluded1(es, &ctx, &ray);
            oEmb[i] = ray.tfar < 0 ? 1 : 0;  // Embree sets tfar to -inf on a hit
          }
        });
      });
      const Agreement ap = agreement(tPacket, emb), as = agreement(tSingle, emb);
      size_t occP = 0, occS = 0;
      for (size_t i = 0; i < ns; ++i) {
        occP += oPacket[i] != oEmb[i];
        occS += oSingle[i] != oEmb[i];
      }
      std::printf("\n%s: %zu triangles, %zu primary rays, %zu shadow rays\n", name.c_str(), nTri, w.primaryRays,
                  w.shadowRays);
      std::printf("agreement with rtcIntersect1 / rtcOccluded1, ray by ray (t within %.0e relative):\n", kTolT);
      for (const auto& [what, a] : {std::pair<const char*, const Agreement*>{"packets", &ap}, {"single rays", &as}})
        std::printf("  tegel %-11s: %zu same primitive and t, %zu other primitive at the same t (edge ties), "
                    "%zu hit/miss or t differ (largest relative t difference %.1e)\n",
                    what, a->same, a->ties, a->differ, a->maxRelT);
      std::printf("  shadow rays: %zu (packets) and %zu (single rays) occlusion answers differ\n", occP, occS);
      const double nP = double(std::max<size_t>(np, 1)), nS = double(std::max<size_t>(ns, 1));
      for (const auto& [what, a] : {std::pair<const char*, const Agreement*>{"packets", &ap}, {"single rays", &as}}) {
        if (double(a->differ) > kMaxDiffer * nP || double(a->ties) > kMaxTies * nP) {
          std::fprintf(stderr,
                       "bench_embree: %s: tegel %s and Embree disagree on %zu primary rays and tie on %zu of %zu "
                       "(at most %.0e and %.0e of them may)\n",
                       name.c_str(), what, a->differ, a->ties, np, kMaxDiffer, kMaxTies);
          failed = true;
        }
      }
      if (double(occP) > kMaxDiffer * nS || double(occS) > kMaxDiffer * nS) {
        std::fprintf(stderr, "bench_embree: %s: occlusion answers differ on %zu / %zu of %zu shadow rays (at most %.0e)\n",
                     name.c_str(), occP, occS, ns, kMaxDiffer);
        failed = true;
      }
    }

    // --- tegel's work per ray (nodes visited, triangle tests), packets and single rays
    {
      TraversalCounters pc[2], sc[2];
      HitPacket hp;
      for (size_t p = 0; p < w.primary.size(); ++p) intersectPacket(w.bvh, w.primary[p], w.primaryActive[p], hp, pc[0]);
      for (size_t p = 0; p < w.shadow.size(); ++p) occludedPacket(w.bvh, w.shadow[p], w.shadowActive[p], pc[1]);
      std::vector<Hit1> h1(primary1.size());
      std::vector<uint8_t> o1(shadow1.size());
      intersectRays(w.bvh, primary1.data(), h1.data(), primary1.size(), sc[0]);
      occludedRays(w.bvh, shadow1.data(), o1.data(), shadow1.size(), sc[1]);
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

    // --- packets of 16: the same 4x4 pixel packets, intersectPacket / occludedPacket against
    // rtcIntersect16 / rtcOccluded16 with the coherent flag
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
    // --- single rays, `batch` rays per call: 1 (tegel's intersectRays / occludedRays with
    // n = 1, no pairing or leaf reuse possible, against rtcIntersect1 / rtcOccluded1) or
    // kBatch (tegel's batch calls intersectRaysCoherent / occludedRaysCoherent: buckets of
    // one octant and dominant axis as packets, the rest as single rays with pairing and
    // shadow leaf reuse, against Embree's stream calls rtcIntersect1M / rtcOccluded1M on the
    // same rays, which gather rays of one octant into packets as well)
    auto embreeSingle = [&](bool shadow, size_t batch) {
      const auto& rays = shadow ? shadow1 : primary1;
      arena.execute([&] {
        tbb::parallel_for(tbb::blocked_range<size_t>(0, rays.size(), 4096), [&](const tbb::blocked_range<size_t>& r) {
          RTCIntersectContext ctx;
          rtcInitIntersectContext(&ctx);
          RTCRayHit rh[kBatch];
          for (size_t i = r.begin(); i < r.end(); i += batch) {
            const size_t n = std::min(batch, r.end() - i);
            for (size_t k = 0; k < n; ++k) {
              setRay(rh[k].ray, rays[i + k]);
              rh[k].hit.geomID = RTC_INVALID_GEOMETRY_ID;
            }
            if (batch == 1) {
              if (shadow) rtcOccluded1(es, &ctx, &rh[0].ray);
              else rtcIntersect1(es, &ctx, &rh[0]);
            } else {
              if (shadow) rtcOccluded1M(es, &ctx, &rh[0].ray, unsigned(n), sizeof(RTCRayHit));
              else rtcIntersect1M(es, &ctx, rh, unsigned(n), sizeof(RTCRayHit));
            }
          }
        });
      });
    };
    auto tegelSingle = [&](bool shadow, size_t batch) {
      const auto& rays = shadow ? shadow1 : primary1;
      arena.execute([&] {
        tbb::parallel_for(tbb::blocked_range<size_t>(0, rays.size(), 4096), [&](const tbb::blocked_range<size_t>& r) {
          TraversalCounters tc;
          Hit1 hits[kBatch];
          uint8_t occ[kBatch];
          for (size_t i = r.begin(); i < r.end(); i += batch) {
            const size_t n = std::min(batch, r.end() - i);
            if (batch == 1) {
              if (shadow) occludedRays(w.bvh, &rays[i], occ, n, tc);
              else intersectRays(w.bvh, &rays[i], hits, n, tc);
            } else {  // the batch calls, which bucket by coherence as Embree's stream calls do
              if (shadow) occludedRaysCoherent(w.bvh, &rays[i], occ, n, tc);
              else intersectRaysCoherent(w.bvh, &rays[i], hits, n, tc);
            }
          }
        });
      });
    };
    for (bool shadow : {false, true}) {
      const double nr = double(shadow ? w.shadowRays : w.primaryRays);
      double tp = 1e30, ep = 1e30, t1 = 1e30, e1 = 1e30, tb = 1e30, eb = 1e30;
      for (int i = 0; i < reps; ++i) {
        tp = std::min(tp, bestOf(1, [&] { tegelPackets(shadow); }));
        ep = std::min(ep, bestOf(1, [&] { embreePackets(shadow); }));
        t1 = std::min(t1, bestOf(1, [&] { tegelSingle(shadow, 1); }));
        e1 = std::min(e1, bestOf(1, [&] { embreeSingle(shadow, 1); }));
        tb = std::min(tb, bestOf(1, [&] { tegelSingle(shadow, kBatch); }));
        eb = std::min(eb, bestOf(1, [&] { embreeSingle(shadow, kBatch); }));
      }
      const std::string kind = shadow ? "shadow" : "primary";
      rows.push_back({kind + " packet16", nr / tp * 1e-6, nr / ep * 1e-6, "Mr/s"});
      rows.push_back({kind + " 1 ray per call", nr / t1 * 1e-6, nr / e1 * 1e-6, "Mr/s"});
      rows.push_back({kind + " 64 rays per call", nr / tb * 1e-6, nr / eb * 1e-6, "Mr/s"});
    }
    print(name, rows);
    rtcReleaseScene(es);
  }
  rtcReleaseDevice(device);
  if (failed) {
    std::fprintf(stderr, "bench_embree: tegel and Embree do not find the same hits, so the timings compare different work\n");
    return 1;
  }
  return 0;
}

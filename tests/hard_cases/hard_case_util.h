// Shared helpers of the hard-case suite (tests/hard_cases/, docs/hard-cases.md): scene
// construction from inline JSON, rendering through the public Renderer for one backend,
// SIMD target and thread count, non-finite checks on every output buffer, BVH input from
// scene meshes, and count scaling for the long variant.
//
// Conventions:
//  - Counts are sized for CI (2 cores, whole suite < 5 min); TEGEL_HARD_CASES_LONG=1
//    (scripts/hard_cases_long.sh) switches to the full counts (docs/hard-cases.md "Long variant").
//  - Every case runs for each Highway target from simdTargets() (forceSimdTarget; SimdScope
//    restores the best target) and for 1 and 2 threads (forEachConfig).
//  - Meshes used by the cases live in tests/meshes/ (credits in tests/meshes/CREDITS.md);
//    inline scenes are anchored there, so "file": "dragon.obj" works.
#pragma once

#include "cli/backends.h"
#include "core/camera.h"
#include "core/geometry.h"
#include "core/render.h"
#include "core/shading.h"
#include "raytrace/bvh.h"
#include "raytrace/traverse.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <mutex>
#include <sstream>
#include <random>
#include <string>
#include <thread>
#include <vector>

namespace tegel::hc {

inline bool longMode() {
  const char* e = std::getenv("TEGEL_HARD_CASES_LONG");
  return e && std::string(e) == "1";
}
// CI count, or the full count in the long variant.
inline size_t scaled(size_t ci, size_t full) { return longMode() ? full : ci; }

inline std::string meshDir() { return std::string(TEGEL_SOURCE_DIR) + "/tests/meshes"; }

// Restricts Highway dispatch to one target for the scope's lifetime.
struct SimdScope {
  explicit SimdScope(const std::string& t) { ok = forceSimdTarget(t); }
  ~SimdScope() { forceSimdTarget(""); }
  SimdScope(const SimdScope&) = delete;
  SimdScope& operator=(const SimdScope&) = delete;
  bool ok = false;
};

struct Config {
  std::string simd;
  int threads;
  std::string str() const { return simd + "/" + std::to_string(threads) + "t"; }
};

// Every SIMD target x {1, 2} threads (or only the best target when simd == false).
inline std::vector<Config> configs(bool simd = true) {
  std::vector<Config> out;
  std::vector<std::string> ts = simdTargets();
  if (!simd) ts.resize(1);
  for (const std::string& t : ts)
    for (int th : {1, 2}) out.push_back({t, th});
  return out;
}

// Runs fn(config) with the target forced; SCOPED_TRACE names the configuration.
inline void forEachConfig(const std::function<void(const Config&)>& fn, bool simd = true) {
  for (const Config& c : configs(simd)) {
    SCOPED_TRACE(c.str());
    SimdScope scope(c.simd);
    ASSERT_TRUE(scope.ok) << c.simd;
    fn(c);
  }
}

// Splits [0, n) over `threads` std::threads (for the raw BVH API, which is single-threaded).
inline void parallelRange(size_t n, int threads, const std::function<void(size_t, size_t)>& fn) {
  if (threads <= 1) {
    fn(0, n);
    return;
  }
  std::vector<std::thread> pool;
  for (int k = 0; k < threads; ++k) {
    const size_t b = n * k / threads, e = n * (k + 1) / threads;
    pool.emplace_back([&, b, e] {
      setFlushToZero();
      fn(b, e);
    });
  }
  for (auto& t : pool) t.join();
}

inline Scene sceneFromJson(const std::string& json) {
  return loadSceneFromString(json, meshDir() + "/inline.json");
}

inline std::string num(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}
inline std::string vec(const Vec3& v) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "[%.17g, %.17g, %.17g]", v.x, v.y, v.z);
  return buf;
}

// A "triangles" object for a mesh (with its vertex normals when `normals`).
inline std::string trianglesJson(const Mesh& m, const std::string& material, bool normals = true) {
  std::string s = R"({ "type": "triangles", "material": ")" + material + R"(", "positions": [)";
  for (size_t i = 0; i < m.positions.size(); ++i) s += (i ? ", " : "") + vec(m.positions[i]);
  s += R"(], "indices": [)";
  for (size_t i = 0; i < m.indices.size(); ++i)
    s += std::string(i ? ", " : "") + "[" + std::to_string(m.indices[i][0]) + ", " +
         std::to_string(m.indices[i][1]) + ", " + std::to_string(m.indices[i][2]) + "]";
  s += "]";
  if (normals && m.normals.size() == m.positions.size()) {
    s += R"(, "normals": [)";
    for (size_t i = 0; i < m.normals.size(); ++i) s += (i ? ", " : "") + vec(m.normals[i]);
    s += "]";
  }
  return s + " }";
}

struct Rendered {
  Framebuffer fb;
  RenderStats stats;
};

inline Rendered render(const Scene& scene, const std::string& kind, int threads,
                       const std::function<void(RenderOptions&)>& tweak = {},
                       const Camera* camera = nullptr) {
  RenderOptions opt = optionsFromScene(scene);
  opt.backend = kind;
  opt.threads = threads;
  if (tweak) tweak(opt);
  Renderer r(scene, opt, createBackend(opt));
  Rendered out;
  r.renderFrame(camera ? *camera : scene.camera, out.fb, out.stats);
  return out;
}

// Number of non-finite values in the colour and depth buffers (depth +inf = background is
// allowed; -inf and NaN are not).
inline size_t nonFinite(const Framebuffer& fb) {
  size_t n = 0;
  for (float v : fb.rgb) n += std::isfinite(v) ? 0 : 1;
  for (float d : fb.depth) n += (std::isnan(d) || d == -INFINITY) ? 1 : 0;
  return n;
}
#define HC_EXPECT_FINITE(fb)                                                                    \
  do {                                                                                         \
    const auto bad_ = (fb).firstInvalidPixel();                                                \
    EXPECT_EQ(::tegel::hc::nonFinite(fb), 0u) << "first bad pixel " << bad_.first << ","       \
                                              << bad_.second;                                  \
  } while (0)

inline bool sameImage(const Framebuffer& a, const Framebuffer& b) {
  return a.width == b.width && a.height == b.height && a.rgb == b.rgb && a.depth == b.depth;
}

// Float BVH input from every mesh of a scene (world coordinates minus `centre`, in double
// before the cast), triangle ids in scene order.
inline BvhInput bvhInput(const Scene& s, const Vec3& centre = Vec3(0)) {
  BvhInput in;
  for (const Mesh& m : s.meshes)
    for (const auto& t : m.indices)
      for (uint32_t k : t) {
        const Vec3 p = m.positions[k] - centre;
        in.triVerts.insert(in.triVerts.end(), {float(p.x), float(p.y), float(p.z)});
      }
  return in;
}

// Minimal OBJ reader (v and f lines; faces fan-triangulated; v/vt/vn indices allowed) that
// keeps the file's vertices exactly as written, without welding, for the raw BVH cases.
inline Mesh loadObj(const std::string& name) {
  Mesh m;
  m.name = name;
  std::ifstream in(meshDir() + "/" + name);
  EXPECT_TRUE(in.good()) << name;
  std::string line;
  while (std::getline(in, line)) {
    if (line.size() < 2) continue;
    if (line[0] == 'v' && line[1] == ' ') {
      std::istringstream ss(line.substr(2));
      double x, y, z;
      ss >> x >> y >> z;
      m.positions.push_back(Vec3(x, y, z));
    } else if (line[0] == 'f' && line[1] == ' ') {
      std::istringstream ss(line.substr(2));
      std::string tok;
      std::vector<uint32_t> f;
      while (ss >> tok) {
        long i = std::stol(tok);
        if (i < 0) i += long(m.positions.size()) + 1;
        f.push_back(uint32_t(i - 1));
      }
      for (size_t k = 2; k < f.size(); ++k) m.indices.push_back({f[0], f[k - 1], f[k]});
    }
  }
  return m;
}

inline BvhInput bvhInput(const Mesh& m, const Vec3& offset = Vec3(0)) {
  BvhInput in;
  for (const auto& t : m.indices)
    for (uint32_t k : t) {
      const Vec3 p = m.positions[k] + offset;
      in.triVerts.insert(in.triVerts.end(), {float(p.x), float(p.y), float(p.z)});
    }
  return in;
}

inline void randomUnit(std::mt19937& rng, float* d) {
  std::normal_distribution<float> g(0.0f, 1.0f);
  float len = 0;
  do {
    for (int a = 0; a < 3; ++a) d[a] = g(rng);
    len = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
  } while (len < 1e-3f);
  for (int a = 0; a < 3; ++a) d[a] /= len;
}

// Closest hit by testing every triangle (the same routine as the BVH), ties to the lower id.
inline Hit1 bruteForce(const BvhInput& in, const Ray1& r) {
  Hit1 best;
  const Shear sh = makeShear(r.d);
  for (uint32_t i = 0; i < in.triangles(); ++i) {
    const float* v = &in.triVerts[9 * size_t(i)];
    const float t = intersectTriangle(r.o, sh, v, v + 3, v + 6);
    if (t < r.tmax && (t < best.t || (t == best.t && i < best.prim))) {
      best.t = t;
      best.prim = i;
    }
  }
  return best;
}

// Traces n rays as single rays and as 16-ray packets; returns the single-ray hits and
// counts packet/single disagreements (and those between single rays traced two at a time
// and one at a time) into `packetMismatch`.
inline void traceBoth(const Bvh8& bvh, const std::vector<Ray1>& rays, std::vector<Hit1>& hits,
                      size_t& packetMismatch, int threads) {
  hits.assign(rays.size(), Hit1{});
  std::atomic<size_t> mism{0};
  parallelRange(rays.size() / kPacketSize, threads, [&](size_t b, size_t e) {
    TraversalCounters tc;
    size_t local = 0;
    for (size_t p = b; p < e; ++p) {
      const size_t base = p * kPacketSize;
      intersectRays(bvh, &rays[base], &hits[base], kPacketSize, tc);
      RayPacket pk;
      for (int l = 0; l < kPacketSize; ++l) {
        for (int a = 0; a < 3; ++a) {
          pk.o[a][l] = rays[base + l].o[a];
          pk.d[a][l] = rays[base + l].d[a];
        }
        pk.tmax[l] = rays[base + l].tmax;
      }
      HitPacket hp;
      intersectPacket(bvh, pk, 0xffffu, hp, tc);
      for (int l = 0; l < kPacketSize; ++l)
        if (hp.prim[l] != hits[base + l].prim || hp.t[l] != hits[base + l].t) ++local;
    }
    mism += local;
  });
  // remainder as single rays
  TraversalCounters tc;
  const size_t done = (rays.size() / kPacketSize) * kPacketSize;
  if (done < rays.size()) intersectRays(bvh, &rays[done], &hits[done], rays.size() - done, tc);
  // single rays again with two at a time forced on and off (automatic pairing depends on
  // the BVH's size): every disagreement with the hits above counts as well
  size_t pairMismatch = 0;
  for (const RayPairing mode : {RayPairing::Always, RayPairing::Never}) {
    setRayPairing(mode);
    std::vector<Hit1> again(rays.size());
    for (size_t i = 0; i < rays.size(); i += kPacketSize)
      intersectRays(bvh, &rays[i], &again[i], std::min<size_t>(kPacketSize, rays.size() - i), tc);
    for (size_t i = 0; i < rays.size(); ++i)
      if (again[i].prim != hits[i].prim || again[i].t != hits[i].t) ++pairMismatch;
  }
  setRayPairing(RayPairing::Auto);
  packetMismatch = mism.load() + pairMismatch;
}

}  // namespace tegel::hc

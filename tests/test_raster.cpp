// Raster backend (raster/): watertightness, the fill rule, near-plane clipping, agreement
// with the reference backend, determinism across threads / tiles / hierarchical z, the
// SIMD coverage kernel against its scalar reference at every SIMD width, and the counters.
#include "core/camera.h"
#include "core/image_io.h"
#include "core/image_metrics.h"
#include "core/render.h"
#include "core/shading.h"
#include "raster/clip.h"
#include "raster/raster_backend.h"
#include "raster/raster_internal.h"
#include "raytrace/reference_backend.h"
#include "tests/pixel_agreement.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <functional>
#include <random>
#include <tuple>

namespace tegel {
namespace {

struct Rendered {
  std::unique_ptr<Scene> scene;
  Framebuffer fb;
  RenderStats stats;
};

Rendered renderScene(std::unique_ptr<Scene> scene, const std::function<void(RenderOptions&)>& tweak,
                     std::unique_ptr<Backend> backend = createRasterBackend(),
                     const Camera* camera = nullptr) {
  Rendered r;
  r.scene = std::move(scene);
  RenderOptions opt = optionsFromScene(*r.scene);
  opt.threads = 2;
  if (tweak) tweak(opt);
  Renderer renderer(*r.scene, opt, std::move(backend));
  renderer.renderFrame(camera ? *camera : r.scene->camera, r.fb, r.stats);
  return r;
}

Rendered renderJson(const std::string& json, const std::function<void(RenderOptions&)>& tweak = {},
                    std::unique_ptr<Backend> backend = createRasterBackend()) {
  return renderScene(std::make_unique<Scene>(loadSceneFromString(json, "test.json")), tweak,
                     std::move(backend));
}

size_t countBackground(const Framebuffer& fb) {
  size_t n = 0;
  for (float d : fb.depth) n += std::isinf(d) ? 1 : 0;
  return n;
}

bool sameImage(const Framebuffer& a, const Framebuffer& b) {
  return a.width == b.width && a.height == b.height && a.rgb == b.rgb && a.depth == b.depth;
}

std::string closedScene(const std::string& object) {
  return R"({ "version": 1,
    "camera": { "eye": [0, 0, 0], "target": [0, 0, -1], "up": [0, 1, 0], "fov_y": 70 },
    "image": { "width": 96, "height": 54, "background": [1, 0, 1] },
    "render": { "shading": "phong", "cull_backfaces": false },
    "lights": [ { "type": "point", "position": [0, 0, 0], "shadows": false } ],
    "materials": { "m": { "diffuse": [0.5, 0.5, 0.5] } },
    "objects": [ )" + object + R"( ] })";
}

// Camera inside closed meshes at random positions and orientations: no sample may leak
// through a crack between triangles (the background is never seen).
TEST(RasterWatertight, CameraInsideIcosphereAndBox) {
  std::mt19937 rng(12345);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int sub = 0; sub <= 4; ++sub) {
    for (const bool box : {false, true}) {
      const std::string obj =
          box ? R"({ "type": "box", "min": [-1.3, -0.7, -2.1], "max": [1.7, 0.9, 1.1], "material": "m" })"
              : R"({ "type": "icosphere", "center": [0.1, -0.2, 0.05], "radius": 1.5, "subdivisions": )" +
                    std::to_string(sub) + R"(, "material": "m" })";
      auto scene = std::make_unique<Scene>(loadSceneFromString(closedScene(obj), "test.json"));
      RenderOptions opt = optionsFromScene(*scene);
      opt.threads = 2;
      opt.tile = 16;
      Renderer renderer(*scene, opt, createRasterBackend());
      for (int trial = 0; trial < (box && sub > 0 ? 4 : 12); ++trial) {
        Camera cam;
        cam.eye = Vec3(0.3 * u(rng), 0.3 * u(rng), 0.3 * u(rng));
        Vec3 dir(u(rng), u(rng), u(rng));
        if (glm::length(dir) < 1e-3) dir = Vec3(0, 0, -1);
        cam.target = cam.eye + dir;
        cam.up = glm::normalize(Vec3(u(rng), u(rng) + 2.0, u(rng)));
        cam.fovY = 30 + 100 * (0.5 + 0.5 * u(rng));
        Framebuffer fb;
        RenderStats stats;
        renderer.renderFrame(cam, fb, stats);
        EXPECT_EQ(countBackground(fb), 0u) << (box ? "box" : "icosphere") << " sub " << sub
                                           << " trial " << trial;
        EXPECT_GT(stats.counters.backend[kTrianglesClipped] + stats.counters.backend[kTrianglesCulledFrustum], 0u);
      }
    }
  }
}

// A fan of triangles around one vertex, with vertices and shared edges placed exactly on
// pixel centres: with coverage counting, every covered pixel is counted exactly once and
// every pixel whose centre lies strictly inside the fan's outline is covered.
TEST(RasterFillRule, FanCountsEveryPixelOnce) {
  const int W = 64, H = 48;
  // camera looking at the z = 0 plane; raster points are unprojected onto it
  const std::string head = R"({ "version": 1,
    "camera": { "eye": [0, 0, 4], "target": [0, 0, 0], "up": [0, 1, 0], "fov_y": 50 },
    "image": { "width": 64, "height": 48, "background": [0, 0, 0] },
    "render": { "shading": "flat", "cull_backfaces": false },
    "lights": [ { "type": "directional", "direction": [0, 0, -1], "shadows": false } ],
    "materials": { "m": { "diffuse": [0.5, 0.5, 0.5] } },
    "objects": [ { "type": "triangles", "material": "m", "positions": [)";
  Camera c;
  c.eye = Vec3(0, 0, 4);
  c.target = Vec3(0, 0, 0);
  c.fovY = 50;
  const CameraFrame cam = CameraFrame::make(c, W, H);
  auto unproject = [&](double x, double y) {
    const Vec3 d = cam.rayDirection(x, y);
    const double t = -cam.eye.z / d.z;
    return cam.eye + t * d;
  };
  // outline: 16 points around the centre pixel (31.5, 23.5), radii 6..20 pixels, every
  // point on a pixel centre or a pixel corner, so edges run exactly through centres
  const double cx = 31.5, cy = 23.5;
  std::vector<std::pair<double, double>> ring;
  const int nSeg = 16;
  for (int k = 0; k < nSeg; ++k) {
    const double a = 2 * M_PI * k / nSeg;
    const double r = 8 + 10 * ((k * 7) % 5) / 4.0;
    ring.push_back({std::round(cx + r * std::cos(a) - 0.5) + 0.5, std::round(cy + r * std::sin(a))});
  }
  std::string pos, idx;
  auto addPoint = [&](double x, double y) {
    const Vec3 p = unproject(x, y);
    char buf[128];
    std::snprintf(buf, sizeof buf, "%s[%.17g, %.17g, %.17g]", pos.empty() ? "" : ", ", p.x, p.y, p.z);
    pos += buf;
  };
  addPoint(cx, cy);
  for (auto& [x, y] : ring) addPoint(x, y);
  for (int k = 0; k < nSeg; ++k) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%s[0, %d, %d]", idx.empty() ? "" : ", ", 1 + k, 1 + (k + 1) % nSeg);
    idx += buf;
  }
  const std::string json = head + pos + R"(], "indices": [)" + idx + "] } ] }";
  const Rendered r = renderJson(json, {}, createRasterBackend(RasterConfig{.coverageDebug = true}));
  // inside test against the outline (a star-shaped polygon around the centre)
  auto inside = [&](double x, double y, double margin) {
    for (int k = 0; k < nSeg; ++k) {
      const auto [ax, ay] = ring[k];
      const auto [bx, by] = ring[(k + 1) % nSeg];
      // inside the fan triangle (centre, a, b)?
      auto side = [](double px, double py, double qx, double qy, double x, double y) {
        return (qx - px) * (y - py) - (qy - py) * (x - px);
      };
      const double s0 = side(cx, cy, ax, ay, x, y), s1 = side(ax, ay, bx, by, x, y),
                   s2 = side(bx, by, cx, cy, x, y);
      const double len = 1.0;
      if ((s0 > margin * len && s1 > margin * len && s2 > margin * len) ||
          (s0 < -margin * len && s1 < -margin * len && s2 < -margin * len))
        return true;
    }
    return false;
  };
  size_t covered = 0;
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const uint32_t n = r.fb.cost[size_t(y) * W + x];
      EXPECT_LE(n, 1u) << "pixel " << x << "," << y << " counted " << n << " times";
      covered += n;
      if (inside(x + 0.5, y + 0.5, 0.5)) {
        EXPECT_EQ(n, 1u) << "pixel " << x << "," << y << " missed";
      }
    }
  EXPECT_GT(covered, 400u);
  EXPECT_EQ(r.stats.counters.backend[kFragments], covered);
}

// The SIMD block rasterizer against the one-pixel-at-a-time scalar reference, at every SIMD
// width, on random triangles (small, large, huge and tiny) and tie cases on pixel centres: depth
// and triangle ids match exactly; also without the coverage debug and with the per-block
// first-write flags (the fast path for blocks a triangle covers entirely).
TEST(RasterKernel, SimdMatchesScalarAtEveryWidth) {
  using namespace raster;
  std::mt19937 rng(7);
  std::vector<BinnedTri> tris;
  auto coord = [&](double range) {
    std::uniform_real_distribution<double> u(-range, 64 + range);
    return int32_t(std::lround(u(rng) * kSubPixel));
  };
  {  // first a triangle over the whole tile: first writes to whole blocks, partly hidden later
    BinnedTri bt;
    const double vx[3] = {-100, 300, -50}, vy[3] = {-100, -50, 300};
    const float vq[3] = {1.0f, 1.3f, 1.15f};
    for (int k = 0; k < 3; ++k) {
      bt.x[k] = int32_t(vx[k] * kSubPixel);
      bt.y[k] = int32_t(vy[k] * kSubPixel);
      bt.q[k] = vq[k];
    }
    bt.tri = 1000;
    tris.push_back(bt);
  }
  for (int t = 0; t < 400; ++t) {
    const double range = t < 200 ? 4 : (t < 350 ? 200 : 5000);  // small, large, huge (int64 path)
    BinnedTri bt;
    for (int k = 0; k < 3; ++k) {
      int32_t x = coord(range), y = coord(range);
      if (t % 5 == 0) {  // snap to pixel centres / corners: fill-rule ties
        x = (x / kSubPixel) * kSubPixel + (t % 10 == 0 ? kHalfPixel : 0);
        y = (y / kSubPixel) * kSubPixel + kHalfPixel;
      }
      bt.x[k] = x;
      bt.y[k] = y;
      bt.q[k] = std::uniform_real_distribution<float>(0.1f, 2.0f)(rng);
    }
    bt.tri = uint32_t(t);
    tris.push_back(bt);  // either orientation: the kernel orients
  }
  for (int t = 400; t < 700; ++t) {  // tiny triangles (sample box under 8x8: the int32 path)
    BinnedTri bt;
    std::uniform_real_distribution<double> centre(-4, 68), off(-3.5, 3.5);
    const double cx = centre(rng), cy = centre(rng);
    for (int k = 0; k < 3; ++k) {
      bt.x[k] = int32_t(std::lround((cx + off(rng)) * kSubPixel));
      bt.y[k] = int32_t(std::lround((cy + off(rng)) * kSubPixel));
      bt.q[k] = std::uniform_real_distribution<float>(0.1f, 2.0f)(rng);
    }
    bt.tri = uint32_t(t);
    tris.push_back(bt);
  }
  // a tile of 40 x 36 at (12, 8): partial blocks on the right and bottom
  std::vector<uint8_t> touched;
  size_t useCount = 0;  // the first useCount triangles
  auto run = [&](bool simd, bool hiz, int32_t sx, int32_t sy, std::vector<float>& depth,
                 std::vector<uint32_t>& id, std::vector<uint32_t>& cov, bool fast = false) {
    TileRasterJob job;
    job.tris = tris.data();
    job.count = useCount;
    job.x0 = 12; job.y0 = 8; job.x1 = 52; job.y1 = 44;
    job.blocksX = 5; job.blocksY = 5;
    job.sampleX = sx; job.sampleY = sy;
    job.hiz = hiz;
    depth.assign(25 * 64, 0.f);
    for (int b = 0; b < 25; ++b)
      for (int p = 0; p < 64; ++p)
        if ((b % 5) * 8 + p % 8 >= 40 || (b / 5) * 8 + p / 8 >= 36) depth[b * 64 + p] = INFINITY;
    id.assign(25 * 64, kNoTriangle);
    cov.assign(25 * 64, 0);
    std::vector<float> far(25, 0.f);
    job.depth = depth.data();
    job.id = id.data();
    job.blockFar = far.data();
    job.coverage = fast ? nullptr : cov.data();
    touched.assign(25, 0);
    if (fast) job.touched = touched.data();
    if (simd) rasterTile(job); else rasterTileScalar(job);
    return job.fragments;
  };
  std::vector<float> d0, d1;
  std::vector<uint32_t> i0, i1, c0, c1;
  const auto targets = simdTargets();
  ASSERT_FALSE(targets.empty());
  // all triangles, and the first 21 (the tile-wide triangle stays visible in places)
  for (const auto& [sx, sy, n] : std::vector<std::tuple<int, int, size_t>>{
           {0, 0, tris.size()}, {-32, -96, tris.size()}, {96, -32, tris.size()}, {0, 0, 21}, {96, -32, 21}}) {
    useCount = n;
    const uint64_t f0 = run(false, false, sx, sy, d0, i0, c0);
    EXPECT_GT(f0, 1000u);
    for (const std::string& t : targets) {
      ASSERT_TRUE(forceSimdTarget(t));
      for (const int variant : {0, 1, 2, 3}) {
        const bool hiz = variant & 1, fast = variant & 2;
        const uint64_t f1 = run(true, hiz, sx, sy, d1, i1, c1, fast);
        if (!hiz) {
          EXPECT_EQ(f0, f1) << t << " fast " << fast;
        }
        if (!hiz && !fast) {
          EXPECT_EQ(c0, c1) << t;
        }
        EXPECT_EQ(d0, d1) << t << " hiz " << hiz << " fast " << fast;
        for (size_t k = 0; k < d0.size(); ++k)
          if (d0[k] != d1[k]) {
            ADD_FAILURE() << "first depth difference at " << k << ": " << d0[k] << " vs " << d1[k]
                          << " ids " << i0[k] << " " << i1[k];
            break;
          }
        EXPECT_EQ(i0, i1) << t << " hiz " << hiz << " fast " << fast;
      }
    }
    forceSimdTarget("");
  }
}

// Two triangles sharing an edge cut by the near plane stay watertight after clipping.
TEST(RasterClip, SharedEdgeProducesSamePoint) {
  using namespace raster;
  // `original` is the vertex's position in its triangle (indexing the flags)
  const ClipVertex a{10, 20, 5, 0}, b{-300, 40, -2, 1}, c{50, -70, 3, 2}, d{-20, -60, -1, 2};
  const uint32_t fa[3] = {0, kOutNear, 0}, fb[3] = {kOutNear, 0, kOutNear};
  ClipVertex p[9], q[9];
  const ClipVertex t1[3] = {a, b, c};
  const ClipVertex t2[3] = {{b.x, b.y, b.w, 0}, {a.x, a.y, a.w, 1}, {d.x, d.y, d.w, 2}};
  const int n1 = clipTriangle(t1, fa, 1e-3, p);
  const int n2 = clipTriangle(t2, fb, 1e-3, q);
  ASSERT_GE(n1, 3);
  ASSERT_GE(n2, 3);
  // the point on edge a-b appears in both polygons bit for bit
  int found = 0;
  for (int i = 0; i < n1; ++i)
    for (int j = 0; j < n2; ++j)
      if (p[i].original < 0 && q[j].original < 0 && p[i].x == q[j].x && p[i].y == q[j].y && p[i].w == q[j].w)
        ++found;
  EXPECT_EQ(found, 1);
  for (int i = 0; i < n1; ++i) EXPECT_GE(p[i].w, 1e-3 - 1e-12);
}

// The whole raster pipeline at every SIMD target (vertex stage, binning filter, tile
// rasterizer, resolve with its sample compaction, lighting): the depth image is
// bit-identical to the best target's, and colours agree to lighting-kernel rounding (FMA or
// not). Flat, Gouraud and Phong materials in one scene, spp 1 and 4.
TEST(RasterTargets, SameImageAtEverySimdTarget) {
  const std::string json = R"({ "version": 1,
    "camera": { "eye": [0.3, 1.2, 4], "target": [0, 0.4, 0], "up": [0, 1, 0], "fov_y": 45 },
    "image": { "width": 160, "height": 90, "background": [0.1, 0.1, 0.2] },
    "render": { "shading": "phong", "specular": "blinn" },
    "lights": [ { "type": "point", "position": [2, 4, 3], "intensity": 0.9, "shadows": false } ],
    "materials": {
      "p": { "diffuse": [0.8, 0.6, 0.4], "specular": 0.4, "shininess": 40 },
      "g": { "diffuse": [0.3, 0.8, 0.3], "specular": 0.3, "shininess": 20, "shading": "gouraud" },
      "f": { "diffuse": [0.5, 0.5, 0.9], "specular": 0.2, "shininess": 10, "shading": "flat" } },
    "objects": [
      { "type": "quad", "corners": [[-5, 0, -5], [-5, 0, 5], [5, 0, 5], [5, 0, -5]], "material": "f" },
      { "type": "icosphere", "center": [-0.8, 0.6, 0], "radius": 0.6, "subdivisions": 4, "material": "p" },
      { "type": "icosphere", "center": [0.8, 0.5, 0.3], "radius": 0.5, "subdivisions": 3, "material": "g" } ] })";
  const auto targets = simdTargets();
  ASSERT_FALSE(targets.empty());
  for (const int spp : {1, 4}) {
    forceSimdTarget("");
    const Rendered base = renderJson(json, [&](RenderOptions& o) { o.spp = spp; });
    for (const std::string& t : targets) {
      ASSERT_TRUE(forceSimdTarget(t));
      const Rendered r = renderJson(json, [&](RenderOptions& o) { o.spp = spp; });
      EXPECT_EQ(r.fb.depth, base.fb.depth) << t << " spp " << spp;
      float worst = 0;
      for (size_t i = 0; i < r.fb.rgb.size(); ++i) worst = std::max(worst, std::abs(r.fb.rgb[i] - base.fb.rgb[i]));
      EXPECT_LT(worst, 1e-4f) << t << " spp " << spp;
      EXPECT_EQ(r.stats.counters.backend[kPixelsShaded], base.stats.counters.backend[kPixelsShaded]) << t;
    }
  }
  forceSimdTarget("");
}

// The raster backend records no per-pixel cost: rendering into a framebuffer that holds
// another render's cost (the reference backend's rays per pixel) leaves it all zero, and
// later raster frames, which skip the clear, keep it zero; the coverage debug writes it.
TEST(RasterCost, ChannelZeroAfterAnotherBackend) {
  auto scene = std::make_unique<Scene>(loadSceneFromString(closedScene(
      R"({ "type": "icosphere", "center": [0, 0, -3], "radius": 1, "subdivisions": 2, "material": "m" })"), "t.json"));
  RenderOptions opt = optionsFromScene(*scene);
  opt.threads = 2;
  Framebuffer fb;
  RenderStats stats;
  auto nonZero = [&] {
    size_t n = 0;
    for (uint32_t c : fb.cost) n += c != 0 ? 1 : 0;
    return n;
  };
  Renderer(*scene, opt, createReferenceBackend()).renderFrame(scene->camera, fb, stats);
  ASSERT_GT(nonZero(), 0u);
  EXPECT_FALSE(fb.costZero);
  Renderer raster(*scene, opt, createRasterBackend());
  for (int frame = 0; frame < 2; ++frame) {
    raster.renderFrame(scene->camera, fb, stats);
    EXPECT_EQ(nonZero(), 0u) << "frame " << frame;
    EXPECT_TRUE(fb.costZero);
  }
  Renderer(*scene, opt, createRasterBackend(RasterConfig{.coverageDebug = true})).renderFrame(scene->camera, fb, stats);
  EXPECT_GT(nonZero(), 0u);
  EXPECT_FALSE(fb.costZero);
  raster.renderFrame(scene->camera, fb, stats);
  EXPECT_EQ(nonZero(), 0u);
}

// A floor quad that extends behind the camera: the visible part renders (every pixel below
// the horizon), nothing above it, and a quad entirely behind the eye never shows.
TEST(RasterClip, NearPlaneQuad) {
  const std::string json = R"({ "version": 1,
    "camera": { "eye": [0, 1, 0], "target": [0, 1, -1], "up": [0, 1, 0], "fov_y": 60 },
    "image": { "width": 80, "height": 45, "background": [0, 0, 0] },
    "render": { "shading": "phong", "cull_backfaces": true },
    "lights": [ { "type": "directional", "direction": [0, -1, 0], "shadows": false } ],
    "materials": { "m": { "diffuse": [0.5, 0.5, 0.5] }, "behind": { "diffuse": [1, 0, 0] } },
    "objects": [
      { "type": "quad", "material": "m", "corners": [[-50, 0, 50], [50, 0, 50], [50, 0, -50], [-50, 0, -50]] },
      { "type": "quad", "material": "behind", "corners": [[-1, 0, 3], [1, 0, 3], [1, 2, 3], [-1, 2, 3]] }
    ] })";
  for (const bool cull : {true, false}) {
    const Rendered r = renderJson(json, [&](RenderOptions& o) { o.cull = cull ? CullMode::On : CullMode::Off; });
    EXPECT_GT(r.stats.counters.backend[kTrianglesClipped], 0u);
    for (int y = 0; y < 45; ++y)
      for (int x = 0; x < 80; ++x) {
        const float d = r.fb.depth[size_t(y) * 80 + x];
        const float* c = r.fb.pixel(x, y);
        EXPECT_EQ(c[0], c[2]) << "red quad behind the eye visible at " << x << "," << y;
        // row centre y + 0.5 is below the horizon (22.5) by at least 1: the floor is there,
        // 50 units away at most, i.e. depth at most ~50
        if (y >= 24) {
          EXPECT_TRUE(std::isfinite(d) && d > 0) << x << "," << y;
        }
        if (y <= 21) {
          EXPECT_TRUE(std::isinf(d)) << x << "," << y;
        }
      }
  }
}

// Regression (hard case H10): the near plane used to scale with the scene's diagonal, so a
// huge ground plane under a camera at height 1 was cut at w = 28 (a 2-row band below the
// horizon), and a triangle 1e7 units wide cut everything nearer than w = 224. Coverage must
// match the reference ray caster (double precision) pixel for pixel, apart from a few
// samples exactly on silhouettes.
TEST(RasterClip, HugeGeometryKeepsNearCoverage) {
  const std::string ground = R"({ "version": 1,
    "camera": { "eye": [0, 1, 0], "target": [0, 1, -10], "fov_y": 60 },
    "image": { "width": 96, "height": 54, "background": [0, 0, 0] },
    "render": { "shading": "flat", "cull_backfaces": false },
    "lights": [ { "type": "directional", "direction": [0.2, -1, -0.3], "shadows": false } ],
    "materials": { "m": { "diffuse": [0.5, 0.5, 0.5] } },
    "objects": [ { "type": "triangles", "material": "m",
                   "positions": [[-1e6, 0, -1e6], [1e6, 0, -1e6], [1e6, 0, 1e6], [-1e6, 0, 1e6]],
                   "indices": [[0, 2, 1], [0, 3, 2]] } ] })";
  const std::string wzero = R"({ "version": 1,
    "camera": { "eye": [0, 0, 0], "target": [0, 0, -1], "fov_y": 60 },
    "image": { "width": 96, "height": 54, "background": [0, 0, 0] },
    "render": { "shading": "flat", "cull_backfaces": false },
    "lights": [ { "type": "directional", "direction": [0, 0, -1], "shadows": false } ],
    "materials": { "m": { "diffuse": [0.7, 0.7, 0.7] } },
    "objects": [
      { "type": "triangles", "material": "m", "positions": [[-1, -0.5, 0], [1, -0.2, -3], [-0.3, 0.4, -3]], "indices": [[0, 1, 2]] },
      { "type": "triangles", "material": "m", "positions": [[0.6, 0.1, 1], [0.3, 0.5, -1e-6], [0.9, -0.4, -10]], "indices": [[0, 1, 2]] },
      { "type": "triangles", "material": "m", "positions": [[-1e7, -0.3, -5], [1e7, -0.3, -5], [0, -1e7, -5]], "indices": [[0, 1, 2]] } ] })";
  for (const std::string* json : {&ground, &wzero}) {
    const Rendered ras = renderJson(*json);
    const Rendered ref = renderJson(*json, {}, createReferenceBackend());
    EXPECT_GT(ras.stats.counters.backend[kTrianglesClipped], 0u);
    size_t differ = 0, covered = 0;
    for (size_t i = 0; i < ras.fb.depth.size(); ++i) {
      ASSERT_FALSE(std::isnan(ras.fb.depth[i]));
      covered += std::isfinite(ref.fb.depth[i]) ? 1 : 0;
      differ += std::isfinite(ras.fb.depth[i]) != std::isfinite(ref.fb.depth[i]) ? 1 : 0;
    }
    EXPECT_GT(covered, ras.fb.depth.size() / 3);
    EXPECT_LE(differ, 7u) << "of " << covered << " covered pixels";
  }
}

double psnrAgainstReference(const std::string& sceneFile, ShadingModel model) {
  auto tweak = [&](RenderOptions& o) {
    o.shading = model;
    o.shadingForced = true;
    o.width = 640;
    o.height = 360;
    o.spp = 1;
  };
  auto load = [&] { return std::make_unique<Scene>(loadScene(sceneFile)); };
  const Rendered ras = renderScene(load(), tweak, createRasterBackend());
  const Rendered ref = renderScene(load(), tweak, createReferenceBackend());
  return computeSimpleMetrics(toImage(ref.fb), toImage(ras.fb)).psnr;
}

TEST(RasterAgreement, MatchesReferenceFlat) {
  EXPECT_GE(psnrAgainstReference(TEGEL_SOURCE_DIR "/scenes/shading.json", ShadingModel::Flat), 40.0);
}
TEST(RasterAgreement, MatchesReferenceGouraud) {
  EXPECT_GE(psnrAgainstReference(TEGEL_SOURCE_DIR "/scenes/shading.json", ShadingModel::Gouraud), 40.0);
}
TEST(RasterAgreement, MatchesReferencePhong) {
  EXPECT_GE(psnrAgainstReference(TEGEL_SOURCE_DIR "/scenes/shading.json", ShadingModel::Phong), 40.0);
}

// A crumpled grid of tiny triangles (random heights, so neighbouring triangles have very
// different normals; two materials in a checkerboard): most SIMD groups of the resolve stage hold
// several triangles, whose records are fetched per lane (broadcast per triangle or
// gathered). A lane given a neighbour's vertices, normal or material shades visibly wrong, so nearly
// every pixel must match the reference backend; the few that may not are those whose centre
// lies within the 1/256-pixel snapping of an edge.
TEST(RasterAgreement, DenseCrumpledMeshPerPixel) {
  // 32 vertices a side: cells of ~5 pixels, groups of a few triangles (broadcast records);
  // 64: ~2.4 pixels, groups of many (gathered)
  for (const int n : {32, 64}) {
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> h(0.0, 0.06);
    std::string pos, idx[2];  // the cells of a checkerboard, two meshes and materials
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i)
        pos += (pos.empty() ? "" : ",") + std::string("[") + std::to_string(-1.6 + 3.2 * i / (n - 1)) + "," +
               std::to_string(h(rng)) + "," + std::to_string(-0.9 + 1.8 * j / (n - 1)) + "]";
    for (int j = 0; j + 1 < n; ++j)
      for (int i = 0; i + 1 < n; ++i) {
        const int a = j * n + i, b = a + 1, c = a + n, d = c + 1;
        std::string& o = idx[(i + j) & 1];
        o += (o.empty() ? "" : ",") + ("[" + std::to_string(a) + "," + std::to_string(c) + "," + std::to_string(b) +
                                       "],[" + std::to_string(b) + "," + std::to_string(c) + "," + std::to_string(d) +
                                       "]");
      }
    const std::string json = R"({ "version": 1,
      "camera": { "eye": [0, 3, 0.001], "target": [0, 0, 0], "up": [0, 0, -1], "fov_y": 35 },
      "image": { "width": 160, "height": 90, "background": [0, 0, 0] },
      "render": { "specular": "blinn", "cull_backfaces": true },
      "lights": [ { "type": "directional", "direction": [-0.5, -1, -0.3], "intensity": 1.0, "shadows": false } ],
      "materials": { "m": { "diffuse": [0.8, 0.8, 0.8], "specular": 0.5, "shininess": 20 },
                     "k": { "diffuse": [0.3, 0.6, 0.9], "specular": 0.2, "shininess": 60 } },
      "objects": [ { "type": "triangles", "material": "m", "positions": [)" + pos + R"(], "indices": [)" + idx[0] + R"(] },
                   { "type": "triangles", "material": "k", "positions": [)" + pos + R"(], "indices": [)" + idx[1] + R"(] } ] })";
    for (const ShadingModel model : {ShadingModel::Flat, ShadingModel::Gouraud, ShadingModel::Phong}) {
      auto tweak = [&](RenderOptions& o) {
        o.shading = model;
        o.shadingForced = true;
      };
      const Rendered ras = renderJson(json, tweak);
      const Rendered ref = renderJson(json, tweak, createReferenceBackend());
      size_t covered = 0, wrong = 0;
      for (size_t p = 0; p < ras.fb.depth.size(); ++p) {
        if (!std::isfinite(ref.fb.depth[p])) continue;
        ++covered;
        float d = 0;
        for (int k = 0; k < 3; ++k) d = std::max(d, std::abs(ras.fb.rgb[3 * p + k] - ref.fb.rgb[3 * p + k]));
        wrong += d > 0.01f ? 1 : 0;
      }
      EXPECT_EQ(ras.stats.counters.backend[kTrianglesIn], 2u * (n - 1) * (n - 1));
      EXPECT_GT(covered, ras.fb.depth.size() / 2);
      EXPECT_LE(wrong, covered / 50) << "grid " << n << ", model " << int(model) << ": " << wrong << " of " << covered
                                     << " pixels";
    }
  }
}

// Per-material shading keys (no --shading): the three spheres of shading.json, one model each.
// shading.json draws one sphere per material, flat, Gouraud and Phong: the rasterizer agrees
// with the reference pixel for pixel (at most 0.5% of the pixels off by more than 0.05),
// and a renderer that ignored the keys (every sphere in one model, as --shading forces)
// would not: whichever model it used, two of the three spheres would be wrong.
TEST(RasterAgreement, PerMaterialShadingKeys) {
  auto load = [] { return std::make_unique<Scene>(loadScene(TEGEL_SOURCE_DIR "/scenes/shading.json")); };
  auto small = [](RenderOptions& o) { o.width = 320; o.height = 180; };
  const Rendered ras = renderScene(load(), small, createRasterBackend());
  const Rendered ref = renderScene(load(), small, createReferenceBackend());
  const double off = fractionOff(ref.fb, ras.fb);
  EXPECT_LE(off, kAgreeMaxFraction);
  for (const ShadingModel m : {ShadingModel::Flat, ShadingModel::Gouraud, ShadingModel::Phong}) {
    auto ignoring = [&](RenderOptions& o) { small(o); o.shading = m; o.shadingForced = true; };
    const Rendered one = renderScene(load(), ignoring, createRasterBackend());
    const double offOne = fractionOff(ref.fb, one.fb);
    // the criterion tells them apart by a wide margin
    EXPECT_GT(offOne, 4 * kAgreeMaxFraction) << "keys ignored, model " << int(m);
    std::printf("shading keys: %.4f%% of pixels off with the keys, %.2f%% with every sphere in model %d\n",
                100 * off, 100 * offOne, int(m));
  }
}

// Output is a function of the scene alone: threads, tile size and hierarchical z change
// nothing, at 1 and 4 samples per pixel (bunny: overlapping, tiny and large triangles).
TEST(RasterDeterminism, ThreadsTilesHizBitIdentical) {
  const Scene bunny = loadScene(TEGEL_SOURCE_DIR "/scenes/bunny.json");
  auto load = [&] { return std::make_unique<Scene>(bunny); };
  for (const int spp : {1, 4}) {
    auto base = [&](RenderOptions& o) { o.width = 160; o.height = 90; o.spp = spp; };
    const Rendered a = renderScene(load(), [&](RenderOptions& o) { base(o); o.threads = 1; o.tile = 32; });
    EXPECT_LT(countBackground(a.fb), size_t(160 * 90));
    for (const int tile : {16, 32, 64, 13}) {
      for (const int threads : {1, 2}) {
        const Rendered b = renderScene(load(), [&](RenderOptions& o) {
          base(o);
          o.threads = threads;
          o.tile = tile;
        });
        EXPECT_TRUE(sameImage(a.fb, b.fb)) << "spp " << spp << " tile " << tile << " threads " << threads;
      }
    }
    const Rendered c = renderScene(load(), [&](RenderOptions& o) { base(o); }, createRasterBackend(RasterConfig{.hiz = false}));
    EXPECT_TRUE(sameImage(a.fb, c.fb)) << "hiz off, spp " << spp;
    // the resolve stage's gather-ahead pass (used for meshes beyond the caches) forced on
    RasterConfig ahead;
    ahead.gatherAheadBytes = 0;
    const Rendered g = renderScene(load(), [&](RenderOptions& o) { base(o); }, createRasterBackend(ahead));
    EXPECT_TRUE(sameImage(a.fb, g.fb)) << "gather ahead, spp " << spp;
    for (const ShadingModel m : {ShadingModel::Flat, ShadingModel::Gouraud}) {
      auto shade = [&](RenderOptions& o) { base(o); o.shading = m; o.shadingForced = true; };
      const Rendered x = renderScene(load(), shade);
      const Rendered y = renderScene(load(), shade, createRasterBackend(ahead));
      EXPECT_TRUE(sameImage(x.fb, y.fb)) << "gather ahead, model " << int(m) << ", spp " << spp;
    }
  }
}

// Counters: triangles in, back-face and frustum culls, near-plane clips, hierarchical-z
// rejections, pixels and samples shaded, overdraw; effects the z-buffer cannot simulate.
TEST(RasterStats, Counters) {
  const std::string json = R"({ "version": 1,
    "camera": { "eye": [0, 0, 6], "target": [0, 0, 0], "up": [0, 1, 0], "fov_y": 40 },
    "image": { "width": 96, "height": 54, "background": [0, 0, 0] },
    "render": { "shading": "phong" },
    "lights": [ { "type": "point", "position": [3, 3, 6], "shadows": true } ],
    "materials": { "m": { "diffuse": [0.5, 0.5, 0.5], "specular": 0.3, "shininess": 20, "reflect": 0.5 } },
    "objects": [
      { "type": "icosphere", "center": [0, 0, 0], "radius": 1, "subdivisions": 3, "material": "m" },
      { "type": "icosphere", "center": [0, 0, -3], "radius": 1.5, "subdivisions": 3, "material": "m" },
      { "type": "icosphere", "center": [40, 0, 0], "radius": 1, "subdivisions": 1, "material": "m" }
    ] })";
  const Rendered r = renderJson(json, [](RenderOptions& o) { o.tile = 64; });
  const Counters& c = r.stats.counters;
  EXPECT_EQ(c.backend[kTrianglesIn], 2u * 1280u + 80u);
  // the far-right sphere is off screen: its front faces are frustum-culled, its back faces
  // are culled as back-facing first; about half of each visible sphere faces away
  EXPECT_GE(c.backend[kTrianglesCulledFrustum], 30u);
  EXPECT_LE(c.backend[kTrianglesCulledFrustum], 50u);
  EXPECT_GT(c.backend[kTrianglesCulledBackface], 1100u + 30u);
  EXPECT_LT(c.backend[kTrianglesCulledBackface], 1500u + 50u);
  EXPECT_EQ(c.backend[kTrianglesClipped], 0u);
  EXPECT_GT(c.backend[kTrianglesHizRejected] + c.backend[kBlocksHizRejected], 0u);  // the back sphere hides behind
  size_t visible = 0;
  for (float d : r.fb.depth) visible += std::isfinite(d) ? 1 : 0;
  EXPECT_EQ(c.backend[kPixelsShaded], visible);
  EXPECT_EQ(c.samplesShaded, visible);
  EXPECT_GE(c.backend[kFragments], visible);
  const auto j = r.stats.toJson();
  EXPECT_GE(j["raster"]["overdraw"].get<double>(), 1.0);
  // shadows and reflection are listed as not simulated, with the reason
  ASSERT_EQ(r.stats.effects.dropped.size(), 2u);
  EXPECT_FALSE(r.stats.effects.has(kShadows));
  EXPECT_FALSE(r.stats.effects.has(kReflection));
  EXPECT_NE(r.stats.effects.dropped[0].second.find("local lighting"), std::string::npos);
  EXPECT_EQ(j["extra"]["raster"]["aa_pattern"], "1 sample at the pixel centre");
  // without back-face culling nothing is culled as back-facing, the image is the same
  const Rendered nc = renderJson(json, [](RenderOptions& o) { o.tile = 64; o.cull = CullMode::Off; });
  EXPECT_EQ(nc.stats.counters.backend[kTrianglesCulledBackface], 0u);
  EXPECT_EQ(countBackground(nc.fb), countBackground(r.fb));
}

// 4x rotated grid: edge pixels blend, the pattern and sample counts are reported, and the
// depth-only mode writes the same depth as the full render.
TEST(RasterAntiAlias, RotatedGridAndDepthOnly) {
  const std::string json = R"({ "version": 1,
    "camera": { "eye": [0, 0, 4], "target": [0, 0, 0], "up": [0, 1, 0], "fov_y": 40 },
    "image": { "width": 64, "height": 36, "background": [0, 0, 0] },
    "render": { "shading": "phong", "spp": 4 },
    "lights": [ { "type": "directional", "direction": [0, 0, -1], "shadows": false } ],
    "materials": { "m": { "diffuse": [1, 1, 1] } },
    "objects": [ { "type": "icosphere", "center": [0, 0, 0], "radius": 1, "subdivisions": 3, "material": "m" } ] })";
  const Rendered r = renderJson(json);
  EXPECT_EQ(r.stats.toJson()["extra"]["raster"]["aa_pattern"], "4x rotated grid (D3D standard 4x), box filter");
  size_t partial = 0;
  for (int y = 0; y < 36; ++y)
    for (int x = 0; x < 64; ++x) {
      const float v = r.fb.pixel(x, y)[1];
      partial += (v > 0.02f && v < 0.5f) ? 1 : 0;  // edge pixels: between background and lit
    }
  EXPECT_GT(partial, 20u);
  EXPECT_GT(r.stats.counters.samplesShaded, 3 * r.stats.counters.backend[kPixelsShaded]);
  RasterConfig depthOnly;
  depthOnly.depthOnly = true;
  const Rendered d = renderJson(json, {}, createRasterBackend(depthOnly));
  // the same samples are covered; depth-only writes 1/q of the rasterizer, the full render
  // the exact ray-triangle distance: equal to float rounding
  ASSERT_EQ(d.fb.depth.size(), r.fb.depth.size());
  for (size_t i = 0; i < d.fb.depth.size(); ++i) {
    ASSERT_EQ(std::isinf(d.fb.depth[i]), std::isinf(r.fb.depth[i])) << i;
    if (!std::isinf(d.fb.depth[i])) {
      EXPECT_NEAR(d.fb.depth[i], r.fb.depth[i], 1e-3 * r.fb.depth[i]) << i;
    }
  }
  EXPECT_EQ(d.stats.counters.samplesShaded, 0u);
}

// Depth-only at one sample per pixel (the block-wise output of raster_simd.cpp's
// DepthTileImpl: +inf for blocks never drawn, 1/q for the rest): the same covered pixels as
// the full render, the same depth up to float rounding, and bit-identical for every tile
// size and thread count, on an image whose size is a multiple of neither 8 nor the tile.
TEST(RasterDepthOnly, SingleSampleMatchesFullRenderForEveryTile) {
  const std::string json = R"({ "version": 1,
    "camera": { "eye": [0.3, 1.2, 4], "target": [0, 0.2, 0], "up": [0, 1, 0], "fov_y": 40 },
    "image": { "width": 93, "height": 61, "background": [0, 0, 0] },
    "render": { "shading": "phong", "spp": 1 },
    "lights": [ { "type": "directional", "direction": [0, -1, -1], "shadows": false } ],
    "materials": { "m": { "diffuse": [1, 1, 1] } },
    "objects": [ { "type": "icosphere", "center": [0, 0.5, 0], "radius": 1, "subdivisions": 3, "material": "m" },
                 { "type": "quad", "material": "m", "corners": [[-3, -0.5, -3], [-3, -0.5, 1], [3, -0.5, 1], [3, -0.5, -3]] } ] })";
  const Rendered full = renderJson(json);
  RasterConfig depthOnly;
  depthOnly.depthOnly = true;
  const Rendered base = renderJson(json, {}, createRasterBackend(depthOnly));
  size_t finite = 0, inf = 0;
  for (size_t i = 0; i < base.fb.depth.size(); ++i) {
    ASSERT_EQ(std::isinf(base.fb.depth[i]), std::isinf(full.fb.depth[i])) << i;
    if (std::isinf(base.fb.depth[i])) {
      ++inf;
    } else {
      ++finite;
      EXPECT_NEAR(base.fb.depth[i], full.fb.depth[i], 1e-3 * full.fb.depth[i]) << i;
    }
  }
  EXPECT_GT(finite, 1000u);  // sphere and floor
  EXPECT_GT(inf, 500u);      // background above the horizon
  for (const int tile : {8, 16, 32, 64})
    for (const int threads : {1, 2}) {
      const Rendered r = renderJson(
          json, [&](RenderOptions& o) { o.tile = tile; o.threads = threads; }, createRasterBackend(depthOnly));
      EXPECT_EQ(r.fb.depth, base.fb.depth) << "tile " << tile << " threads " << threads;
    }
}

}  // namespace
}  // namespace tegel

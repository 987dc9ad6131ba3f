// H9-H13 (docs/hard-cases.md): rasterizer hard cases, through the
// public Renderer with the coverage_debug knob (per-pixel fragment counts in
// Framebuffer::cost), the hiz knob, and the ray backend as the exact reference.
//  - H9 fill rule: the Direct3D example covers 15 and 10 pixels; seeded random
//    triangulations of the screen (vertices at random, on pixel centres and on pixel edges)
//    cover every pixel exactly once.
//  - H10 near plane and guard band: a 2e6-unit ground plane under and behind a camera at
//    height 1 covers nothing above the horizon and matches the ray tracer's coverage;
//    triangles through w = 0, w < 0 and 1e8 px off screen give no NaN and match too.
//  - H11 depth precision (q = 1/w in float, "reversed-Z" with an infinite far plane):
//    parallel plane pairs at 1..1e4 with relative gaps 1e-3..1e-5: the front plane wins
//    everywhere; coplanar duplicates resolve to the first-drawn, identically across runs,
//    threads and tile sizes.
//  - H12 hierarchical z: Sponza from seeded cameras, bit-identical with hiz on and off,
//    with blocks rejected > 0.
//  - H13 perspective-correct interpolation: a Phong quad with strongly varying normals at
//    80 degrees: raster colour (Lambert of the interpolated normal) and depth equal the ray
//    tracer's exact values at pixel centres to 1e-4 on pixels not adjacent to an edge; a UV
//    field (carried as Gouraud vertex colours, the scene format has no UVs) equals the exact
//    UV of the pixel ray's plane hit to 1e-4 in raster and ray.
#include "hard_case_util.h"
#include "raster/raster_backend.h"

namespace tegel {
namespace {

constexpr int kW = 64, kH = 48;

// Scene whose z = 0 plane maps raster points (x, y) to world points (unproject()).
struct ScreenPlane {
  Camera cam;
  CameraFrame frame;
  ScreenPlane(int w, int h) {
    cam.eye = Vec3(0, 0, 4);
    cam.target = Vec3(0, 0, 0);
    cam.fovY = 50;
    frame = CameraFrame::make(cam, w, h);
  }
  Vec3 unproject(double x, double y) const {
    const Vec3 d = frame.rayDirection(x, y);
    return frame.eye + (-frame.eye.z / d.z) * d;
  }
  std::string scene(const std::vector<std::array<double, 2>>& pts, const std::vector<std::array<uint32_t, 3>>& tris,
                    int w, int h) const {
    Mesh m;
    for (const auto& p : pts) m.positions.push_back(unproject(p[0], p[1]));
    m.indices = tris;
    return R"({ "version": 1,
      "camera": { "eye": [0, 0, 4], "target": [0, 0, 0], "fov_y": 50 },
      "image": { "width": )" + std::to_string(w) + R"(, "height": )" + std::to_string(h) + R"(, "background": [0, 0, 0] },
      "render": { "shading": "flat", "cull_backfaces": false },
      "lights": [ { "type": "directional", "direction": [0, 0, -1], "shadows": false } ],
      "materials": { "m": { "diffuse": [0.5, 0.5, 0.5] } },
      "objects": [ )" + hc::trianglesJson(m, "m", false) + " ] }";
  }
};

size_t covered(const Framebuffer& fb) {
  size_t n = 0;
  for (uint32_t c : fb.cost) n += c;
  return n;
}

TEST(H9FillRule, Direct3DExampleCovers15And10) {
  const ScreenPlane sp(16, 16);
  const std::vector<std::array<double, 2>> pts = {{0, 0}, {5, 0}, {5, 5}, {0, 5}};
  const auto coverage = [](const RenderOptions&) {};
  (void)coverage;
  hc::forEachConfig([&](const hc::Config& c) {
    auto count = [&](const std::vector<std::array<uint32_t, 3>>& tris) {
      const Scene s = hc::sceneFromJson(sp.scene(pts, tris, 16, 16));
      const hc::Rendered r = hc::render(s, "raster", c.threads, [](RenderOptions& o) { o.knobs["coverage_debug"] = 1; });
      HC_EXPECT_FINITE(r.fb);
      for (uint32_t v : r.fb.cost) EXPECT_LE(v, 1u);
      return covered(r.fb);
    };
    EXPECT_EQ(count({{0, 1, 2}}), 15u);
    EXPECT_EQ(count({{3, 0, 2}}), 10u);
    EXPECT_EQ(count({{0, 1, 2}, {3, 0, 2}}), 25u);
  });
  std::printf("[measured] H9 Direct3D example: 15 + 10 = 25 pixels, every config\n");
}

// A jittered grid of (n+1)^2 points over [-3, W+3] x [-3, H+3], each cell split along a
// random diagonal; a third of the points snapped to pixel centres, a third to pixel corners
// or edges.
void triangulation(uint32_t seed, std::vector<std::array<double, 2>>& pts, std::vector<std::array<uint32_t, 3>>& tris) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-0.2, 0.2);  // small enough that no cell folds
  const int n = 6 + int(rng() % 6);
  pts.clear();
  tris.clear();
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) {
      double x = -3 + (kW + 6) * double(i) / n, y = -3 + (kH + 6) * double(j) / n;
      if (i > 0 && i < n) x += u(rng) * (kW + 6) / n;
      if (j > 0 && j < n) y += u(rng) * (kH + 6) / n;
      const int mode = int(rng() % 3);
      if (mode == 1) { x = std::floor(x) + 0.5; y = std::floor(y) + 0.5; }
      if (mode == 2) { x = std::round(x); y = std::floor(y) + (rng() % 2 ? 0.5 : 0.0); }
      pts.push_back({x, y});
    }
  auto at = [&](int i, int j) { return uint32_t(j * (n + 1) + i); };
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      if (rng() % 2) {
        tris.push_back({at(i, j), at(i + 1, j), at(i + 1, j + 1)});
        tris.push_back({at(i, j), at(i + 1, j + 1), at(i, j + 1)});
      } else {
        tris.push_back({at(i, j), at(i + 1, j), at(i, j + 1)});
        tris.push_back({at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)});
      }
    }
}

TEST(H9FillRule, RandomTriangulationsCoverEveryPixelOnce) {
  const ScreenPlane sp(kW, kH);
  size_t seeds = 0, badPixels = 0;
  auto run = [&](uint32_t seed, int threads) {
    std::vector<std::array<double, 2>> pts;
    std::vector<std::array<uint32_t, 3>> tris;
    triangulation(seed, pts, tris);
    const Scene s = hc::sceneFromJson(sp.scene(pts, tris, kW, kH));
    const hc::Rendered r = hc::render(s, "raster", threads, [](RenderOptions& o) {
      o.knobs["coverage_debug"] = 1;
      o.tile = 16;
    });
    size_t bad = 0;
    for (uint32_t v : r.fb.cost) bad += v != 1 ? 1 : 0;
    EXPECT_EQ(bad, 0u) << "seed " << seed;
    HC_EXPECT_FINITE(r.fb);
    ++seeds;
    badPixels += bad;
  };
  const uint32_t n = uint32_t(hc::scaled(1000, 1000));
  for (uint32_t seed = 0; seed < n; ++seed) run(seed, 2);
  hc::forEachConfig([&](const hc::Config& c) {
    for (uint32_t seed = 0; seed < uint32_t(hc::scaled(20, 200)); ++seed) run(5000 + seed, c.threads);
  });
  std::printf("[measured] H9 %zu random triangulations of %dx%d: %zu pixels not covered exactly once\n", seeds, kW, kH,
              badPixels);
}

// Coverage of the raster backend against the ray backend's primary visibility.
struct CoverageDiff {
  size_t differ = 0, total = 0, rasterAboveHorizon = 0;
};
CoverageDiff coverageVsRay(const Scene& s, int threads) {
  const hc::Rendered ras = hc::render(s, "raster", threads);
  const hc::Rendered ray = hc::render(s, "ray", threads);
  HC_EXPECT_FINITE(ras.fb);
  HC_EXPECT_FINITE(ray.fb);
  CoverageDiff d;
  d.total = ras.fb.depth.size();
  for (size_t i = 0; i < d.total; ++i)
    d.differ += std::isfinite(ras.fb.depth[i]) != std::isfinite(ray.fb.depth[i]) ? 1 : 0;
  return d;
}

TEST(H10NearPlane, HugeGroundPlaneNothingAboveHorizon) {
  const Scene s = hc::sceneFromJson(R"({ "version": 1,
    "camera": { "eye": [0, 1, 0], "target": [0, 1, -10], "fov_y": 60 },
    "image": { "width": 96, "height": 54, "background": [0, 0, 0] },
    "render": { "shading": "phong", "cull_backfaces": false, "max_depth": 0 },
    "lights": [ { "type": "directional", "direction": [0.2, -1, -0.3], "shadows": false } ],
    "materials": { "m": { "diffuse": { "checker": { "a": [0.9, 0.9, 0.9], "b": [0.2, 0.2, 0.2], "scale": 1 } } } },
    "objects": [ { "type": "triangles", "material": "m",
                   "positions": [[-1e6, 0, -1e6], [1e6, 0, -1e6], [1e6, 0, 1e6], [-1e6, 0, 1e6]],
                   "indices": [[0, 2, 1], [0, 3, 2]] } ] })");
  hc::forEachConfig([&](const hc::Config& c) {
    const hc::Rendered r = hc::render(s, "raster", c.threads);
    HC_EXPECT_FINITE(r.fb);
    const int W = r.fb.width, H = r.fb.height;
    size_t above = 0, belowMissing = 0;
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        const bool cov = std::isfinite(r.fb.depth[size_t(y) * W + x]);
        if (y + 0.5 < H / 2.0) above += cov ? 1 : 0;   // ray direction points above the horizon
        else belowMissing += cov ? 0 : 1;
      }
    EXPECT_EQ(above, 0u);
    EXPECT_EQ(belowMissing, 0u) << "the horizon row (analytic: y = H/2) must be the first covered row";
    const CoverageDiff d = coverageVsRay(s, c.threads);
    EXPECT_LE(d.differ, d.total / 1000);
    std::printf("[measured] H10 ground plane %s: %zu pixels above the horizon, %zu missing below, %zu/%zu differ from ray\n",
                c.str().c_str(), above, belowMissing, d.differ, d.total);
  });
}

TEST(H10NearPlane, TrianglesThroughWZeroBehindAndFarOffScreen) {
  // camera at the origin looking down -z: w = -z. Vertices at w = 0 exactly, w = -1 (behind),
  // w = 1e-6, and a triangle spanning 1e8 px
  const Scene s = hc::sceneFromJson(R"({ "version": 1,
    "camera": { "eye": [0, 0, 0], "target": [0, 0, -1], "fov_y": 60 },
    "image": { "width": 96, "height": 54, "background": [0, 0, 0] },
    "render": { "shading": "phong", "cull_backfaces": false, "max_depth": 0 },
    "lights": [ { "type": "directional", "direction": [0, 0, -1], "shadows": false } ],
    "materials": { "m": { "diffuse": [0.7, 0.7, 0.7] } },
    "objects": [
      { "type": "triangles", "material": "m", "positions": [[-1, -0.5, 0], [1, -0.2, -3], [-0.3, 0.4, -3]], "indices": [[0, 1, 2]] },
      { "type": "triangles", "material": "m", "positions": [[0.6, 0.1, 1], [0.3, 0.5, -1e-6], [0.9, -0.4, -10]], "indices": [[0, 1, 2]] },
      { "type": "triangles", "material": "m", "positions": [[-1e7, -0.3, -5], [1e7, -0.3, -5], [0, -1e7, -5]], "indices": [[0, 1, 2]] } ] })");
  hc::forEachConfig([&](const hc::Config& c) {
    const CoverageDiff d = coverageVsRay(s, c.threads);
    EXPECT_LE(d.differ, d.total / 1000 + 2);
    std::printf("[measured] H10 w=0 / w<0 / 1e8 px triangles %s: %zu/%zu pixels differ from ray\n", c.str().c_str(),
                d.differ, d.total);
  });
}

// The bundled bunny scene (large floor quad under the bunny): the raster depth must agree
// with the ray tracer's wherever both see geometry.
TEST(H10NearPlane, BunnySceneDepthMatchesRay) {
  Scene s = loadScene(std::string(TEGEL_SOURCE_DIR) + "/scenes/bunny.json");
  auto opt = [](RenderOptions& o) { o.width = 160; o.height = 90; };
  const hc::Rendered ras = hc::render(s, "raster", 2, opt);
  const hc::Rendered ray = hc::render(s, "ray", 2, opt);
  HC_EXPECT_FINITE(ras.fb);
  size_t both = 0, differ = 0;
  for (size_t i = 0; i < ras.fb.depth.size(); ++i) {
    const float a = ras.fb.depth[i], b = ray.fb.depth[i];
    if (!std::isfinite(a) || !std::isfinite(b)) continue;
    ++both;
    differ += std::fabs(a - b) > 1e-3f * b ? 1 : 0;
  }
  std::printf("[measured] H10 bunny.json: %zu of %zu pixels with raster depth != ray depth (> 1e-3 rel)\n", differ, both);
  EXPECT_LE(differ, both / 1000 + 5);
}

std::string planePairs(double z, double gap, bool backFirst) {
  // front (red) at distance z, back (green) at z + gap, both filling the view
  auto quad = [](double d, const char* mat) {
    const double e = d;  // half extent = distance: 90 degrees covered
    return R"({ "type": "triangles", "material": ")" + std::string(mat) + R"(", "positions": [[)" + hc::num(-e) + ", " + hc::num(-e) +
           ", " + hc::num(-d) + "], [" + hc::num(e) + ", " + hc::num(-e) + ", " + hc::num(-d) + "], [" + hc::num(e) + ", " +
           hc::num(e) + ", " + hc::num(-d) + "], [" + hc::num(-e) + ", " + hc::num(e) + ", " + hc::num(-d) +
           R"(]], "indices": [[0, 1, 2], [0, 2, 3]] })";
  };
  const std::string front = quad(z, "red"), back = quad(z + gap, "green");
  return R"({ "version": 1,
    "camera": { "eye": [0, 0, 0], "target": [0.01, 0.02, -1], "fov_y": 40 },
    "image": { "width": 64, "height": 36, "background": [0, 0, 1] },
    "render": { "shading": "flat", "cull_backfaces": false, "max_depth": 0 },
    "ambient": 1,
    "lights": [],
    "materials": { "red": { "diffuse": [1, 0, 0] }, "green": { "diffuse": [0, 1, 0] } },
    "objects": [ )" + (backFirst ? back + ", " + front : front + ", " + back) + " ] }";
}

TEST(H11DepthPrecision, FrontPlaneWinsAtEveryDistanceAndGap) {
  size_t worst = 0;
  for (const double z : {1.0, 10.0, 100.0, 1000.0, 10000.0})
    for (const double rel : {1e-3, 1e-4, 1e-5})
      for (const bool backFirst : {true, false}) {
        const Scene s = hc::sceneFromJson(planePairs(z, rel * z, backFirst));
        for (std::string b : {"raster", "ray"}) {
          hc::forEachConfig([&](const hc::Config& c) {
            const hc::Rendered r = hc::render(s, b, c.threads);
            HC_EXPECT_FINITE(r.fb);
            size_t wrong = 0;
            for (size_t i = 0; i < r.fb.depth.size(); ++i) wrong += r.fb.rgb[3 * i] < 0.5f ? 1 : 0;
            EXPECT_EQ(wrong, 0u) << b.c_str() << " z " << z << " gap " << rel;
            worst = std::max(worst, wrong);
          }, z == 10000.0 && rel == 1e-5);
        }
      }
  std::printf("[measured] H11 plane pairs z = 1..1e4, gaps 1e-3..1e-5 relative, raster + ray: max %zu pixels where the back "
              "plane wins\n", worst);
}

TEST(H11DepthPrecision, CoplanarDuplicatesResolveIdentically) {
  // the same plane twice (red drawn first): first-drawn wins everywhere, bit-identically
  const Scene s = hc::sceneFromJson(planePairs(37.0, 0.0, false));
  const hc::Rendered ref = hc::render(s, "raster", 1, [](RenderOptions& o) { o.tile = 32; });
  size_t red = 0;
  for (size_t i = 0; i < ref.fb.depth.size(); ++i) red += ref.fb.rgb[3 * i] > 0.5f ? 1 : 0;
  EXPECT_EQ(red, ref.fb.depth.size()) << "first-drawn must win coplanar ties";
  int runs = 0;
  hc::forEachConfig([&](const hc::Config& c) {
    for (const int tile : {8, 16, 32, 64})
      for (int rep = 0; rep < (tile == 16 ? 10 : 1); ++rep) {
        const hc::Rendered r = hc::render(s, "raster", c.threads, [&](RenderOptions& o) { o.tile = tile; });
        EXPECT_TRUE(hc::sameImage(r.fb, ref.fb)) << "tile " << tile;
        ++runs;
      }
  });
  std::printf("[measured] H11 coplanar duplicates: %zu/%zu pixels first-drawn, %d renders bit-identical\n", red,
              ref.fb.depth.size(), runs);
}

TEST(H12HierarchicalZ, SponzaBitIdenticalWithAndWithoutHiz) {
  const Scene s = hc::sceneFromJson(R"({ "version": 1,
    "camera": { "eye": [-10, 2, 0], "target": [10, 4, 0], "fov_y": 60 },
    "image": { "width": 160, "height": 90 },
    "render": { "shading": "phong", "max_depth": 0 },
    "lights": [ { "type": "directional", "direction": [0.3, -1, 0.2], "shadows": false } ],
    "materials": { "m": { "diffuse": [0.7, 0.7, 0.7] } },
    "objects": [ { "type": "mesh", "file": "sponza.obj", "material": "m" } ] })");
  std::mt19937 rng(41);
  std::uniform_real_distribution<double> ux(-14, 14), uy(0.5, 12), uz(-5, 5);
  const int views = int(hc::scaled(8, 100));
  uint64_t rejected = 0, tested = 0;
  for (int v = 0; v < views; ++v) {
    Camera cam = s.camera;
    cam.eye = Vec3(ux(rng), uy(rng), uz(rng));
    cam.target = Vec3(ux(rng), uy(rng), uz(rng));
    hc::forEachConfig([&](const hc::Config& c) {
      const hc::Rendered on = hc::render(s, "raster", c.threads, [](RenderOptions& o) { o.knobs["hiz"] = 1; }, &cam);
      const hc::Rendered off = hc::render(s, "raster", c.threads, [](RenderOptions& o) { o.knobs["hiz"] = 0; }, &cam);
      HC_EXPECT_FINITE(on.fb);
      EXPECT_TRUE(hc::sameImage(on.fb, off.fb)) << "view " << v;
      rejected += on.stats.counters.backend[kBlocksHizRejected] + on.stats.counters.backend[kTrianglesHizRejected];
      tested += on.stats.counters.backend[kBlocksTested];
    }, v == 0);
  }
  EXPECT_GT(rejected, 0u) << "hierarchical z never rejected anything: the test is vacuous";
  std::printf("[measured] H12 Sponza %d views: bit-identical with hiz on/off; %llu rejections (%llu blocks tested)\n", views,
              (unsigned long long)rejected, (unsigned long long)tested);
}


// Pixel (x, y) of a W-wide image and its 8 neighbours all satisfy ok(index): away from
// silhouettes, where two renderers may legitimately disagree on which surface a pixel sees.
template <class Ok>
bool interiorPixel(int W, int x, int y, const Ok& ok) {
  for (int dy = -1; dy <= 1; ++dy)
    for (int dx = -1; dx <= 1; ++dx)
      if (!ok(size_t(y + dy) * W + x + dx)) return false;
  return true;
}

TEST(H13PerspectiveCorrect, PhongQuadAt80DegreesMatchesRayTracer) {
  // a 2-triangle quad in the y = 0 plane, seen at 80 degrees incidence, with strongly
  // varying vertex normals; Lambert only (ambient 0, directional light), so the colour is
  // the interpolated, renormalised normal's n.l
  const double a = 10 * M_PI / 180;  // elevation of the view ray above the plane
  const std::string json = R"({ "version": 1,
    "camera": { "eye": [0, )" + hc::num(3 * std::sin(a)) + ", " + hc::num(3 * std::cos(a)) + R"(], "target": [0, 0, 0], "fov_y": 30 },
    "image": { "width": 96, "height": 54, "background": [0, 0, 0] },
    "render": { "shading": "phong", "cull_backfaces": false, "max_depth": 0 },
    "ambient": 0,
    "lights": [ { "type": "directional", "direction": [-0.3, -1, -0.4], "shadows": false } ],
    "materials": { "m": { "diffuse": [1, 1, 1] } },
    "objects": [ { "type": "triangles", "material": "m",
      "positions": [[-2, 0, -6], [2, 0, -6], [2, 0, 2], [-2, 0, 2]],
      "normals": [[0.8, 0.6, 0], [0, 0.6, -0.8], [-0.6, 0.8, 0], [0.2, 0.9, 0.4]],
      "indices": [[0, 2, 1], [0, 3, 2]] } ] })";
  const Scene s = hc::sceneFromJson(json);
  const hc::Rendered ray = hc::render(s, "ray", 2);
  hc::forEachConfig([&](const hc::Config& c) {
    const hc::Rendered ras = hc::render(s, "raster", c.threads);
    HC_EXPECT_FINITE(ras.fb);
    const int W = ras.fb.width, H = ras.fb.height;
    double maxColour = 0, maxDepth = 0;
    size_t judged = 0;
    for (int y = 1; y < H - 1; ++y)
      for (int x = 1; x < W - 1; ++x) {
        if (!interiorPixel(W, x, y, [&](size_t j) {
              return std::isfinite(ras.fb.depth[j]) && std::isfinite(ray.fb.depth[j]);
            }))
          continue;
        ++judged;
        const size_t i = size_t(y) * W + x;
        maxColour = std::max(maxColour, double(std::fabs(ras.fb.rgb[3 * i] - ray.fb.rgb[3 * i])));
        maxDepth = std::max(maxDepth, double(std::fabs(ras.fb.depth[i] - ray.fb.depth[i]) / ray.fb.depth[i]));
      }
    EXPECT_GT(judged, size_t(W * H / 4));
    EXPECT_LE(maxColour, 1e-4);
    EXPECT_LE(maxDepth, 1e-4);
    std::printf("[measured] H13 quad at 80 deg %s: %zu interior pixels, max |raster - ray| colour %.2g, depth %.2g rel\n",
                c.str().c_str(), judged, maxColour, maxDepth);
  });
}

// UVs: the scene format has none, so a Gouraud quad carries them as vertex colours. Three
// directional lights, red, green and blue, along an orthonormal frame (l_R, l_G, l_B) with
// l_B toward the eye; vertex k of the rectangle has UV (u_k, v_k) and the unit normal
// n_k = 0.3 u_k l_R + 0.3 v_k l_G + w_k l_B, so its Lambert colour is exactly
// (0.3 u_k, 0.3 v_k, w_k) (ambient 0, no specular; every n_k faces its vertex's eye vector,
// so two-sided lighting flips none). Gouraud interpolates these colours with the resolve
// stage's barycentrics, so red / 0.3 and green / 0.3 are the interpolated UV. On a rectangle
// UV is affine in world space: the exact value at a pixel centre is the UV of the point where
// the pixel's ray (double) meets the plane. Raster and ray must match it to 1e-4; affine
// screen-space interpolation (computed here for comparison) would miss by far more.
TEST(H13PerspectiveCorrect, UvAsGouraudColoursAt80DegreesMatchExactValues) {
  const double a = 10 * M_PI / 180;
  const Vec3 eye(0, 3 * std::sin(a), 3 * std::cos(a));
  const std::array<Vec3, 4> P = {Vec3(-2, 0, -6), Vec3(2, 0, -6), Vec3(2, 0, 2), Vec3(-2, 0, 2)};
  const std::array<std::array<double, 2>, 4> uv = {{{0, 0}, {1, 0}, {1, 1}, {0, 1}}};
  auto uvAt = [](const Vec3& p) { return std::array<double, 2>{(p.x + 2) / 4, (p.z + 6) / 8}; };
  const Vec3 lB = glm::normalize(eye - Vec3(0, 0, -2));
  const Vec3 lR = glm::normalize(glm::cross(Vec3(0, 1, 0), lB));
  const Vec3 lG = glm::cross(lB, lR);
  Mesh m;
  for (int k = 0; k < 4; ++k) {
    const double u = 0.3 * uv[k][0], v = 0.3 * uv[k][1];
    const Vec3 n = u * lR + v * lG + std::sqrt(1 - u * u - v * v) * lB;
    ASSERT_GT(glm::dot(n, eye - P[k]), 0.0) << "vertex " << k << " would be flipped";
    m.positions.push_back(P[k]);
    m.normals.push_back(n);
  }
  m.indices = {{0, 2, 1}, {0, 3, 2}};
  const std::string json = R"({ "version": 1,
    "camera": { "eye": )" + hc::vec(eye) + R"(, "target": [0, 0, 0], "fov_y": 30 },
    "image": { "width": 96, "height": 54, "background": [0, 0, 0] },
    "render": { "shading": "gouraud", "cull_backfaces": false, "max_depth": 0 },
    "ambient": 0,
    "lights": [ { "type": "directional", "direction": )" + hc::vec(-lR) + R"(, "color": [1, 0, 0], "shadows": false },
                { "type": "directional", "direction": )" + hc::vec(-lG) + R"(, "color": [0, 1, 0], "shadows": false },
                { "type": "directional", "direction": )" + hc::vec(-lB) + R"(, "color": [0, 0, 1], "shadows": false } ],
    "materials": { "m": { "diffuse": [1, 1, 1], "specular": 0 } },
    "objects": [ )" + hc::trianglesJson(m, "m", true) + " ] }";
  const Scene s = hc::sceneFromJson(json);
  const CameraFrame cam = CameraFrame::make(s.camera, s.image.width, s.image.height);
  const int W = cam.width, H = cam.height;
  // exact UV per pixel centre (NaN off the quad), and affine screen-space interpolation
  std::vector<std::array<double, 2>> exact(size_t(W) * H, {NAN, NAN}), affine = exact;
  std::array<std::array<double, 2>, 4> scr;  // projected corners
  for (int k = 0; k < 4; ++k) {
    double depth;
    ASSERT_TRUE(cam.project(P[k], scr[k][0], scr[k][1], depth));
  }
  double affineErr = 0;
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const Vec3 d = cam.rayDirection(x + 0.5, y + 0.5);
      if (d.y >= 0) continue;
      const Vec3 p = cam.eye + (-cam.eye.y / d.y) * d;
      if (p.x < -2 || p.x > 2 || p.z < -6 || p.z > 2) continue;
      const size_t i = size_t(y) * W + x;
      exact[i] = uvAt(p);
      // affine: screen-space barycentrics in whichever triangle holds the pixel centre
      for (const auto& t : m.indices) {
        const auto &A = scr[t[0]], &B = scr[t[1]], &C = scr[t[2]];
        const double px = x + 0.5, py = y + 0.5;
        const double area = (B[0] - A[0]) * (C[1] - A[1]) - (B[1] - A[1]) * (C[0] - A[0]);
        const double l1 = ((px - A[0]) * (C[1] - A[1]) - (py - A[1]) * (C[0] - A[0])) / area;
        const double l2 = ((B[0] - A[0]) * (py - A[1]) - (B[1] - A[1]) * (px - A[0])) / area;
        const double l0 = 1 - l1 - l2;
        if (l0 < 0 || l1 < 0 || l2 < 0) continue;
        for (int k = 0; k < 2; ++k) {
          affine[i][k] = l0 * uv[t[0]][k] + l1 * uv[t[1]][k] + l2 * uv[t[2]][k];
          affineErr = std::max(affineErr, std::fabs(affine[i][k] - exact[i][k]));
        }
        break;
      }
    }
  EXPECT_GT(affineErr, 0.05) << "affine interpolation would pass too: the scene does not test perspective correction";
  const hc::Rendered ray = hc::render(s, "ray", 2);
  double worstRas = 0, worstRay = 0;
  size_t judgedMin = SIZE_MAX;
  hc::forEachConfig([&](const hc::Config& c) {
    const hc::Rendered ras = hc::render(s, "raster", c.threads);
    HC_EXPECT_FINITE(ras.fb);
    double maxRas = 0, maxRay = 0;
    size_t judged = 0;
    for (int y = 1; y < H - 1; ++y)
      for (int x = 1; x < W - 1; ++x) {
        if (!interiorPixel(W, x, y, [&](size_t j) {
              return std::isfinite(ras.fb.depth[j]) && std::isfinite(ray.fb.depth[j]) && !std::isnan(exact[j][0]);
            }))
          continue;
        ++judged;
        const size_t i = size_t(y) * W + x;
        for (int k = 0; k < 2; ++k) {
          maxRas = std::max(maxRas, std::fabs(ras.fb.rgb[3 * i + k] / 0.3 - exact[i][k]));
          maxRay = std::max(maxRay, std::fabs(ray.fb.rgb[3 * i + k] / 0.3 - exact[i][k]));
        }
      }
    EXPECT_GT(judged, size_t(W * H / 4));
    EXPECT_LE(maxRas, 1e-4) << "raster UV";
    EXPECT_LE(maxRay, 1e-4) << "ray UV";
    worstRas = std::max(worstRas, maxRas);
    worstRay = std::max(worstRay, maxRay);
    judgedMin = std::min(judgedMin, judged);
  });
  std::printf("[measured] H13 UV (Gouraud colours) at 80 deg, every config: %zu interior pixels, max |uv - exact| raster %.2g, "
              "ray %.2g (affine screen-space interpolation: %.2g)\n", judgedMin, worstRas, worstRay, affineErr);
}

}  // namespace
}  // namespace tegel

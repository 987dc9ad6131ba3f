// Determinism (docs/architecture.md "Invariants": bit-identical for any --threads and --tile;
// docs/hard-cases.md H17): every backend renders the same bits with 1 and 2 threads, tiles of
// 8/32/64 pixels (partial tiles at the borders), row-major or Morton order, and on a
// second run. The scene turns on every effect, with spp 2 so the per-pixel jitter is
// covered. Every backend runs: one whose factory throws fails the tests.
#include "cli/backends.h"
#include "core/render.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>

namespace tegel {
namespace {

// 100x60: not a multiple of 8, 32 or 64 in either direction, so every tile size has
// partial border tiles.
const char* kScene = R"({ "version": 1,
  "camera": { "eye": [0, 1.6, 5], "target": [0, 0.7, 0], "up": [0, 1, 0], "fov_y": 45 },
  "image": { "width": 100, "height": 60, "background": [0.2, 0.3, 0.5] },
  "render": { "shading": "phong", "specular": "blinn", "max_depth": 4, "spp": 2 },
  "ambient": 0.1,
  "lights": [ { "type": "point", "position": [2, 5, 3], "intensity": 0.9 },
              { "type": "directional", "direction": [-1, -1, -0.5], "intensity": 0.3, "shadows": false } ],
  "materials": {
    "floor":  { "diffuse": { "checker": { "a": [0.9, 0.9, 0.9], "b": [0.2, 0.2, 0.7], "scale": 0.5 } } },
    "mirror": { "diffuse": [0.05, 0.05, 0.05], "specular": 0.8, "shininess": 100, "reflect": 0.8 },
    "glass":  { "diffuse": [0, 0, 0], "specular": 1.0, "shininess": 200, "transmit": 0.9, "ior": 1.5 },
    "flat":   { "diffuse": [0.8, 0.5, 0.2], "specular": 0.3, "shininess": 20, "shading": "flat" },
    "gouraud": { "diffuse": [0.3, 0.8, 0.3], "specular": 0.3, "shininess": 20, "shading": "gouraud" }
  },
  "objects": [
    { "type": "quad", "corners": [[-6, 0, -6], [-6, 0, 6], [6, 0, 6], [6, 0, -6]], "material": "floor" },
    { "type": "sphere", "center": [-1.1, 0.8, -0.5], "radius": 0.8, "material": "mirror" },
    { "type": "sphere", "center": [0.6, 0.6, 0.8], "radius": 0.6, "material": "glass" },
    { "type": "icosphere", "center": [1.8, 0.5, -0.6], "radius": 0.5, "subdivisions": 2, "material": "gouraud" },
    { "type": "box", "min": [-0.4, 0, -2], "max": [0.4, 1.2, -1.4], "material": "flat",
      "transform": { "rotate_deg": [0, 30, 0] } }
  ] })";

struct Frame {
  Framebuffer fb;
  RenderStats stats;
};

// Renders kScene with the given threads/tile/order.
// `reuse`: render into this framebuffer's storage (contents and all) instead of a new one.
Frame renderWith(const Scene& scene, const std::string& backend, int threads, int tile,
                 TileOrder order = TileOrder::RowMajor, Framebuffer* reuse = nullptr) {
  RenderOptions opt = optionsFromScene(scene);
  opt.backend = parseBackend(backend, "test");
  opt.threads = threads;
  opt.tile = tile;
  opt.tileOrder = order;
  Renderer r(scene, opt, createBackend(opt.backend));
  Frame f;
  if (reuse) f.fb = *reuse;
  r.renderFrame(scene.camera, f.fb, f.stats);
  return f;
}

bool sameBits(const PlaneVector<float>& a, const PlaneVector<float>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}

// First differing pixel, for the failure message.
std::string firstDifference(const Framebuffer& a, const Framebuffer& b) {
  for (int y = 0; y < a.height; ++y)
    for (int x = 0; x < a.width; ++x) {
      const size_t i = size_t(y) * a.width + x;
      if (std::memcmp(a.pixel(x, y), b.pixel(x, y), 3 * sizeof(float)) != 0 ||
          std::memcmp(&a.depth[i], &b.depth[i], sizeof(float)) != 0)
        return "pixel (" + std::to_string(x) + ", " + std::to_string(y) + ")";
    }
  return "none";
}

class Determinism : public ::testing::TestWithParam<const char*> {};

TEST_P(Determinism, BitIdenticalForThreadsTilesAndOrder) {
  const Scene scene = loadSceneFromString(kScene, "determinism.json");
  const std::string backend = GetParam();
  const Frame base = renderWith(scene, backend, 1, 32);
  ASSERT_EQ(base.fb.firstInvalidPixel(), std::make_pair(-1, -1));
  // the scene is not blank: some pixels differ from the background
  int covered = 0;
  for (float d : base.fb.depth) covered += std::isfinite(d);
  EXPECT_GT(covered, 100 * 60 / 2);

  struct Config { int threads, tile; TileOrder order; };
  const Config configs[] = {{1, 8, TileOrder::RowMajor},  {1, 64, TileOrder::RowMajor},
                            {2, 8, TileOrder::RowMajor},  {2, 32, TileOrder::RowMajor},
                            {2, 64, TileOrder::RowMajor}, {2, 32, TileOrder::Morton},
                            {1, 32, TileOrder::RowMajor}};
  for (const Config& c : configs) {
    const Frame f = renderWith(scene, backend, c.threads, c.tile, c.order);
    const std::string what = backend + " threads " + std::to_string(c.threads) + " tile " +
                             std::to_string(c.tile) + (c.order == TileOrder::Morton ? " morton" : "");
    EXPECT_TRUE(sameBits(base.fb.rgb, f.fb.rgb)) << what << ": colour differs at " << firstDifference(base.fb, f.fb);
    EXPECT_TRUE(sameBits(base.fb.depth, f.fb.depth)) << what << ": depth differs at " << firstDifference(base.fb, f.fb);
    if (backend != "raster") {
      // per-pixel work and the ray counters do not depend on the tiling either
      EXPECT_EQ(base.fb.cost, f.fb.cost) << what;
      EXPECT_EQ(base.stats.counters.rays(), f.stats.counters.rays()) << what;
      EXPECT_EQ(base.stats.counters.samplesShaded, f.stats.counters.samplesShaded) << what;
    }
  }
}

TEST_P(Determinism, JitterDependsOnlyOnThePixel) {
  // spp 2 and spp 1 differ (the jitter is there), and rendering twice gives the same bits
  const Scene scene = loadSceneFromString(kScene, "determinism.json");
  const std::string backend = GetParam();
  const Frame a = renderWith(scene, backend, 2, 16);
  const Frame b = renderWith(scene, backend, 2, 16);
  EXPECT_TRUE(sameBits(a.fb.rgb, b.fb.rgb));
  Scene one = scene;
  one.render.spp = 1;
  const Frame c = renderWith(one, backend, 2, 16);
  EXPECT_FALSE(sameBits(a.fb.rgb, c.fb.rgb));
}

// A framebuffer of the right size holding garbage (NaN colour, negative depth, cost words
// from another render) gives the same bits as a new one: every channel a backend does not
// have the Renderer clear (Backend::unclearedChannels) is written at every pixel, and the
// cost channel of a backend without cost data is cleared when it may hold old values.
TEST_P(Determinism, ReusedFramebufferGivesTheSameBits) {
  const std::string backend = GetParam();
  for (const int spp : {1, 2}) {
    Scene scene = loadSceneFromString(kScene, "determinism.json");
    scene.render.spp = spp;
    const Frame fresh = renderWith(scene, backend, 2, 32);
    Framebuffer junk(scene.image.width, scene.image.height);
    std::fill(junk.rgb.begin(), junk.rgb.end(), std::nanf(""));
    std::fill(junk.depth.begin(), junk.depth.end(), -1.0f);
    std::fill(junk.cost.begin(), junk.cost.end(), 0xdeadbeefu);
    junk.costZero = false;
    const Frame reused = renderWith(scene, backend, 2, 32, TileOrder::RowMajor, &junk);
    const std::string what = backend + " spp " + std::to_string(spp);
    EXPECT_TRUE(sameBits(fresh.fb.rgb, reused.fb.rgb)) << what << ": colour differs at " << firstDifference(fresh.fb, reused.fb);
    EXPECT_TRUE(sameBits(fresh.fb.depth, reused.fb.depth)) << what << ": depth differs at " << firstDifference(fresh.fb, reused.fb);
    EXPECT_EQ(fresh.fb.cost, reused.fb.cost) << what;
  }
}

INSTANTIATE_TEST_SUITE_P(Backends, Determinism, ::testing::Values("reference", "ray", "raster"),
                         [](const auto& info) { return std::string(info.param); });

}  // namespace
}  // namespace tegel

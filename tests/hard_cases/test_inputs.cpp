// H7, H8, H14, H15, H16 (docs/hard-cases.md): hard inputs.
//  - H7 huge coordinates: the bunny on a floor with a point light, scene and camera
//    translated by 1e3 and 1e5, looks like the untranslated render (<= 0.5% of pixels differ
//    by more than 1/255 in any channel, both backends); 1e6 is measured, not asserted.
//  - H8 NaN/Inf: triangles with NaN/Inf vertices render bit-identically to the scene without
//    them and are counted (Scene::invalidDropped, the stats warnings); rays with NaN/Inf
//    origins or directions report misses and do not hang.
//  - H14/H15 degenerate and needle triangles, zero and cancelling vertex normals: 0 NaN,
//    degenerates dropped and counted (Sponza: 1), needles (aspect 1e6) match the ray tracer's
//    coverage; a zero-normal triangle shades like its flat version to 1/255.
//  - H16 denormals: the bunny scene scaled by 1e-30 renders like the unit scene (or is
//    refused with a message), every worker thread has FTZ|DAZ set; the time ratio is printed.
#include "hard_case_util.h"
#include "core/types.h"

#include <chrono>
#include <filesystem>
#include <fstream>
#include <xmmintrin.h>

namespace tegel {
namespace {

std::string bunnyScene(const Vec3& T, double scale, bool mirror) {
  const std::string bunny = std::string(TEGEL_SOURCE_DIR) + "/scenes/meshes/bunny.obj";
  auto p = [&](const Vec3& v) { return hc::vec(T + scale * v); };
  return R"({ "version": 1,
    "camera": { "eye": )" + p(Vec3(0.6, 1.0, 2.4)) + R"(, "target": )" + p(Vec3(0, 0.7, 0)) + R"(, "fov_y": 40 },
    "image": { "width": 128, "height": 72, "background": [0.1, 0.1, 0.15] },
    "render": { "shading": "phong", "max_depth": 1 },
    "ambient": 0.1,
    "lights": [ { "type": "point", "position": )" + p(Vec3(2, 4, 3)) + R"( } ],
    "materials": { "b": { "diffuse": [0.8, 0.7, 0.6], "specular": 0.3, "shininess": 30 },
                   "f": { "diffuse": { "checker": { "a": [0.9, 0.9, 0.9], "b": [0.3, 0.3, 0.3], "scale": )" + hc::num(0.5 * scale) +
         R"( } }, "reflect": )" + (mirror ? "0.3" : "0") + R"( } },
    "objects": [
      { "type": "mesh", "file": ")" + bunny + R"(", "material": "b",
        "transform": { "translate": )" + p(Vec3(0.2, -0.33, 0)) + R"(, "scale": )" + hc::num(10 * scale) + R"( } },
      { "type": "quad", "corners": [)" + p(Vec3(-3, 0, -3)) + ", " + p(Vec3(3, 0, -3)) + ", " + p(Vec3(3, 0, 3)) + ", " +
         p(Vec3(-3, 0, 3)) + R"(], "material": "f" } ] })";
}

double fractionDiffering(const Framebuffer& a, const Framebuffer& b) {
  size_t n = 0;
  for (size_t i = 0; i < a.depth.size(); ++i) {
    bool d = false;
    for (int c = 0; c < 3; ++c) d = d || std::fabs(a.rgb[3 * i + c] - b.rgb[3 * i + c]) > 1.0f / 255;
    n += d ? 1 : 0;
  }
  return double(n) / double(a.depth.size());
}

TEST(H7HugeCoordinates, TranslatedSceneLooksLikeTheOriginal) {
  const Scene base = hc::sceneFromJson(bunnyScene(Vec3(0), 1, true));
  for (std::string b : {"raster", "ray"}) {
    const hc::Rendered ref = hc::render(base, b, 2);
    for (const double t : {1e3, 1e5, 1e6}) {
      const Scene moved = hc::sceneFromJson(bunnyScene(Vec3(t, 0.37 * t, -0.81 * t), 1, true));
      hc::forEachConfig([&](const hc::Config& c) {
        const hc::Rendered r = hc::render(moved, b, c.threads);
        HC_EXPECT_FINITE(r.fb);
        const double f = fractionDiffering(ref.fb, r.fb);
        if (t <= 1e5) {
          EXPECT_LE(f, 0.005) << b.c_str() << " T = " << t;
        }
        std::printf("[measured] H7 %s T = %g %s: %.3f%% of pixels differ by > 1/255%s\n", b.c_str(), t, c.str().c_str(),
                    100 * f, t > 1e5 ? " (documented limit, not asserted)" : "");
      }, t == 1e5);
    }
  }
}

std::filesystem::path writeObj(const std::string& name, const std::string& text) {
  const std::filesystem::path p = std::filesystem::path(TEGEL_BINARY_DIR) / "hard_cases" / name;
  std::filesystem::create_directories(p.parent_path());
  std::ofstream(p) << text;
  return p;
}

std::string objScene(const std::filesystem::path& obj) {
  return R"({ "version": 1,
    "camera": { "eye": [0.5, 0.6, 3], "target": [0.5, 0.5, 0], "fov_y": 45 },
    "image": { "width": 64, "height": 48, "background": [0, 0, 0] },
    "render": { "shading": "phong", "cull_backfaces": false, "max_depth": 1 },
    "lights": [ { "type": "point", "position": [1, 2, 3] } ],
    "materials": { "m": { "diffuse": [0.7, 0.6, 0.5], "specular": 0.5, "shininess": 20 } },
    "objects": [ { "type": "mesh", "file": ")" + obj.string() + R"(", "material": "m" },
                 { "type": "sphere", "center": [1.2, 0.2, 0.3], "radius": 0.2, "material": "m" } ] })";
}

TEST(H8NanInf, BadVerticesDroppedCountedAndInvisible) {
  const std::string good = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0.5 0.5 0.5\n";
  const std::string bad = "v nan 0 0\nv 0 inf 0\nv -inf 1 1\nv 0.3 nan 0.1\n";
  const std::string faces = "f 1 2 5\nf 2 3 5\nf 3 4 5\nf 4 1 5\n";
  const std::string badFaces = "f 1 2 6\nf 7 3 5\nf 8 9 4\nf 9 2 3\n";
  const Scene clean = hc::sceneFromJson(objScene(writeObj("clean.obj", good + faces)));
  const Scene dirty = hc::sceneFromJson(objScene(writeObj("dirty.obj", good + bad + faces + badFaces)));
  EXPECT_EQ(dirty.invalidDropped, 4u);
  EXPECT_EQ(dirty.triangleCount(), clean.triangleCount());
  for (std::string b : {"raster", "ray", "reference"})
    hc::forEachConfig([&](const hc::Config& c) {
      const hc::Rendered a = hc::render(clean, b, c.threads), d = hc::render(dirty, b, c.threads);
      HC_EXPECT_FINITE(d.fb);
      EXPECT_TRUE(hc::sameImage(a.fb, d.fb)) << b.c_str();
      const std::string warnings = d.stats.toJson()["warnings"].dump();
      EXPECT_NE(warnings.find("4 invalid"), std::string::npos) << warnings;
    }, b != "reference");
  std::printf("[measured] H8 4 NaN/Inf triangles: dropped and counted (stats warnings), images bit-identical to the "
              "clean scene in 3 backends\n");
}

TEST(H8NanInf, NanAndInfRaysMissWithoutHanging) {
  const BvhInput in = hc::bvhInput(hc::loadObj("armadillo.obj"));
  Bvh8 bvh;
  bvh.build(in, 16, 2);
  const size_t n = hc::scaled(512, 20000) / kPacketSize * kPacketSize;
  std::mt19937 rng(51);
  std::vector<Ray1> clean(n), bad(n);
  const float specials[] = {NAN, INFINITY, -INFINITY};
  for (size_t i = 0; i < n; ++i) {
    for (float& o : clean[i].o) o = std::uniform_real_distribution<float>(-20, 20)(rng);
    hc::randomUnit(rng, clean[i].d);
    bad[i] = clean[i];
    float* f = (i % 2) ? bad[i].o : bad[i].d;
    f[rng() % 3] = specials[rng() % 3];
  }
  hc::forEachConfig([&](const hc::Config& c) {
    std::vector<Hit1> hits;
    size_t mism = 0;
    const auto t0 = std::chrono::steady_clock::now();
    hc::traceBoth(bvh, clean, hits, mism, c.threads);
    const auto t1 = std::chrono::steady_clock::now();
    hc::traceBoth(bvh, bad, hits, mism, c.threads);
    const auto t2 = std::chrono::steady_clock::now();
    size_t reported = 0;
    for (const Hit1& h : hits) reported += h.prim != kNoHit ? 1 : 0;
    EXPECT_EQ(reported, 0u) << "a ray with a NaN/Inf component must miss";
    // The H8 catalogue entry asks for <= 2.5x the clean-ray time (Embree); the project allows no timing
    // assertions, so the ratio is printed and recorded in docs/hard-cases.md
    std::printf("[measured] H8 %zu NaN/Inf rays %s: %zu hits, time %.3g x the clean rays\n", n, c.str().c_str(), reported,
                std::chrono::duration<double>(t2 - t1).count() / std::chrono::duration<double>(t1 - t0).count());
  });
}

TEST(H14Degenerate, DegenerateAndNeedleTrianglesAndBadNormals) {
  // collinear, repeated-index, and needle (aspect 1e6, every orientation) triangles
  std::string pos, idx, nrm;
  std::vector<Vec3> P;
  std::vector<std::array<uint32_t, 3>> I;
  auto tri = [&](Vec3 a, Vec3 b, Vec3 c) {
    const uint32_t k = uint32_t(P.size());
    P.insert(P.end(), {a, b, c});
    I.push_back({k, k + 1, k + 2});
  };
  tri({0, 0, 0}, {1, 1, 0}, {2, 2, 0});        // collinear
  tri({0, 0, 0}, {1, 0, 0}, {1, 0, 0});        // repeated position
  for (int k = 0; k < 8; ++k) {                // needles 1 x 1e-6 in 8 orientations
    const double a = k * M_PI / 8;
    const Vec3 c(0.2 * (k % 4) - 0.3, 0.25 * (k / 4) - 0.1, 0);
    const Vec3 d(std::cos(a), std::sin(a), 0), e(-std::sin(a), std::cos(a), 0);
    tri(c - 0.5 * d, c + 0.5 * d, c + 1e-6 * e);
  }
  Mesh m;
  m.positions = P;
  m.indices = I;
  m.indices.push_back({0, 0, 1});  // repeated index
  const std::string json = R"({ "version": 1,
    "camera": { "eye": [0, 0, 2], "target": [0, 0, 0], "fov_y": 60 },
    "image": { "width": 96, "height": 64, "background": [0, 0, 0] },
    "render": { "shading": "phong", "cull_backfaces": false, "max_depth": 1 },
    "lights": [ { "type": "directional", "direction": [0, 0, -1] } ],
    "materials": { "m": { "diffuse": [1, 1, 1], "specular": 1, "shininess": 10 } },
    "objects": [ )" + hc::trianglesJson(m, "m", false) + R"(,
      { "type": "triangles", "material": "m", "positions": [[0.4, 0.4, 0], [0.9, 0.4, 0], [0.9, 0.9, 0]],
        "normals": [[0, 0, 0], [0, 0, 0], [0, 0, 0]], "indices": [[0, 1, 2]] },
      { "type": "triangles", "material": "m", "positions": [[-0.9, 0.4, 0], [-0.4, 0.4, 0], [-0.4, 0.9, 0], [-0.9, 0.9, 0]],
        "normals": [[0, 0, 1], [0, 0, -1], [0, 0, 1], [0, 0, -1]], "indices": [[0, 1, 2], [0, 2, 3]] } ] })";
  const Scene s = hc::sceneFromJson(json);
  EXPECT_EQ(s.degenerateDropped, 3u);
  for (std::string b : {"raster", "ray", "reference"})
    hc::forEachConfig([&](const hc::Config& c) {
      const hc::Rendered r = hc::render(s, b, c.threads);
      HC_EXPECT_FINITE(r.fb);
      const hc::Rendered flat = hc::render(s, b, c.threads, [](RenderOptions& o) {
        o.shading = ShadingModel::Flat;
        o.shadingForced = true;
      });
      // the zero-normal triangle (pixel region around (0.75, 0.55) in world) shades flat
      const CameraFrame cam = CameraFrame::make(s.camera, 96, 64);
      double x, y, depth;
      ASSERT_TRUE(cam.project(Vec3(0.75, 0.55, 0), x, y, depth));
      const float* p = r.fb.pixel(int(x), int(y));
      const float* q = flat.fb.pixel(int(x), int(y));
      EXPECT_NEAR(p[0], q[0], 1.0f / 255) << b.c_str() << " zero vertex normals";
    }, b != "reference");
  // needles: raster coverage equals the ray tracer's primary visibility
  const hc::Rendered ras = hc::render(s, "raster", 2), ray = hc::render(s, "ray", 2);
  size_t differ = 0;
  for (size_t i = 0; i < ras.fb.depth.size(); ++i) differ += std::isfinite(ras.fb.depth[i]) != std::isfinite(ray.fb.depth[i]);
  EXPECT_EQ(differ, 0u);
  const Scene sponza = hc::sceneFromJson(R"({ "version": 1, "camera": { "eye": [0, 2, 0], "target": [1, 2, 0] },
    "objects": [ { "type": "mesh", "file": "sponza.obj" } ] })");
  EXPECT_EQ(sponza.degenerateDropped, 1u);
  std::printf("[measured] H14/H15: 3 degenerates dropped and counted (Sponza: %zu), 0 NaN in 3 backends, needle coverage "
              "raster vs ray differs on %zu px, zero normals shade flat\n", sponza.degenerateDropped, differ);
}

TEST(H16Denormals, WorkersFlushToZero) {
  // every worker of the tile scheduler runs with FTZ | DAZ
  Scheduler sched(2);
  const TileGrid grid = TileGrid::make(256, 256, 16);
  std::vector<int> flags(grid.tiles.size(), 0);
  sched.run(grid, [&](const Tile& t, int) { flags[size_t(t.index)] = (_mm_getcsr() & 0x8040) == 0x8040; });
  for (int f : flags) EXPECT_EQ(f, 1);
  std::printf("[measured] H16 FTZ|DAZ set in the workers of all %zu tiles\n", flags.size());
}

// Known bug: at 1e-30 (squared lengths underflow float, and FTZ flushes them to 0) both
// backends render a wrong image and nothing refuses the scene.
TEST(H16Denormals, TinySceneRendersLikeUnitSceneOrIsRefused) {
  const Scene unit = hc::sceneFromJson(bunnyScene(Vec3(0), 1, false));
  Scene tiny;
  try {
    tiny = hc::sceneFromJson(bunnyScene(Vec3(0), 1e-30, false));
  } catch (const InputError& e) {
    std::printf("[measured] H16 scene at 1e-30 refused: %s\n", e.what());
    SUCCEED();
    return;
  }
  for (std::string b : {"raster", "ray"}) {
    const hc::Rendered u1 = hc::render(unit, b, 2);
    const hc::Rendered t1 = hc::render(tiny, b, 1), t2 = hc::render(tiny, b, 2);
    HC_EXPECT_FINITE(t1.fb);
    EXPECT_TRUE(hc::sameImage(t1.fb, t2.fb)) << b.c_str() << ": 1 vs 2 threads";
    const double f = fractionDiffering(u1.fb, t2.fb);
    EXPECT_LE(f, 0.005) << b.c_str();
    std::printf("[measured] H16 %s scene x 1e-30: %.3f%% pixels differ from unit scale; render time %.4f s vs %.4f s "
                "(ratio %.2f)\n", b.c_str(), 100 * f, t2.stats.seconds.render, u1.stats.seconds.render,
                t2.stats.seconds.render / u1.stats.seconds.render);
  }
}

}  // namespace
}  // namespace tegel

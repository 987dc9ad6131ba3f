// AOV layers (core/aov.h, docs/aov.md): depth against analytic ray distances, normals, ids
// and albedo agreeing between the three backends, the EXR channels read back, the 8-bit
// files beside a PNG (all or nothing), and nothing allocated or changed without --aov.
#include "cli/backends.h"
#include "core/aov.h"
#include "core/camera.h"
#include "core/image_io.h"
#include "core/render.h"

#include "cli_process.h"
#include "cli_run.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <set>
#include <algorithm>

namespace tegel {
namespace {

using testing::kBackends;

constexpr int kW = 64, kH = 48;

// A plane across the view at distance 7 (the camera looks down -z from the origin) and a
// sphere in front of it; objects[0] the plane (a quad, 2 triangles), objects[1] the sphere.
const char* kAnalytic = R"({ "version": 1,
  "camera": { "eye": [0, 0, 0], "target": [0, 0, -1], "fov_y": 60 },
  "image": { "width": 64, "height": 48, "background": [0, 0, 0] },
  "materials": { "floor": { "diffuse": [0.2, 0.4, 0.6] },
                 "ball": { "diffuse": [0.9, 0.1, 0.3], "specular": [0.5, 0.5, 0.5], "shininess": 20 } },
  "lights": [ { "type": "point", "position": [2, 3, 1], "color": [1, 1, 1] } ],
  "objects": [
    { "type": "quad", "corners": [[-20, -20, -7], [20, -20, -7], [20, 20, -7], [-20, 20, -7]], "material": "floor" },
    { "type": "sphere", "center": [1, 0.5, -4], "radius": 1.2, "tessellation": 6, "material": "ball" } ] })";

// Meshes only (the same triangles in every backend): a Phong icosphere, a flat-shaded box, a
// quad, and a checkered floor.
const char* kMeshes = R"({ "version": 1,
  "camera": { "eye": [0.5, 2.2, 6], "target": [0, 0.6, 0], "fov_y": 50 },
  "image": { "width": 64, "height": 48 },
  "materials": { "chk": { "diffuse": { "checker": { "a": [0.9, 0.9, 0.9], "b": [0.1, 0.2, 0.1], "scale": 0.7 } } },
                 "red": { "diffuse": [0.8, 0.1, 0.1] },
                 "flatgreen": { "diffuse": [0.1, 0.7, 0.2], "shading": "flat" } },
  "lights": [ { "type": "directional", "direction": [-0.3, -1, -0.4], "color": [1, 1, 1] } ],
  "objects": [
    { "type": "quad", "corners": [[-6, 0, -6], [-6, 0, 6], [6, 0, 6], [6, 0, -6]], "material": "chk" },
    { "type": "icosphere", "center": [-0.9, 0.9, 0], "radius": 0.9, "subdivisions": 2, "material": "red" },
    { "type": "box", "min": [0.4, 0, -0.6], "max": [1.6, 1.2, 0.6], "material": "flatgreen" } ] })";

struct Rendered {
  Framebuffer fb;
  RenderStats stats;
};

Rendered render(const Scene& scene, const std::string& backend, uint32_t aovs, int threads = 0, int tile = 32) {
  RenderOptions opt = optionsFromScene(scene);
  opt.backend = backend;
  opt.aovs = aovs;
  opt.threads = threads;
  opt.tile = tile;
  Renderer r(scene, opt, createBackend(backend, {}));
  Rendered out;
  r.renderFrame(scene.camera, out.fb, out.stats);
  return out;
}

// The exact view depth at pixel (x, y) of kAnalytic: the pixel-centre ray against the plane
// z = -7 and the sphere, in double. `sphere` says which was hit.
double analyticDepth(const Scene& scene, int x, int y, bool& sphere) {
  const CameraFrame cam = CameraFrame::make(scene.camera, kW, kH);
  const Vec3 d = cam.rayDirection(x + 0.5, y + 0.5);  // dot(d, forward) = 1
  const Sphere& s = scene.spheres.at(0);
  const Vec3 oc = cam.eye - s.center;
  const double a = glm::dot(d, d), b = glm::dot(oc, d), c = glm::dot(oc, oc) - s.radius * s.radius;
  const double disc = b * b - a * c;
  sphere = disc >= 0;
  if (sphere) return (-b - std::sqrt(disc)) / a;  // the near root, along d
  return 7.0 / -d.z;
}

TEST(Aov, ParsesTheLayerList) {
  EXPECT_EQ(parseAovList("depth,normal,albedo", "--aov"), kAovDepth | kAovNormal | kAovAlbedo);
  EXPECT_EQ(parseAovList("depth,normal,albedo,cost,object_id,triangle_id", "--aov"), uint32_t(kAovAll));
  EXPECT_EQ(aovListString(kAovTriangleId | kAovDepth), "depth,triangle_id");
  try {
    parseAovList("depth,nromal", "--aov");
    FAIL() << "accepted an unknown layer";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("unknown layer 'nromal'"), std::string::npos) << e.what();
  }
  EXPECT_THROW(parseAovList("depth,depth", "--aov"), InputError);
  EXPECT_THROW(parseAovList("", "--aov"), InputError);
}

// The effect-analysis rule: without --aov no plane is allocated, and asking for AOVs changes
// neither the colour nor the colour's counters.
TEST(Aov, NothingWithoutAovAndTheColourUnchanged) {
  const Scene scene = loadSceneFromString(kMeshes, "meshes.json");
  for (const std::string& b : kBackends) {
    SCOPED_TRACE(b);
    const Rendered plain = render(scene, b, 0);
    EXPECT_TRUE(plain.fb.aovDepth.empty());
    EXPECT_TRUE(plain.fb.aovNormal.empty());
    EXPECT_TRUE(plain.fb.aovAlbedo.empty());
    EXPECT_TRUE(plain.fb.objectId.empty());
    EXPECT_TRUE(plain.fb.triangleId.empty());
    const Rendered with = render(scene, b, kAovAll);
    EXPECT_EQ(with.fb.aovDepth.size(), size_t(kW) * kH);
    EXPECT_EQ(with.fb.aovNormal.size(), size_t(3) * kW * kH);
    ASSERT_EQ(plain.fb.rgb.size(), with.fb.rgb.size());
    EXPECT_TRUE(std::equal(plain.fb.rgb.begin(), plain.fb.rgb.end(), with.fb.rgb.begin()));
    EXPECT_TRUE(std::equal(plain.fb.depth.begin(), plain.fb.depth.end(), with.fb.depth.begin()));
    EXPECT_EQ(plain.stats.counters.rays(), with.stats.counters.rays());
    EXPECT_EQ(plain.stats.counters.samplesShaded, with.stats.counters.samplesShaded);
    // a layer not asked for is not allocated
    const Rendered some = render(scene, b, kAovNormal);
    EXPECT_TRUE(some.fb.aovDepth.empty());
    EXPECT_TRUE(some.fb.objectId.empty());
    EXPECT_FALSE(some.fb.aovNormal.empty());
  }
}

TEST(Aov, DepthIsTheViewAxisDistanceOfTheRay) {
  const Scene scene = loadSceneFromString(kAnalytic, "analytic.json");
  for (const std::string& b : kBackends) {
    SCOPED_TRACE(b);
    const Rendered r = render(scene, b, kAovDepth | kAovObjectId | kAovNormal);
    int plane = 0, sphere = 0;
    for (int y = 0; y < kH; ++y)
      for (int x = 0; x < kW; ++x) {
        bool onSphere = false;
        const double want = analyticDepth(scene, x, y, onSphere);
        const size_t i = size_t(y) * kW + x;
        const uint32_t id = r.fb.objectId[i];
        if (id != (onSphere ? 2u : 1u)) continue;  // a silhouette pixel of the tessellated sphere
        const double got = r.fb.aovDepth[i];
        if (!onSphere) {
          ++plane;
          EXPECT_NEAR(got, 7.0, 7.0 * 1e-5) << x << "," << y;  // every plane pixel: exactly 7
          EXPECT_NEAR(r.fb.aovNormal[3 * i + 2], 1.0, 1e-6) << x << "," << y;  // facing the camera
        } else {
          ++sphere;
          // the rasterizer's sphere is a level-6 icosphere (chord error ~3e-4 of the radius)
          const double tol = b == "raster" ? 2e-3 : 1e-5 * want;
          EXPECT_NEAR(got, want, tol) << x << "," << y;
        }
      }
    EXPECT_GT(plane, kW * kH / 2);
    EXPECT_GT(sphere, 150);
  }
}

// Where two backends see the same triangle of the same object, every layer agrees.
TEST(Aov, BackendsAgreeOnTheSameSurface) {
  const Scene scene = loadSceneFromString(kMeshes, "meshes.json");
  const Rendered ref = render(scene, "reference", kAovAll);
  for (const std::string& b : {std::string("ray"), std::string("raster")}) {
    SCOPED_TRACE(b);
    const Rendered r = render(scene, b, kAovAll);
    size_t same = 0, hit = 0;
    for (size_t i = 0; i < size_t(kW) * kH; ++i) {
      const bool agree = r.fb.objectId[i] == ref.fb.objectId[i] && r.fb.triangleId[i] == ref.fb.triangleId[i];
      same += agree;
      if (!agree || ref.fb.objectId[i] == 0) continue;
      ++hit;
      EXPECT_NEAR(r.fb.aovDepth[i], ref.fb.aovDepth[i], 1e-4 * ref.fb.aovDepth[i]) << i;
      for (int k = 0; k < 3; ++k) {
        EXPECT_NEAR(r.fb.aovNormal[3 * i + k], ref.fb.aovNormal[3 * i + k], 1e-4) << i;
        EXPECT_EQ(r.fb.aovAlbedo[3 * i + k], ref.fb.aovAlbedo[3 * i + k]) << i;
      }
    }
    // the ids differ only where a pixel centre lies on an edge between triangles
    EXPECT_GE(double(same), 0.97 * kW * kH);
    EXPECT_GT(hit, size_t(kW) * kH / 2);
    // cost: every backend fills it
    EXPECT_GT(*std::max_element(r.fb.cost.begin(), r.fb.cost.end()), 0u);
  }
  // ids: 1 + the object's index; triangles 1-based within the object; 0 where nothing
  std::set<uint32_t> objects;
  uint32_t maxTri[4] = {0, 0, 0, 0};
  for (size_t i = 0; i < size_t(kW) * kH; ++i) {
    objects.insert(ref.fb.objectId[i]);
    ASSERT_LE(ref.fb.objectId[i], 3u);
    maxTri[ref.fb.objectId[i]] = std::max(maxTri[ref.fb.objectId[i]], ref.fb.triangleId[i]);
    if (ref.fb.objectId[i] == 0) {
      EXPECT_EQ(ref.fb.triangleId[i], 0u);
      EXPECT_TRUE(std::isinf(ref.fb.aovDepth[i]));
    } else {
      EXPECT_GE(ref.fb.triangleId[i], 1u);
    }
  }
  EXPECT_EQ(objects, (std::set<uint32_t>{0, 1, 2, 3}));
  EXPECT_LE(maxTri[1], 2u);    // the quad's two triangles
  EXPECT_LE(maxTri[2], 320u);  // icosphere level 2
  EXPECT_LE(maxTri[3], 12u);   // the box
  // albedo is the diffuse colour: the red icosphere, both checker colours on the floor
  std::set<float> floorAlbedo;
  for (size_t i = 0; i < size_t(kW) * kH; ++i) {
    if (ref.fb.objectId[i] == 2) {
      EXPECT_FLOAT_EQ(ref.fb.aovAlbedo[3 * i], 0.8f);
    }
    if (ref.fb.objectId[i] == 1) floorAlbedo.insert(ref.fb.aovAlbedo[3 * i]);
  }
  EXPECT_EQ(floorAlbedo, (std::set<float>{0.1f, 0.9f}));
}

// Sphere normals: the exact normal (ray tracers) and the tessellation's interpolated one
// agree closely; the analytic sphere has no triangle_id.
TEST(Aov, SphereNormalsAndIds) {
  const Scene scene = loadSceneFromString(kAnalytic, "analytic.json");
  const Rendered ref = render(scene, "reference", kAovAll);
  const Rendered ray = render(scene, "ray", kAovAll);
  const Rendered ras = render(scene, "raster", kAovAll);
  int n = 0;
  for (size_t i = 0; i < size_t(kW) * kH; ++i) {
    if (ref.fb.objectId[i] != 2) continue;
    EXPECT_EQ(ref.fb.triangleId[i], 0u);
    EXPECT_EQ(ray.fb.triangleId[i], 0u);
    if (ras.fb.objectId[i] != 2) continue;
    EXPECT_EQ(ras.fb.triangleId[i], 0u);
    ++n;
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(ray.fb.aovNormal[3 * i + k], ref.fb.aovNormal[3 * i + k], 1e-5);
      EXPECT_NEAR(ras.fb.aovNormal[3 * i + k], ref.fb.aovNormal[3 * i + k], 5e-3);
    }
  }
  EXPECT_GT(n, 150);
}

// The layers are the same bits for any thread count and tile size.
TEST(Aov, IndependentOfThreadsAndTiles) {
  const Scene scene = loadSceneFromString(kMeshes, "meshes.json");
  for (const std::string& b : kBackends) {
    SCOPED_TRACE(b);
    const Rendered a = render(scene, b, kAovAll, 1, 7);
    const Rendered c = render(scene, b, kAovAll, 2, 32);
    EXPECT_TRUE(a.fb.aovDepth == c.fb.aovDepth);
    EXPECT_TRUE(a.fb.aovNormal == c.fb.aovNormal);
    EXPECT_TRUE(a.fb.aovAlbedo == c.fb.aovAlbedo);
    EXPECT_TRUE(a.fb.objectId == c.fb.objectId);
    EXPECT_TRUE(a.fb.triangleId == c.fb.triangleId);
    EXPECT_TRUE(a.fb.cost == c.fb.cost);
  }
}

std::string run(const std::string& cmd) {
  std::string out;
  FILE* p = popen((cmd + " 2>&1").c_str(), "r");
  if (!p) return out;
  char buf[4096];
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) out.append(buf, n);
  pclose(p);
  return out;
}

TEST(AovCli, ExrHoldsTheNamedLayers) {
  namespace fs = std::filesystem;
  const fs::path dir = testing::freshTempDir("aov", "exr");
  testing::writeFile(dir / "s.json", kAnalytic);
  const fs::path exr = dir / "out.exr";
  const auto r = testing::runTegelProcess("render '" + (dir / "s.json").string() + "' -o '" + exr.string() +
                                          "' --aov depth,normal,albedo,object_id -q");
  ASSERT_EQ(r.exitCode, 0) << r.output;
  const ImageChannels ch = readChannels(exr);
  EXPECT_EQ(ch.names, (std::vector<std::string>{"R", "G", "B", "Z", "object_id", "N.X", "N.Y", "N.Z", "albedo.R",
                                                "albedo.G", "albedo.B"}));  // as OIIO reads them back
  for (size_t c = 0; c < ch.names.size(); ++c)
    EXPECT_EQ(ch.formats[c], ch.names[c] == "object_id" ? "uint" : "float") << ch.names[c];
  const std::vector<float>* z = ch.find("Z");
  ASSERT_TRUE(z);
  const Scene scene = loadSceneFromString(kAnalytic, "analytic.json");
  bool onSphere = false;
  EXPECT_NEAR((*z)[0], analyticDepth(scene, 0, 0, onSphere), 1e-4);  // a corner: the plane
  EXPECT_FALSE(onSphere);
  // oiiotool, as a user would check it
  const std::string info = run("oiiotool --info -v '" + exr.string() + "'");
  for (const char* name : {"Z (float)", "N.X (float)", "N.Y (float)", "N.Z (float)", "albedo.R (float)",
                           "albedo.G (float)", "albedo.B (float)", "object_id (uint)"})
    EXPECT_NE(info.find(name), std::string::npos) << name << " missing from\n" << info;
  fs::remove_all(dir);
}

TEST(AovCli, PngGetsOneFilePerLayerAllOrNothing) {
  namespace fs = std::filesystem;
  const fs::path dir = testing::freshTempDir("aov", "png");
  testing::writeFile(dir / "s.json", kMeshes);
  const std::string scene = "'" + (dir / "s.json").string() + "'";
  auto r = testing::runTegelProcess("render " + scene + " -o '" + (dir / "out.png").string() +
                                    "' --aov depth,normal,object_id -q");
  ASSERT_EQ(r.exitCode, 0) << r.output;
  std::set<std::string> files;
  for (const auto& e : fs::directory_iterator(dir)) files.insert(e.path().filename().string());
  EXPECT_EQ(files, (std::set<std::string>{"s.json", "out.png", "out.depth.png", "out.normal.png", "out.object_id.png"}));
  const Image ids = readImage(dir / "out.object_id.png");
  EXPECT_EQ(ids.width, kW);
  // a linear format beside: the values themselves
  r = testing::runTegelProcess("render " + scene + " -o '" + (dir / "lin.tif").string() + "' --aov depth -q");
  ASSERT_EQ(r.exitCode, 0) << r.output;
  const Image depth = readImage(dir / "lin.depth.tif");
  const Scene sc = loadSceneFromString(kMeshes, "meshes.json");
  const Rendered ref = render(sc, "ray", kAovDepth);
  EXPECT_EQ(depth.rgb[3 * 1000], ref.fb.aovDepth[1000]);
  // a layer file that cannot be written: nothing at all is left (staged outputs)
  fs::create_directories(dir / "bad.depth.png");  // a folder where the layer goes
  r = testing::runTegelProcess("render " + scene + " -o '" + (dir / "bad.png").string() + "' --aov depth -q");
  EXPECT_EQ(r.exitCode, 2) << r.output;
  EXPECT_NE(r.output.find("bad.depth.png"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "bad.png"));
  // an unknown layer is refused before anything renders
  r = testing::runTegelProcess("render " + scene + " -o '" + (dir / "x.png").string() + "' --aov depht");
  EXPECT_EQ(r.exitCode, 2);
  EXPECT_NE(r.output.find("--aov: unknown layer 'depht'"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "x.png"));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace tegel

// Differential testing of the fast backends against the reference on seeded random scenes
// (tests/differential.h) and on the saved regression scenes of tests/data/differential/.
//
// Criterion (issue 18): at most 0.5% of a scene's pixels differ by more than 0.05 in some
// linear channel (countOffPixels), which leaves room for edge pixels, not counting the
// pixels where the reference is ill-conditioned at the backend's precision (unstablePixels
// below). The ray backend is
// compared with every effect; the rasterizer with local lighting (max_depth 0, no shadows)
// and the reference at the rasterizer's fixed sample pattern (render.aa "fixed"), so both
// integrate the same points at spp 4, and on the rasterizer's geometry: its analytic
// spheres replaced by the icospheres the rasterizer draws (tessellateSphere at the sphere's
// level, Phong-shaded as the rasterizer shades them). Tessellation is an accuracy knob of
// its own (`tegel sweep` measures it); here it would only hide errors behind silhouettes. The ray backend at spp 4 uses the reference's
// stratified pattern (the same hash).
//
// TEGEL_DIFF_COUNT (default 300) and TEGEL_DIFF_FIRST (default 1) choose the seeds;
// TEGEL_DIFF_SAVE names a folder where every failing scene is written as seed_N.json (with
// its mesh paths relative to the source tree), for tests/data/differential/;
// scripts/differential_long.sh runs 10,000.
#include "cli/backends.h"
#include "core/geometry.h"
#include "core/image_io.h"
#include "core/image_metrics.h"
#include "core/render.h"
#include "core/scene.h"
#include "differential.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

namespace tegel {
namespace {

namespace fs = std::filesystem;
using testing::DifferentialOptions;

const fs::path kSource = TEGEL_SOURCE_DIR;
constexpr double kMaxOffFraction = 0.005;

Image render(const Scene& scene, const RenderOptions& opt, const std::string& kind) {
  Renderer r(scene, opt, createBackend(kind));
  Framebuffer fb;
  RenderStats stats;
  r.renderFrame(scene.camera, fb, stats);
  return toImage(fb);
}

struct Outcome {
  double rayOff = 0, rasterOff = 0;
  std::string what;  // empty: agrees
};

// The reference's own conditioning: pixels whose reference value moves by more than the
// tolerance when the camera moves by the precision the backend under test works at. A fast
// backend cannot be held to a pixel that a perturbation of its own rounding error flips
// (a checker of sub-pixel cells seen in a curved mirror, a floor's far edge a thousandth
// of a pixel below the horizon). Off pixels outside this set count; inside it, not.
//  - ray (float, BVH space around the eye): the view turned by +-2e-6 radians (about 16
//    float ulps of a unit direction: primary, reflected and refracted directions are each
//    a few dozen float operations deep), and the eye and target moved by +-1e-6 (about 16
//    ulps) of their distance, along the camera's right and up axes;
//  - raster (8 sub-pixel bits, vertices snapped to 1/256 pixel): the view turned by
//    +-1/512 of a pixel's angle about the camera's up and right axes.
// Only computed for a scene that fails without it.
struct Perturbation {
  double turnRadians = 0;
  double turnPixels = 0;  // more rotation, in pixels
  double shift = 0;       // translation, relative to the eye-target distance
};

nlohmann::json perturbCamera(nlohmann::json j, int axis, double sign, const Perturbation& p) {
  const auto get = [](const nlohmann::json& v) { return Vec3(v[0].get<double>(), v[1].get<double>(), v[2].get<double>()); };
  auto& cam = j["camera"];
  Vec3 e = get(cam["eye"]), t = get(cam["target"]);
  const Vec3 up = cam.contains("up") ? get(cam["up"]) : Vec3(0, 1, 0);
  const Vec3 f = t - e;
  const double d = glm::length(f);
  const Vec3 right = glm::normalize(glm::cross(f, up)), u = glm::normalize(glm::cross(right, f));
  const Vec3 a = axis == 0 ? right : u;
  const double pixelAngle = glm::radians(cam["fov_y"].get<double>()) / j["image"]["height"].get<double>();
  t += sign * std::tan(p.turnRadians + p.turnPixels * pixelAngle) * d * a;
  e += sign * p.shift * d * a;
  t += sign * p.shift * d * a;
  cam["eye"] = {e.x, e.y, e.z};
  cam["target"] = {t.x, t.y, t.z};
  return j;
}

template <class RenderReference>
std::vector<uint8_t> unstablePixels(const nlohmann::json& j, const Image& ref, const Perturbation& p,
                                    const RenderReference& renderReference) {
  std::vector<uint8_t> unstable(size_t(ref.width) * ref.height, 0);
  const Perturbation turn{p.turnRadians, p.turnPixels, 0.0}, shift{0.0, 0.0, p.shift};
  for (const Perturbation& q : {turn, shift}) {
    if (q.turnRadians == 0 && q.turnPixels == 0 && q.shift == 0) continue;
    for (int axis = 0; axis < 2; ++axis)
      for (double sign : {-1.0, 1.0}) {
        const std::vector<uint8_t> moved = offPixelMask(ref, renderReference(perturbCamera(j, axis, sign, q)));
        for (size_t i = 0; i < unstable.size(); ++i) unstable[i] |= moved[i];
      }
  }
  return unstable;
}

// Fraction of the pixels off that the reference's conditioning does not explain.
template <class RenderReference>
double offFraction(const nlohmann::json& j, const Image& ref, const Image& test, const Perturbation& p,
                   const RenderReference& renderReference, double& unstableFraction) {
  const std::vector<uint8_t> off = offPixelMask(ref, test);
  const double px = double(off.size());
  const double all = double(std::count(off.begin(), off.end(), uint8_t(1))) / px;
  unstableFraction = 0;
  if (all <= kMaxOffFraction) return all;
  const std::vector<uint8_t> unstable = unstablePixels(j, ref, p, renderReference);
  size_t n = 0;
  for (size_t i = 0; i < off.size(); ++i) n += off[i] && !unstable[i];
  unstableFraction = double(std::count(unstable.begin(), unstable.end(), uint8_t(1))) / px;
  return double(n) / px;
}

// The rasterizer's geometry for the reference: analytic spheres as the icospheres it draws.
Scene tessellatedSpheres(const Scene& ls) {
  Scene tess = ls;
  for (const Sphere& sp : ls.spheres) {
    Material m = ls.materials[sp.material];
    m.name += " (tessellated sphere)";
    m.shading = ShadingModel::Phong;
    tess.materials.push_back(m);
    Mesh mesh = tessellateSphere(sp, sp.tessellation);
    mesh.material = uint32_t(tess.materials.size() - 1);
    tess.meshes.push_back(std::move(mesh));
  }
  tess.spheres.clear();
  return tess;
}

// One scene, both comparisons. The scene text is loaded twice: as is, and local-lighting.
Outcome compareScene(const nlohmann::json& j, const fs::path& where) {
  Outcome out;
  const Scene scene = loadSceneFromString(j.dump(), where);
  RenderOptions o = optionsFromScene(scene);
  o.threads = 2;
  const auto reference = [&](const nlohmann::json& sj) {
    return render(loadSceneFromString(sj.dump(), where), o, "reference");
  };
  const Image ref = reference(j);
  const Image ray = render(scene, o, "ray");
  double rayUnstable = 0, rasterUnstable = 0;
  out.rayOff = offFraction(j, ref, ray, {2e-6, 0.0, 1e-6}, reference, rayUnstable);
  nlohmann::json local = j;
  local["render"]["max_depth"] = 0;
  for (auto& l : local["lights"]) l["shadows"] = false;
  local["render"]["aa"] = "fixed";
  const Scene ls = loadSceneFromString(local.dump(), where);
  RenderOptions lo = optionsFromScene(ls);
  lo.threads = 2;
  const auto localReference = [&](const nlohmann::json& sj) {
    return render(tessellatedSpheres(loadSceneFromString(sj.dump(), where)), lo, "reference");
  };
  const Image lref = localReference(local);
  const Image ras = render(ls, lo, "raster");
  out.rasterOff = offFraction(local, lref, ras, {0.0, 1.0 / 512, 0.0}, localReference, rasterUnstable);
  std::ostringstream w;
  if (out.rayOff > kMaxOffFraction)
    w << "ray: " << 100 * out.rayOff << "% of pixels off where the reference is stable (" << 100 * rayUnstable
      << "% unstable); ";
  if (out.rasterOff > kMaxOffFraction)
    w << "raster (local lighting): " << 100 * out.rasterOff << "% of pixels off where the reference is stable ("
      << 100 * rasterUnstable << "% unstable)";
  out.what = w.str();
  return out;
}

uint64_t envOr(const char* name, uint64_t def) {
  const char* v = std::getenv(name);
  return v && *v ? std::strtoull(v, nullptr, 10) : def;
}

// Mesh paths written relative to the source tree, so that a saved scene loads from the
// tests/data/differential folder of any checkout.
nlohmann::json portable(nlohmann::json j) {
  for (auto& ob : j["objects"])
    if (ob["type"] == "mesh")
      ob["file"] = fs::relative(fs::path(ob["file"].get<std::string>()), kSource / "tests/data/differential").string();
  return j;
}

TEST(Differential, RandomScenesAgreeWithTheReference) {
  const uint64_t first = envOr("TEGEL_DIFF_FIRST", 1), count = envOr("TEGEL_DIFF_COUNT", 300);
  const char* save = std::getenv("TEGEL_DIFF_SAVE");
  const fs::path tmp = fs::temp_directory_path() / ("tegel_diff_" + std::to_string(::getpid()));
  fs::create_directories(tmp);
  DifferentialOptions opt;
  opt.octahedron = kSource / "tests/meshes/octahedron.obj";
  opt.teapot = kSource / "tests/meshes/teapot.obj";
  size_t agree = 0, failed = 0;
  double worstRay = 0, worstRaster = 0;
  uint64_t worstRaySeed = 0, worstRasterSeed = 0;
  for (uint64_t seed = first; seed < first + count; ++seed) {
    const nlohmann::json j = testing::randomScene(seed, opt);
    Outcome r;
    try {
      r = compareScene(j, tmp / "scene.json");
    } catch (const std::exception& e) {
      r.what = std::string("error: ") + e.what();
    }
    if (r.rayOff > worstRay) worstRay = r.rayOff, worstRaySeed = seed;
    if (r.rasterOff > worstRaster) worstRaster = r.rasterOff, worstRasterSeed = seed;
    if (r.what.empty()) {
      ++agree;
      continue;
    }
    ++failed;
    ADD_FAILURE() << "seed " << seed << ": " << r.what << "\n" << j.dump();
    if (save) {
      fs::create_directories(save);
      std::ofstream(fs::path(save) / ("seed_" + std::to_string(seed) + ".json")) << portable(j).dump(2) << "\n";
    }
  }
  std::cout << "differential: " << count << " scenes (seeds " << first << ".." << first + count - 1 << "), "
            << agree << " agree, " << failed << " disagree; worst ray " << 100 * worstRay << "% (seed "
            << worstRaySeed << "), worst raster " << 100 * worstRaster << "% (seed " << worstRasterSeed << ")\n";
  fs::remove_all(tmp);
}

// Every saved regression scene (scenes a run of the generator once found disagreeing, kept
// after their cause was fixed).
TEST(Differential, RegressionScenesAgreeWithTheReference) {
  const fs::path dir = kSource / "tests/data/differential";
  size_t n = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (e.path().extension() != ".json") continue;
    std::ifstream f(e.path());
    const nlohmann::json j = nlohmann::json::parse(f);
    const Outcome r = compareScene(j, e.path());
    EXPECT_TRUE(r.what.empty()) << e.path().filename() << ": " << r.what;
    ++n;
  }
  EXPECT_GT(n, 0u);
}

}  // namespace
}  // namespace tegel

// Reference backend (raytrace/reference_backend.cpp): analytic checks on tiny images.
// Every expected value is computed here by hand from docs/scene-format.md's equations (not through
// the code under test), on images small enough to run in milliseconds.
// GCC 12's -Wrestrict misfires inside libstdc++ on short `"literal" + std::string` chains
// (GCC bugzilla 105329); the JSON scenes and command lines here are built that way.
#pragma GCC diagnostic ignored "-Wrestrict"

#include "core/camera.h"
#include "core/render.h"
#include "core/shading.h"
#include "raytrace/reference_backend.h"
#include "raytrace/reference_bvh.h"
#include "raytrace/reference_tracer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <memory>

namespace tegel {
namespace {

struct Rendered {
  std::unique_ptr<Scene> scene;
  RenderOptions opt;
  Framebuffer fb;
  RenderStats stats;
  CameraFrame cam;
  Vec3 at(int x, int y) const {
    const float* p = fb.pixel(x, y);
    return Vec3(p[0], p[1], p[2]);
  }
};

Rendered render(const std::string& json, const std::function<void(RenderOptions&)>& tweak = {}) {
  Rendered r;
  r.scene = std::make_unique<Scene>(loadSceneFromString(json, "test.json"));
  r.opt = optionsFromScene(*r.scene);
  r.opt.backend = "reference";
  r.opt.threads = 2;
  if (tweak) tweak(r.opt);
  Renderer renderer(*r.scene, r.opt, createReferenceBackend());
  renderer.renderFrame(r.scene->camera, r.fb, r.stats);
  r.cam = CameraFrame::make(r.scene->camera, r.opt.width, r.opt.height);
  return r;
}

// Expects a float framebuffer value to equal a double computed by hand (float rounding only).
void expectColour(const Vec3& got, const Vec3& want, const char* what) {
  for (int k = 0; k < 3; ++k)
    EXPECT_NEAR(got[k], want[k], 1e-6 * std::max(1.0, std::abs(want[k]))) << what << " channel " << k;
}

// A sphere of radius 1 at the origin, camera on +z, one point light; 65x37 so that pixel
// (32, 18) has its centre exactly on the optical axis.
std::string sphereScene(const std::string& light, const std::string& material) {
  return R"({ "version": 1,
    "camera": { "eye": [0, 0, 5], "target": [0, 0, 0], "up": [0, 1, 0], "fov_y": 30 },
    "image": { "width": 65, "height": 37, "background": [0.1, 0.2, 0.3] },
    "render": { "specular": "blinn", "max_depth": 3 },
    "ambient": 0.1,
    "lights": [ )" + light + R"( ],
    "materials": { "m": )" + material + R"( },
    "objects": [ { "type": "sphere", "center": [0, 0, 0], "radius": 1, "material": "m" } ] })";
}

TEST(Reference, SphereLitHeadOnMatchesLightingEquationAtCentre) {
  const Rendered r = render(
      sphereScene(R"({ "type": "point", "position": [0, 0, 5], "intensity": 1.0 })",
                  R"({ "diffuse": [0.8, 0.4, 0.2], "specular": 0.5, "shininess": 20 })"));
  // centre ray hits (0, 0, 1): n = l = e = (0, 0, 1): c = cr (ca + cl) + ks cl
  expectColour(r.at(32, 18), Vec3(0.8, 0.4, 0.2) * 1.1 + Vec3(0.5), "centre pixel");
  EXPECT_FLOAT_EQ(r.fb.depth[18 * 65 + 32], 4.0f);
  // off-centre pixel: intersect and light by hand (Blinn-Phong, one light, no shadow possible)
  const int px = 38, py = 14;
  const Vec3 d = glm::normalize(r.cam.rayDirection(px + 0.5, py + 0.5));
  const Vec3 o(0, 0, 5);
  const double b = -glm::dot(o, d), t = b - std::sqrt(b * b - (glm::dot(o, o) - 1));
  const Vec3 p = o + t * d, n = glm::normalize(p), e = -d, l = glm::normalize(Vec3(0, 0, 5) - p);
  const Vec3 h = glm::normalize(e + l);
  const Vec3 want = Vec3(0.8, 0.4, 0.2) * (0.1 + glm::dot(n, l)) + Vec3(0.5) * std::pow(glm::dot(n, h), 20.0);
  expectColour(r.at(px, py), want, "off-centre pixel");
  // a corner pixel misses: background
  expectColour(r.at(0, 0), Vec3(0.1, 0.2, 0.3), "background");
  EXPECT_EQ(r.fb.depth[0], std::numeric_limits<float>::infinity());
  EXPECT_EQ(r.stats.counters.raysPrimary, 65u * 37u);
}

TEST(Reference, DirectionalLightAndPhongSpecular) {
  const Rendered r = render(
      sphereScene(R"({ "type": "directional", "direction": [0, 0, -1], "intensity": 0.5, "color": [1, 0.5, 1] })",
                  R"({ "diffuse": [0.5, 0.5, 0.5], "specular": [0.2, 0.3, 0.4], "shininess": 8 })"),
      [](RenderOptions& o) { o.specular = SpecularModel::Phong; });
  // centre: n.l = 1, r = l, e.r = 1: c = cr (ca + cl) + ks cl
  const Vec3 cl(0.5, 0.25, 0.5);
  expectColour(r.at(32, 18), Vec3(0.5) * (Vec3(0.1) + cl) + Vec3(0.2, 0.3, 0.4) * cl, "centre pixel");
}

// A mirror quad in z = 0 facing the camera, a matte wall behind the camera (lit only by
// its own ambient): every mirror pixel shows kr * wall colour.
std::string mirrorWallScene(const std::string& mirror) {
  return R"({ "version": 1,
    "camera": { "eye": [0, 0, 5], "target": [0, 0, 0], "up": [0, 1, 0], "fov_y": 30 },
    "image": { "width": 64, "height": 36, "background": [0.1, 0.2, 0.3] },
    "render": { "max_depth": 2 },
    "ambient": 0.0,
    "lights": [],
    "materials": {
      "mirror": )" + mirror + R"(,
      "wall": { "diffuse": [0.2, 0.6, 0.3], "ambient": 1.0 } },
    "objects": [
      { "type": "quad", "corners": [[-20, -20, 0], [20, -20, 0], [20, 20, 0], [-20, 20, 0]], "material": "mirror" },
      { "type": "quad", "corners": [[-200, -200, 10], [-200, 200, 10], [200, 200, 10], [200, -200, 10]], "material": "wall" }
    ] })";
}

TEST(Reference, MirrorReflectsWhatItFaces) {
  const Rendered r = render(mirrorWallScene(R"({ "diffuse": [0, 0, 0], "reflect": 0.5 })"));
  for (int y = 0; y < 36; ++y)
    for (int x = 0; x < 64; ++x) expectColour(r.at(x, y), 0.5 * Vec3(0.2, 0.6, 0.3), "mirror pixel");
  EXPECT_EQ(r.stats.counters.raysReflect, 64u * 36u);
  EXPECT_EQ(r.stats.counters.raysRefract, 0u);
}

TEST(Reference, GlassCombinesFresnelReflectionAndTransmission) {
  // a thin glass sheet (one quad: enter, no exit) at normal incidence on the centre pixel:
  // c = 0 + kt F W + kt (1 - F) B, F = 0.04 for ior 1.5; the refracted ray misses (background B)
  const Rendered r = render(mirrorWallScene(R"({ "diffuse": [0, 0, 0], "transmit": 0.5, "ior": 1.5 })"),
                            [](RenderOptions& o) { o.width = 65; o.height = 37; });
  const Vec3 wall(0.2, 0.6, 0.3), bg(0.1, 0.2, 0.3);
  expectColour(r.at(32, 18), 0.5 * 0.04 * wall + 0.5 * 0.96 * bg, "glass centre pixel");
  EXPECT_GT(r.stats.counters.raysRefract, 0u);
}

TEST(Reference, FresnelNormalIncidenceAndTotalInternalReflection) {
  // ((eta - 1) / (eta + 1))^2 = 0.04 entering and leaving
  EXPECT_NEAR(ref::fresnelDielectric(1.0, 1.0 / 1.5), 0.04, 1e-12);
  EXPECT_NEAR(ref::fresnelDielectric(1.0, 1.5), 0.04, 1e-12);
  // beyond the critical angle asin(1/1.5) = 41.81 deg, leaving the glass: R = 1 exactly
  const double critical = std::asin(1.0 / 1.5);
  for (double deg : {41.9, 45.0, 60.0, 89.9}) {
    const double th = deg * M_PI / 180.0;
    EXPECT_EQ(ref::fresnelDielectric(std::cos(th), 1.5), 1.0) << deg;
    const ref::Refraction rf = ref::refract(Vec3(std::sin(th), -std::cos(th), 0), Vec3(0, 1, 0), 1.5);
    EXPECT_TRUE(rf.tir) << deg;
    EXPECT_EQ(rf.fresnel, 1.0);
  }
  EXPECT_LT(ref::fresnelDielectric(std::cos(critical - 1e-3), 1.5), 1.0);
  // 45 deg entering: Snell by hand and the textbook form of the Fresnel equations
  const double thI = M_PI / 4, thT = std::asin(std::sin(thI) / 1.5);
  const double ci = std::cos(thI), ct = std::cos(thT);
  const double rs = (1.0 * ci - 1.5 * ct) / (1.0 * ci + 1.5 * ct);
  const double rp = (1.5 * ci - 1.0 * ct) / (1.5 * ci + 1.0 * ct);
  EXPECT_NEAR(ref::fresnelDielectric(ci, 1.0 / 1.5), 0.5 * (rs * rs + rp * rp), 1e-14);
  const ref::Refraction rf = ref::refract(Vec3(std::sin(thI), -ci, 0), Vec3(0, 1, 0), 1.0 / 1.5);
  ASSERT_FALSE(rf.tir);
  EXPECT_NEAR(rf.dir.x, std::sin(thT), 1e-14);
  EXPECT_NEAR(rf.dir.y, -ct, 1e-14);
  // grazing incidence reflects everything
  EXPECT_NEAR(ref::fresnelDielectric(0.0, 1.0 / 1.5), 1.0, 1e-12);
}

// A lit floor and a mirror sphere; 0 vs 1 bounce differ exactly on the sphere's pixels.
std::string mirrorSphereScene() {
  return R"({ "version": 1,
    "camera": { "eye": [0, 1.5, 5], "target": [0, 0.8, 0], "up": [0, 1, 0], "fov_y": 40 },
    "image": { "width": 64, "height": 36, "background": [0.3, 0.5, 0.8] },
    "render": { "max_depth": 1 },
    "ambient": 0.1,
    "lights": [ { "type": "point", "position": [3, 6, 4], "intensity": 0.9, "shadows": false } ],
    "materials": {
      "mirror": { "diffuse": [0.1, 0.1, 0.1], "specular": 0.5, "shininess": 50, "reflect": 0.8 },
      "floor": { "diffuse": { "checker": { "a": [0.9, 0.9, 0.9], "b": [0.8, 0.1, 0.1], "scale": 0.5 } } } },
    "objects": [
      { "type": "quad", "corners": [[-8, 0, -8], [-8, 0, 8], [8, 0, 8], [8, 0, -8]], "material": "floor" },
      { "type": "sphere", "center": [0.3, 0.9, 0], "radius": 0.9, "material": "mirror" }
    ] })";
}

TEST(Reference, MaxDepthZeroVersusOneDiffersExactlyOnTheMirror) {
  const Rendered d0 = render(mirrorSphereScene(), [](RenderOptions& o) { o.maxDepth = 0; });
  const Rendered d1 = render(mirrorSphereScene());
  EXPECT_EQ(d0.stats.counters.raysReflect, 0u);
  int mirrorPixels = 0;
  for (int y = 0; y < 36; ++y)
    for (int x = 0; x < 64; ++x) {
      // does the centre ray hit the sphere? (distance of the centre from the ray vs radius)
      const Vec3 d = glm::normalize(d1.cam.rayDirection(x + 0.5, y + 0.5));
      const Vec3 oc = Vec3(0.3, 0.9, 0) - d1.cam.eye;
      const double dist = glm::length(oc - glm::dot(oc, d) * d);
      if (std::abs(dist - 0.9) < 1e-9) continue;  // tangent ray: undecided
      const bool onMirror = dist < 0.9;
      mirrorPixels += onMirror;
      const bool differs = d0.at(x, y) != d1.at(x, y);
      EXPECT_EQ(differs, onMirror) << "pixel " << x << "," << y;
    }
  EXPECT_GT(mirrorPixels, 100);
  EXPECT_EQ(d1.stats.counters.raysReflect, uint64_t(mirrorPixels));
}

// A floor, a blocker above it and a point light above the blocker.
std::string shadowScene(bool shadows) {
  return R"({ "version": 1,
    "camera": { "eye": [0, 4, 6], "target": [0, 0, 0], "up": [0, 1, 0], "fov_y": 50 },
    "image": { "width": 64, "height": 36, "background": [0.3, 0.5, 0.8] },
    "render": { "max_depth": 2 },
    "ambient": 0.2,
    "lights": [ { "type": "point", "position": [0, 5, 0], "intensity": 1.0, "shadows": )" +
         std::string(shadows ? "true" : "false") + R"( } ],
    "materials": { "floor": { "diffuse": [0.5, 0.5, 0.5] }, "blocker": { "diffuse": [0.9, 0.1, 0.1] } },
    "objects": [
      { "type": "quad", "corners": [[-8, 0, -8], [-8, 0, 8], [8, 0, 8], [8, 0, -8]], "material": "floor" },
      { "type": "quad", "corners": [[-0.5, 2.5, -0.5], [-0.5, 2.5, 0.5], [0.5, 2.5, 0.5], [0.5, 2.5, -0.5]], "material": "blocker" }
    ] })";
}

TEST(Reference, ShadowedPointIsAmbientOnly) {
  const Rendered r = render(shadowScene(true));
  // the blocker's shadow covers |x|, |z| < 1 on the floor; (0, 0, 0.3) is inside, visible
  double x, y, depth;
  ASSERT_TRUE(r.cam.project(Vec3(0, 0, 0.3), x, y, depth));
  expectColour(r.at(int(x), int(y)), Vec3(0.5 * 0.2), "shadowed floor");
  // (2.5, 0, 0) is lit: cr (ca + cl n.l) with the hit point computed by hand
  ASSERT_TRUE(r.cam.project(Vec3(2.5, 0, 0), x, y, depth));
  const int px = int(x), py = int(y);
  const Vec3 d = glm::normalize(r.cam.rayDirection(px + 0.5, py + 0.5));
  const Vec3 p = r.cam.eye + (-r.cam.eye.y / d.y) * d;
  const double cosNL = glm::normalize(Vec3(0, 5, 0) - p).y;
  expectColour(r.at(px, py), Vec3(0.5 * (0.2 + cosNL)), "lit floor");
  EXPECT_GT(r.stats.counters.raysShadow, 0u);

  // the same scene without shadows: the shadowed point is lit, and no shadow ray is traced
  const Rendered u = render(shadowScene(false));
  ASSERT_TRUE(u.cam.project(Vec3(0, 0, 0.3), x, y, depth));
  EXPECT_GT(u.at(int(x), int(y)).x, 0.5 * 0.2 + 0.1);
  EXPECT_EQ(u.stats.counters.raysShadow, 0u);
}

TEST(Reference, NoShadowRaysForASingleConvexObject) {
  const Rendered r = render(
      sphereScene(R"({ "type": "point", "position": [2, 3, 5], "intensity": 1.0, "shadows": true })",
                  R"({ "diffuse": [0.8, 0.4, 0.2] })"));
  EXPECT_FALSE(r.stats.effects.has(kShadows));
  EXPECT_EQ(r.stats.counters.raysShadow, 0u);
}

TEST(Reference, NoSecondaryRaysWithoutMirrorsOrGlass) {
  const Rendered r = render(shadowScene(true));
  EXPECT_EQ(r.stats.counters.raysReflect, 0u);
  EXPECT_EQ(r.stats.counters.raysRefract, 0u);
  EXPECT_EQ(r.stats.counters.raysPrimary, 64u * 36u);
  // every primary hit is shaded once; cost counts primary + shadow rays per pixel
  uint64_t cost = 0;
  for (uint32_t c : r.fb.cost) cost += c;
  EXPECT_EQ(cost, r.stats.counters.rays());
  EXPECT_GT(r.stats.counters.samplesShaded, 0u);
  EXPECT_LE(r.stats.counters.samplesShaded, 64u * 36u);
}

// One big triangle facing the camera, vertex normals tilted apart.
std::string triangleScene(const std::string& shading) {
  return R"({ "version": 1,
    "camera": { "eye": [0, 0, 4], "target": [0, 0, 0], "up": [0, 1, 0], "fov_y": 60 },
    "image": { "width": 64, "height": 36, "background": [0, 0, 0] },
    "render": { "shading": ")" + shading + R"(", "max_depth": 0 },
    "ambient": 0.05,
    "lights": [ { "type": "point", "position": [1, 2, 3], "intensity": 1.0 } ],
    "materials": { "m": { "diffuse": [0.7, 0.5, 0.3], "specular": 0.4, "shininess": 10 } },
    "objects": [ { "type": "triangles", "positions": [[-2, -1.5, 0], [2, -1.5, 0], [0, 1.5, 0]],
      "indices": [[0, 1, 2]], "normals": [[-0.5, 0, 1], [0.5, 0, 1], [0, 0.6, 1]], "material": "m" } ] })";
}

TEST(Reference, FlatShadingIsOneColourPerTriangleFromTheCentroid) {
  const Rendered r = render(triangleScene("flat"));
  const ShadingSetup s = ShadingSetup::make(*r.scene, SpecularModel::Blinn, MathMode::Exact, Vec3(0.0));
  const Vec3 centroid(0, -0.5, 0);
  const Vec3 want = shadeReference(s, centroid, Vec3(0, 0, 1), r.cam.eye - centroid, 0);
  int covered = 0;
  for (int y = 0; y < 36; ++y)
    for (int x = 0; x < 64; ++x)
      if (std::isfinite(r.fb.depth[y * 64 + x])) {
        ++covered;
        expectColour(r.at(x, y), want, "flat pixel");
      }
  EXPECT_GT(covered, 300);
}

TEST(Reference, GouraudInterpolatesVertexColours) {
  const Rendered r = render(triangleScene("gouraud"));
  const ShadingSetup s = ShadingSetup::make(*r.scene, SpecularModel::Blinn, MathMode::Exact, Vec3(0.0));
  const Vec3 v[3] = {{-2, -1.5, 0}, {2, -1.5, 0}, {0, 1.5, 0}};
  const Vec3 n[3] = {{-0.5, 0, 1}, {0.5, 0, 1}, {0, 0.6, 1}};
  Vec3 c[3];
  for (int k = 0; k < 3; ++k) c[k] = shadeReference(s, v[k], glm::normalize(n[k]), r.cam.eye - v[k], 0);
  for (int y = 0; y < 36; y += 5)
    for (int x = 0; x < 64; x += 5) {
      if (!std::isfinite(r.fb.depth[y * 64 + x])) continue;
      // barycentrics of the hit in the plane z = 0, by hand (2D areas)
      const Vec3 d = glm::normalize(r.cam.rayDirection(x + 0.5, y + 0.5));
      const Vec3 p = r.cam.eye + (-r.cam.eye.z / d.z) * d;
      auto area = [](const Vec3& a, const Vec3& b, const Vec3& q) {
        return (b.x - a.x) * (q.y - a.y) - (b.y - a.y) * (q.x - a.x);
      };
      const double total = area(v[0], v[1], v[2]);
      const double b0 = area(v[1], v[2], p) / total, b1 = area(v[2], v[0], p) / total;
      expectColour(r.at(x, y), b0 * c[0] + b1 * c[1] + (1 - b0 - b1) * c[2], "gouraud pixel");
    }
}

TEST(Reference, PhongInterpolatesNormalsPerPixel) {
  const Rendered phong = render(triangleScene("phong"));
  const Rendered gouraud = render(triangleScene("gouraud"));
  const ShadingSetup s = ShadingSetup::make(*phong.scene, SpecularModel::Blinn, MathMode::Exact, Vec3(0.0));
  // at the pixel over the triangle's centroid region, Phong = lighting with the interpolated normal
  const int x = 32, y = 22;
  const Vec3 d = glm::normalize(phong.cam.rayDirection(x + 0.5, y + 0.5));
  const Vec3 p = phong.cam.eye + (-phong.cam.eye.z / d.z) * d;
  const Vec3 v[3] = {{-2, -1.5, 0}, {2, -1.5, 0}, {0, 1.5, 0}};
  const Vec3 n[3] = {{-0.5, 0, 1}, {0.5, 0, 1}, {0, 0.6, 1}};
  auto area = [](const Vec3& a, const Vec3& b, const Vec3& q) {
    return (b.x - a.x) * (q.y - a.y) - (b.y - a.y) * (q.x - a.x);
  };
  const double total = area(v[0], v[1], v[2]);
  const double b0 = area(v[1], v[2], p) / total, b1 = area(v[2], v[0], p) / total, b2 = 1 - b0 - b1;
  const Vec3 ns = glm::normalize(b0 * glm::normalize(n[0]) + b1 * glm::normalize(n[1]) + b2 * glm::normalize(n[2]));
  expectColour(phong.at(x, y), shadeReference(s, p, ns, -d, 0), "phong pixel");
  // and it is not the Gouraud answer (the specular lobe is non-linear)
  EXPECT_GT(glm::length(phong.at(x, y) - gouraud.at(x, y)), 1e-3);
}

TEST(Reference, OutputIsFiniteAndStatsCarryTheBvh) {
  const Rendered r = render(mirrorSphereScene(), [](RenderOptions& o) { o.spp = 4; });
  EXPECT_EQ(r.fb.firstInvalidPixel(), std::make_pair(-1, -1));
  ASSERT_TRUE(r.stats.extra.contains("reference"));
  EXPECT_GT(r.stats.extra["reference"]["bvh_nodes"].get<int>(), 0);
  EXPECT_EQ(r.stats.counters.raysPrimary, 4u * 64u * 36u);
}

}  // namespace
}  // namespace tegel

namespace tegel {
namespace {

// H3: no self-shadowing (acne) on a lit plane, also far from the origin, at grazing light.
TEST(Reference, NoShadowAcneOnAFarPlaneAtGrazingLight) {
  for (double offset : {0.0, 1e5})
    for (double elevationDeg : {45.0, 1.0}) {
      const double el = elevationDeg * M_PI / 180;
      auto at = [&](double x, double y, double z) {
        return "[" + std::to_string(x + offset) + ", " + std::to_string(y) + ", " + std::to_string(z + offset) + "]";
      };
      const std::string json = R"({ "version": 1,
        "camera": { "eye": )" + at(0, 3, 8) + R"(, "target": )" + at(0, 0, 0) + R"(, "up": [0, 1, 0], "fov_y": 40 },
        "image": { "width": 64, "height": 36, "background": [0, 0, 0] },
        "render": { "max_depth": 0 },
        "ambient": 0.1,
        "lights": [ { "type": "directional", "direction": [)" + std::to_string(-std::cos(el)) + ", " +
                               std::to_string(-std::sin(el)) + R"(, 0] } ],
        "materials": { "m": { "diffuse": [0.5, 0.5, 0.5] } },
        "objects": [
          { "type": "quad", "corners": [)" + at(-1000, 0, -1000) + ", " + at(-1000, 0, 1000) + ", " +
                               at(1000, 0, 1000) + ", " + at(1000, 0, -1000) + R"(], "material": "m" },
          { "type": "sphere", "center": )" + at(0, 1, -500) + R"(, "radius": 1, "material": "m" } ] })";
      const Rendered r = render(json);
      ASSERT_TRUE(r.stats.effects.has(kShadows));
      const Vec3 want(0.5 * (0.1 + std::sin(el)));
      int plane = 0;
      for (int y = 0; y < 36; ++y)
        for (int x = 0; x < 64; ++x) {
          if (!std::isfinite(r.fb.depth[y * 64 + x]) || r.fb.depth[y * 64 + x] > 400) continue;
          ++plane;
          const Vec3 c = r.at(x, y);
          EXPECT_NEAR(c.x, want.x, 1e-4 * want.x) << "offset " << offset << " elevation " << elevationDeg
                                                  << " pixel " << x << "," << y;
        }
      EXPECT_GT(plane, 64 * 36 / 3);
    }
}

// H1: rays from inside a closed icosphere always hit it, also far from the origin.
TEST(Reference, WatertightClosedMeshFromInside) {
  for (const Vec3 centre : {Vec3(0, 0, 0), Vec3(148376, 1234, -223423)}) {
    const std::string c = "[" + std::to_string(centre.x) + ", " + std::to_string(centre.y) + ", " + std::to_string(centre.z) + "]";
    const Scene scene = loadSceneFromString(R"({ "version": 1,
      "camera": { "eye": [0, 0, 5], "target": [0, 0, 0], "up": [0, 1, 0], "fov_y": 40 },
      "materials": { "m": {} },
      "objects": [ { "type": "icosphere", "center": )" + c + R"(, "radius": 2, "subdivisions": 4, "material": "m" } ] })",
                                            "watertight.json");
    ref::RefBvh bvh;
    bvh.build(scene);
    Counters counters;
    uint64_t state = 12345;
    auto uniform = [&] {  // xorshift64*, fixed seed
      state ^= state >> 12;
      state ^= state << 25;
      state ^= state >> 27;
      return double((state * 2685821657736338717ull) >> 11) * 0x1.0p-53;
    };
    int misses = 0;
    for (int i = 0; i < 20000; ++i) {
      const Vec3 o = centre + Vec3(uniform() - 0.5, uniform() - 0.5, uniform() - 0.5);
      const Vec3 d = glm::normalize(Vec3(uniform() - 0.5, uniform() - 0.5, uniform() - 0.5));
      ref::BvhHit h;
      misses += !bvh.intersect(ref::RefRay::make(o, d), std::numeric_limits<double>::infinity(), h, counters);
    }
    EXPECT_EQ(misses, 0) << "centre " << c;
  }
}

// H2: the BVH finds exactly the closest hit a brute-force loop finds (same primitive, same t).
TEST(Reference, BvhClosestHitEqualsBruteForce) {
  const Scene scene = loadSceneFromString(R"({ "version": 1,
    "camera": { "eye": [0, 0, 5], "target": [0, 0, 0], "up": [0, 1, 0], "fov_y": 40 },
    "materials": { "m": {} },
    "objects": [ { "type": "terrain", "size": 24, "extent": 3, "height": 1.5, "seed": 3, "material": "m" },
                 { "type": "icosphere", "center": [0, 1, 0], "radius": 0.7, "subdivisions": 2, "material": "m" },
                 { "type": "sphere", "center": [1, 1.5, 1], "radius": 0.5, "material": "m" },
                 { "type": "box", "min": [-2, 0, -2], "max": [-1, 2, -1], "material": "m" } ] })",
                                          "bvh.json");
  ref::RefBvh bvh;
  bvh.build(scene);
  uint64_t state = 777;
  auto uniform = [&] {
    state ^= state >> 12;
    state ^= state << 25;
    state ^= state >> 27;
    return double((state * 2685821657736338717ull) >> 11) * 0x1.0p-53;
  };
  const uint32_t nTri = uint32_t(bvh.triangleCount());
  int hits = 0;
  for (int i = 0; i < 3000; ++i) {
    const Vec3 o(6 * uniform() - 3, 4 * uniform() - 0.5, 6 * uniform() - 3);
    Vec3 d(uniform() - 0.5, uniform() - 0.5, uniform() - 0.5);
    if (i % 10 == 0) d = Vec3(0, -1, 0);  // axis-aligned: zero direction components
    d = glm::normalize(d);
    const ref::RefRay ray = ref::RefRay::make(o, d);
    // brute force
    double bestT = std::numeric_limits<double>::infinity();
    int64_t best = -1;
    for (uint32_t p = 0; p < nTri; ++p) {
      const ref::RefTriangle& t = bvh.triangle(p);
      ref::TriangleHit th;
      if (ref::intersectTriangle(ray, t.v0, t.v1, t.v2, bestT, th) && th.t < bestT) bestT = th.t, best = p;
    }
    for (uint32_t s = 0; s < scene.spheres.size(); ++s) {
      double t;
      if (ref::intersectSphere(ray, scene.spheres[s].center, scene.spheres[s].radius, bestT, t) && t < bestT)
        bestT = t, best = nTri + s;
    }
    Counters c;
    ref::BvhHit h;
    const bool found = bvh.intersect(ray, std::numeric_limits<double>::infinity(), h, c);
    ASSERT_EQ(found, best >= 0) << "ray " << i;
    if (!found) continue;
    ++hits;
    EXPECT_EQ(h.t, bestT) << "ray " << i;  // bit for bit (the primitive may differ only on a tie)
    EXPECT_EQ(bvh.occluded(ray, std::numeric_limits<double>::infinity(), c), true);
  }
  EXPECT_GT(hits, 1000);
}

}  // namespace
}  // namespace tegel

// H18, small objects on a huge floor (docs/hard-cases.md): a mirror sphere and a glass
// sphere with a point light's shadows on a checkered floor from 1e1 to 1e7 times their
// size, at two scales and two distances from the origin. Secondary rays must start off a
// surface by the error of that hit alone (raytrace/ray_offset.h, split_triangles.h), never
// by a quantity of the scene's extent: no acne, no displaced shadows or refraction, judged
// against the reference (double precision) by the differential criterion, at most 0.5% of
// the pixels off by more than 0.05. Every SIMD target, 1 and 2 threads; the rasterizer
// (local lighting) also draws the floor, two-sided (cull_backfaces "auto"), against the
// reference's local lighting.
#include "hard_case_util.h"

#include "../pixel_agreement.h"

namespace tegel::hc {
namespace {

std::string floorScene(double floorHalf, double s, const Vec3& o, int maxDepth, bool shadows) {
  auto P = [&](double x, double y, double z) { return vec(o + s * Vec3(x, y, z)); };
  const double F = floorHalf * s;
  return R"({ "version": 1,
    "camera": { "eye": )" + P(0, 1.6, 4) + R"(, "target": )" + P(0, 0.9, -2) + R"(, "up": [0, 1, 0], "fov_y": 40 },
    "image": { "width": 160, "height": 90, "background": [0.35, 0.55, 0.95] },
    "render": { "shading": "phong", "specular": "blinn", "max_depth": )" + std::to_string(maxDepth) + R"(, "spp": 1 },
    "ambient": 0,
    "lights": [ { "type": "point", "position": )" + P(4, 7, 3) + R"(, "shadows": )" + (shadows ? "true" : "false") + R"( } ],
    "materials": {
      "floor": { "diffuse": { "checker": { "a": [0.85, 0.12, 0.08], "b": [0.9, 0.85, 0.15], "scale": )" + num(s) + R"( } }, "ambient": 0.15 },
      "mirror": { "diffuse": [0.08, 0.08, 0.08], "ambient": 0.1, "specular": 0.6, "shininess": 100, "reflect": 0.85 },
      "glass": { "diffuse": [0, 0, 0], "ambient": 0, "specular": 0.8, "shininess": 300, "transmit": 1, "ior": 1.5 } },
    "objects": [
      { "type": "quad", "material": "floor", "corners": [)" +
         vec(o + Vec3(-F, 0, -F)) + ", " + vec(o + Vec3(F, 0, -F)) + ", " + vec(o + Vec3(F, 0, F)) + ", " + vec(o + Vec3(-F, 0, F)) + R"(] },
      { "type": "sphere", "center": )" + P(-0.9, 1, -2.5) + R"(, "radius": )" + num(s) + R"(, "material": "mirror" },
      { "type": "sphere", "center": )" + P(0.75, 0.75, -0.6) + R"(, "radius": )" + num(0.75 * s) + R"(, "material": "glass" } ] })";
}

struct Place {
  double scale;
  Vec3 origin;
};
const Place kPlaces[] = {{1.0, Vec3(0)}, {1e-3, Vec3(2e3, -50, 7e2)}};

// fn(place, ratio) for both places and floors of 1e1..1e7 times the objects (every `step`-th decade)
void forEachFloor(double step, const std::function<void(const Place&, double)>& fn) {
  for (const Place& pl : kPlaces)
    for (double ratio = 1e1; ratio <= 1e7 * 1.01; ratio *= step) {
      SCOPED_TRACE("floor " + num(ratio) + " x, scale " + num(pl.scale));
      fn(pl, ratio);
    }
}

TEST(H18HugeFloor, RayBackendAgreesWithTheReferenceForFloorsUpTo1e7) {
  double worst = 0;
  forEachFloor(10, [&](const Place& pl, double ratio) {
      const Scene s = sceneFromJson(floorScene(ratio, pl.scale, pl.origin, 4, true));
      const Rendered ref = render(s, "reference", 2);
      forEachConfig([&](const Config& c) {
        const Rendered ray = render(s, "ray", c.threads);
        HC_EXPECT_FINITE(ray.fb);
        const double off = fractionOff(ref.fb, ray.fb);
        worst = std::max(worst, off);
        EXPECT_LE(off, 0.005);
        // the same work: every shadow ray of the reference is traced (a few differ at edges)
        EXPECT_NEAR(double(ray.stats.counters.raysShadow), double(ref.stats.counters.raysShadow),
                    0.005 * double(ref.stats.counters.raysShadow));
      });
  });
  std::printf("H18 ray vs reference: worst %.4f%% of pixels off\n", 100 * worst);
}

// Shadows only (max_depth 0): what the floor's own shadow rays do, at every floor size.
TEST(H18HugeFloor, ShadowsOnlyAgreeAndTheFloorHasNoAcne) {
  forEachFloor(10, [&](const Place& pl, double ratio) {
      const Scene s = sceneFromJson(floorScene(ratio, pl.scale, pl.origin, 0, true));
      const Scene lit = sceneFromJson(floorScene(ratio, pl.scale, pl.origin, 0, false));
      const Rendered ref = render(s, "reference", 2);
      const Rendered ray = render(s, "ray", 2);
      const Rendered ray0 = render(lit, "ray", 2);
      EXPECT_LE(fractionOff(ref.fb, ray.fb), 0.005);
      // acne: a floor pixel darker with shadows than without, where the reference is lit
      size_t acne = 0;
      for (size_t i = 0; i < ref.fb.rgb.size(); i += 3) {
        const bool refLit = std::abs(ref.fb.rgb[i] - ray0.fb.rgb[i]) < 1e-3f;
        acne += refLit && ray.fb.rgb[i] < ray0.fb.rgb[i] - 0.02f ? 1 : 0;
      }
      EXPECT_EQ(acne, 0u);
  });
}

TEST(H18HugeFloor, RasterDrawsTheOpenFloorAndAgreesWithLocalLighting) {
  forEachFloor(100, [&](const Place& pl, double ratio) {
      const Scene s = sceneFromJson(floorScene(ratio, pl.scale, pl.origin, 0, false));
      const Rendered ref = render(s, "reference", 2);
      forEachConfig([&](const Config& c) {
        const Rendered ras = render(s, "raster", c.threads);
        // the floor is open: drawn two-sided; the spheres are closed and seen from outside
        const auto& cull = ras.stats.extra["raster"]["cull"];
        EXPECT_EQ(cull["two_sided_open"], 1);
        EXPECT_EQ(cull["objects_culled"], 2);
        // sphere silhouettes are tessellated: a few pixels at their rims
        EXPECT_LE(fractionOff(ref.fb, ras.fb), 0.01);
      });
  });
}

}  // namespace
}  // namespace tegel::hc

// The packet ray tracer backend (issue 4 "Must show"): watertightness, no acne at any scale,
// shadow terminator, refraction and total internal reflection against the reference,
// agreement with the reference on whitted.json and cornell.json at 640x360 (pixels and
// ray counts),
// bit-identical images for any thread count and tile size, effect-specialised kernels and
// counters.
#include "cli/backends.h"
#include "core/camera.h"
#include "core/geometry.h"
#include "core/image_io.h"
#include "core/image_metrics.h"
#include "core/render.h"
#include "core/shading.h"
#include "raster/raster_backend.h"
#include "raytrace/bvh.h"
#include "raytrace/ray_backend.h"
#include "raytrace/ray_offset.h"
#include "raytrace/ray_surface.h"
#include "raytrace/reference_backend.h"
#include "raytrace/traverse.h"
#include "tests/pixel_agreement.h"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <random>

namespace tegel {
namespace {

const std::filesystem::path kScenes = std::filesystem::path(TEGEL_SOURCE_DIR) / "scenes";

struct Rendered {
  Framebuffer fb;
  RenderStats stats;
};

Rendered render(const Scene& scene, const RenderOptions& opt, bool reference = false) {
  Renderer r(scene, opt, createBackend(reference ? "reference" : "ray", opt.knobs));
  Rendered out;
  r.renderFrame(scene.camera, out.fb, out.stats);
  return out;
}

RenderOptions smallOptions(const Scene& s, int w = 160, int h = 90) {
  RenderOptions o = optionsFromScene(s);
  o.width = w;
  o.height = h;
  o.threads = 2;
  return o;
}

// On failure, leaves the images next to the test binary for a look.
void dumpOnFailure(const std::string& name, const Framebuffer& test, const Framebuffer* ref) {
  if (!::testing::Test::HasFailure()) return;
  writeImage(name + "_ray.png", test);
  if (ref) writeImage(name + "_reference.png", *ref);
}

// Relative difference of two ray counts (0 when both are 0).
double countDiff(uint64_t a, uint64_t b) {
  return a == b ? 0.0 : std::abs(double(a) - double(b)) / double(std::max(a, b));
}

double psnr(const Framebuffer& ref, const Framebuffer& test) {
  return computeSimpleMetrics(toImage(ref), toImage(test)).psnr;
}

Material grey() {
  Material m;
  m.name = "grey";
  m.diffuse = Vec3(0.7);
  return m;
}

Scene baseScene() {
  Scene s;
  s.file = "test.json";
  s.image.width = 160;
  s.image.height = 90;
  s.image.background = Vec3(1, 0, 1);
  s.render.maxDepth = 2;
  s.materials.push_back(grey());
  return s;
}

// ----------------------------------------------------------------------------------------
// Watertightness

// Camera inside closed icospheres and boxes, random orientations and subdivision levels:
// every primary ray hits (no background pixel, finite depth everywhere).
TEST(RayWatertight, CameraInsideClosedMeshes) {
  std::mt19937 rng(2024);
  std::uniform_real_distribution<double> ang(0, 360), u(-1, 1);
  for (int trial = 0; trial < 12; ++trial) {
    Scene s = baseScene();
    Mesh m = trial % 2 == 0 ? makeIcosphere(trial / 2 % 5) : makeBox(Vec3(-1, -0.7, -1.3), Vec3(1, 0.7, 1.3));
    const double scale = std::pow(10.0, trial % 3 * 2 - 2);  // 0.01, 1, 100
    transformMesh(m, makeTransform(Vec3(u(rng), u(rng), u(rng)) * scale * 10.0,
                                   Vec3(ang(rng), ang(rng), ang(rng)), Vec3(scale)));
    // eye strictly inside: near the centre of the solid
    Vec3 c(0.0);
    for (const Vec3& p : m.positions) c += p;
    c /= double(m.positions.size());
    s.meshes.push_back(m);
    s.camera.eye = c + Vec3(u(rng), u(rng), u(rng)) * 0.2 * scale;
    s.camera.target = s.camera.eye + Vec3(u(rng), u(rng), u(rng));
    s.camera.fovY = 120;
    s.ambient = 0.5;
    const Rendered r = render(s, smallOptions(s));
    size_t misses = 0;
    for (float d : r.fb.depth) misses += !std::isfinite(d);
    EXPECT_EQ(misses, 0u) << "trial " << trial;
    dumpOnFailure("watertight_" + std::to_string(trial), r.fb, nullptr);
  }
}

// Rays aimed exactly at the shared vertices and at points of shared edges of a mesh, from
// random outside origins, single rays and packets: every one hits.
TEST(RayWatertight, RaysAtSharedVerticesAndEdgesHit) {
  Mesh m = makeIcosphere(3);
  transformMesh(m, makeTransform(Vec3(0.3, -0.2, 0.1), Vec3(17, 33, 71), Vec3(1.7)));
  BvhInput in;
  for (const auto& t : m.indices)
    for (int k = 0; k < 3; ++k)
      for (int a = 0; a < 3; ++a) in.triVerts.push_back(float(m.positions[t[k]][a]));
  Bvh8 bvh;
  bvh.build(in, 16, 2);
  std::vector<std::array<float, 3>> targets;
  for (const Vec3& p : m.positions) targets.push_back({float(p.x), float(p.y), float(p.z)});
  for (const auto& t : m.indices)
    for (int k = 0; k < 3; ++k) {
      const Vec3& a = m.positions[t[k]];
      const Vec3& b = m.positions[t[(k + 1) % 3]];
      for (double f : {0.5, 0.25, 1.0 / 3.0}) {
        const Vec3 p = a + f * (b - a);
        targets.push_back({float(p.x), float(p.y), float(p.z)});
      }
    }
  std::mt19937 rng(7);
  std::normal_distribution<float> g;
  size_t missesSingle = 0, missesPacket = 0;
  TraversalCounters tc;
  RayPacket pk;
  int lane = 0;
  auto flush = [&] {
    if (lane == 0) return;
    HitPacket hp;
    const uint32_t active = (1u << lane) - 1u;
    intersectPacket(bvh, pk, active, hp, tc);
    for (int i = 0; i < lane; ++i) missesPacket += hp.prim[i] == kNoHit;
    lane = 0;
  };
  const Vec3 centre = glm::dvec3(makeTransform(Vec3(0.3, -0.2, 0.1), Vec3(17, 33, 71), Vec3(1.7)) *
                                 glm::dvec4(0, 0, 0, 1));
  for (const auto& t : targets) {
    // origin outside, within 60 degrees of the outward direction at the target, so the ray
    // crosses the surface exactly there (not tangentially at the silhouette)
    Vec3 out = glm::normalize(Vec3(t[0], t[1], t[2]) - centre);
    Vec3 jit(g(rng), g(rng), g(rng));
    jit -= glm::dot(jit, out) * out;
    const Vec3 o = Vec3(t[0], t[1], t[2]) + 6.0 * glm::normalize(out + 0.5 * jit);
    Ray1 r;
    for (int a = 0; a < 3; ++a) {
      r.o[a] = float(o[a]);
      r.d[a] = t[a] - r.o[a];
    }
    Hit1 h;
    intersectRays(bvh, &r, &h, 1, tc);
    missesSingle += h.prim == kNoHit;
    // a packet of rays from origins near each other toward neighbouring targets
    for (int a = 0; a < 3; ++a) {
      pk.o[a][lane] = r.o[a];
      pk.d[a][lane] = r.d[a];
    }
    pk.tmax[lane] = kRayInf;
    if (++lane == kPacketSize) flush();
  }
  flush();
  EXPECT_EQ(missesSingle, 0u) << "of " << targets.size();
  EXPECT_EQ(missesPacket, 0u) << "of " << targets.size();
}

// ----------------------------------------------------------------------------------------
// Self-intersection

// A plane lit by a point light with nothing in between, at scene scales 1e-3, 1 and 1e5 and
// far from the origin: no shadowed pixel (the image equals the one without shadow rays).
// The second object (a small box under the plane) only makes the shadow effect active.
TEST(RayAcne, LitPlaneHasNoShadowedPixelsAtAnyScale) {
  struct Case {
    double scale;
    Vec3 at;
  };
  for (const Case& c : {Case{1e-3, Vec3(0.0)}, Case{1.0, Vec3(0.0)}, Case{1e5, Vec3(0.0)},
                        Case{1.0, Vec3(1e5, -3e4, 2e5)}, Case{1e-3, Vec3(10, 20, -5)}}) {
    Scene s = baseScene();
    const double k = c.scale;
    auto P = [&](double x, double y, double z) { return c.at + k * Vec3(x, y, z); };
    Mesh plane = makeQuad({P(-5, 0, -5), P(-5, 0, 5), P(5, 0, 5), P(5, 0, -5)});
    plane.material = 0;
    s.meshes.push_back(plane);
    s.meshes.push_back(makeBox(P(-0.2, -2, -0.2), P(0.2, -1, 0.2)));
    s.camera.eye = P(0, 3, 6);
    s.camera.target = P(0, 0, 0);
    // low light: grazing incidence is where acne shows first
    Light L;
    L.position = P(-20, 1.5, -10);
    s.lights.push_back(L);
    s.ambient = 0.05;
    const RenderOptions o = smallOptions(s);
    const Rendered lit = render(s, o);
    ASSERT_TRUE(lit.stats.effects.has(kShadows));
    EXPECT_GT(lit.stats.counters.raysShadow, 0u);
    Scene noShadow = s;
    noShadow.lights[0].shadows = false;
    const Rendered ref = render(noShadow, o);
    size_t shadowed = 0;
    for (size_t i = 0; i < lit.fb.rgb.size(); i += 3)
      shadowed += lit.fb.rgb[i] != ref.fb.rgb[i] || lit.fb.rgb[i + 1] != ref.fb.rgb[i + 1];
    EXPECT_EQ(shadowed, 0u) << "scale " << c.scale << " at " << c.at.x;
    dumpOnFailure("acne_" + std::to_string(int(std::log10(c.scale))), lit.fb, &ref.fb);
  }
}

// Shadow terminator: an analytic sphere never shadows itself; a coarse Phong-shaded
// icosphere with the terminator fix shows no self-shadow speckles on its lit side (and
// fewer shadowed pixels than without the fix). Silhouette pixels are left out: there the
// interpolated normal can face away from the eye and two-sided lighting flips it toward
// the light, which shadow rays then correctly find blocked.
TEST(RayAcne, SphereTerminatorWithoutSpeckles) {
  auto shadowedPixels = [](bool analytic, bool fix, size_t& speckles, double& brightest) {
    Scene s = baseScene();
    if (analytic) {
      Sphere sp;
      sp.radius = 1;
      s.spheres.push_back(sp);
    } else {
      s.meshes.push_back(makeIcosphere(1));  // 80 triangles: a strongly faceted terminator
    }
    s.meshes.push_back(makeBox(Vec3(-20, -9, -20), Vec3(-19, -8, -19)));  // out of the way
    s.camera.eye = Vec3(0, 0, 4);
    s.camera.target = Vec3(0, 0, 0);
    s.camera.fovY = 35;
    Light L;
    L.position = Vec3(30, 3, 1);  // from the side: the terminator runs down the middle
    s.lights.push_back(L);
    s.ambient = 0.0;
    RenderOptions o = smallOptions(s);
    o.knobs["terminator_fix"] = fix;
    const Rendered lit = render(s, o);
    Scene noShadow = s;
    noShadow.lights[0].shadows = false;
    const Rendered ref = render(noShadow, o);
    const int w = lit.fb.width, h = lit.fb.height;
    // silhouette radius in pixels: asin(1/4) seen with a 35 degree field of view
    const double radius = std::tan(std::asin(0.25)) / std::tan(17.5 * M_PI / 180.0) * h / 2;
    auto differs = [&](int x, int y) {
      const double dx = x + 0.5 - w / 2.0, dy = y + 0.5 - h / 2.0;
      if (std::sqrt(dx * dx + dy * dy) > radius - 3.0) return false;
      const float* a = lit.fb.pixel(x, y);
      const float* b = ref.fb.pixel(x, y);
      return a[0] != b[0] || a[1] != b[1] || a[2] != b[2];
    };
    size_t diff = 0;
    speckles = 0;
    brightest = 0;
    double maxLum = 0;
    for (size_t i = 1; i < ref.fb.rgb.size(); i += 3) maxLum = std::max(maxLum, double(ref.fb.rgb[i]));
    for (int y = 1; y < h - 1; ++y)
      for (int x = 1; x < w - 1; ++x) {
        if (!differs(x, y)) continue;
        ++diff;
        brightest = std::max(brightest, double(ref.fb.pixel(x, y)[1]) / maxLum);
        int around = 0;
        for (auto [dx, dy] : {std::pair{1, 0}, {-1, 0}, {0, 1}, {0, -1}}) around += differs(x + dx, y + dy);
        speckles += around == 0;
      }
    return diff;
  };
  size_t speckles = 0;
  double brightest = 0;
  EXPECT_EQ(shadowedPixels(true, true, speckles, brightest), 0u) << "analytic sphere shadows itself";
  const size_t withFix = shadowedPixels(false, true, speckles, brightest);
  EXPECT_EQ(speckles, 0u);
  // what self-shadowing remains hugs the terminator, where the lighting is dim anyway
  EXPECT_LE(brightest, 0.15) << withFix << " shadowed pixels";
  double brightestNoFix = 0;
  const size_t withoutFix = shadowedPixels(false, false, speckles, brightestNoFix);
  EXPECT_LT(withFix, withoutFix);
  std::printf("icosphere terminator: %zu self-shadowed pixels with the fix (brightest %.3f), %zu without (%.3f)\n",
              withFix, brightest, withoutFix, brightestNoFix);
}

// ----------------------------------------------------------------------------------------
// Refraction against the reference

Scene glassScene(bool slab) {
  Scene s = baseScene();
  s.image.background = Vec3(0.3, 0.5, 0.8);
  s.render.maxDepth = 6;
  Material floor;
  floor.name = "floor";
  floor.checker = Checker{Vec3(0.9, 0.9, 0.2), Vec3(0.8, 0.1, 0.1), 0.5};
  Material glass;
  glass.name = "glass";
  glass.diffuse = Vec3(0);
  glass.specular = Vec3(1);
  glass.shininess = 200;
  glass.transmit = 0.95;
  glass.ior = 1.5;
  s.materials = {floor, glass};
  Mesh fl = makeQuad({Vec3(-8, 0, -8), Vec3(-8, 0, 8), Vec3(8, 0, 8), Vec3(8, 0, -8)});
  fl.material = 0;
  s.meshes.push_back(fl);
  if (slab) {
    // a thick slab seen through its side face at a steep angle: inside, the rays meet the
    // top face beyond the critical angle (41.8 degrees) and are totally reflected
    Mesh b = makeBox(Vec3(-1.5, 0.2, -1), Vec3(1.5, 0.8, 1));
    b.material = 1;
    s.meshes.push_back(b);
    s.camera.eye = Vec3(0.3, 0.55, 3.5);
    s.camera.target = Vec3(0, 0.45, 0);
  } else {
    Sphere sp;
    sp.center = Vec3(0, 1, 0);
    sp.radius = 1;
    sp.material = 1;
    s.spheres.push_back(sp);
    s.camera.eye = Vec3(0, 1.5, 4);
    s.camera.target = Vec3(0, 0.9, 0);
  }
  Light L;
  L.position = Vec3(3, 6, 4);
  s.lights.push_back(L);
  s.ambient = 0.2;
  return s;
}

TEST(RayRefraction, GlassSphereMatchesReference) {
  const Scene s = glassScene(false);
  const RenderOptions o = smallOptions(s);
  const Rendered ray = render(s, o), ref = render(s, o, true);
  EXPECT_GT(ray.stats.counters.raysRefract, 0u);
  EXPECT_LE(countDiff(ray.stats.counters.raysRefract, ref.stats.counters.raysRefract), 0.01);
  EXPECT_LE(countDiff(ray.stats.counters.raysReflect, ref.stats.counters.raysReflect), 0.01);
  EXPECT_LE(fractionOff(ref.fb, ray.fb), kAgreeMaxFraction);
  dumpOnFailure("glass_sphere", ray.fb, &ref.fb);
}

TEST(RayRefraction, TotalInternalReflectionSlabMatchesReference) {
  const Scene s = glassScene(true);
  const RenderOptions o = smallOptions(s);
  const Rendered ray = render(s, o), ref = render(s, o, true);
  EXPECT_GT(ray.stats.counters.raysRefract, 0u);
  // TIR: rays that refract in but find no way out spawn reflections only, so there are
  // more reflected than refracted rays behind the first refraction
  EXPECT_GT(ray.stats.counters.raysReflect, 0u);
  // the same decisions at every hit but a few where float and double part at an edge of the
  // slab (1 of 13,166 rays)
  EXPECT_NEAR(double(ray.stats.counters.raysReflect), double(ref.stats.counters.raysReflect),
              1e-3 * double(ref.stats.counters.raysReflect));
  EXPECT_LE(countDiff(ray.stats.counters.raysRefract, ref.stats.counters.raysRefract), 0.01);
  EXPECT_LE(fractionOff(ref.fb, ray.fb), kAgreeMaxFraction);
  dumpOnFailure("tir_slab", ray.fb, &ref.fb);
}

// ----------------------------------------------------------------------------------------
// Agreement with the reference on the bundled scenes, at 640x360 (one render each)

class RayBundledScene : public ::testing::TestWithParam<const char*> {};

// The ray backend against the reference, both at the scene's own max_depth: at most 0.5% of
// the pixels off by more than 0.05, and the same rays of every kind (up to 1%: a ray that
// grazes a silhouette may hit in one backend and miss in the other, and its whole subtree
// goes with it). PSNR alone let ray at max_depth 3 pass against the depth-6 reference.
TEST_P(RayBundledScene, AgreesWithReferencePixelsAndRays) {
  const Scene s = loadScene(kScenes / GetParam());
  RenderOptions o = optionsFromScene(s);
  o.width = 640;
  o.height = 360;
  o.threads = 2;
  const Rendered ray = render(s, o), ref = render(s, o, true);
  const double off = fractionOff(ref.fb, ray.fb);
  EXPECT_LE(off, kAgreeMaxFraction) << GetParam();
  const Counters &a = ray.stats.counters, &b = ref.stats.counters;
  EXPECT_EQ(a.raysPrimary, b.raysPrimary);
  EXPECT_LE(countDiff(a.raysShadow, b.raysShadow), 0.01) << a.raysShadow << " vs " << b.raysShadow;
  EXPECT_LE(countDiff(a.raysReflect, b.raysReflect), 0.01) << a.raysReflect << " vs " << b.raysReflect;
  EXPECT_LE(countDiff(a.raysRefract, b.raysRefract), 0.01) << a.raysRefract << " vs " << b.raysRefract;
  std::printf("%s: %.4f%% of pixels off (%.1f dB); rays ray/reference: shadow %llu/%llu, reflect %llu/%llu, "
              "refract %llu/%llu\n",
              GetParam(), 100 * off, psnr(ref.fb, ray.fb), (unsigned long long)a.raysShadow,
              (unsigned long long)b.raysShadow, (unsigned long long)a.raysReflect, (unsigned long long)b.raysReflect,
              (unsigned long long)a.raysRefract, (unsigned long long)b.raysRefract);
  dumpOnFailure(std::string("bundled_") + GetParam(), ray.fb, &ref.fb);

  // the check can fail: whitted.json's glass and mirror chain reflections and refractions
  // beyond depth 3, and the ray backend at max_depth 3 (44.8 dB against the depth-6
  // reference, enough for the old 40 dB check) is caught by its pixels or ray counts
  if (std::string(GetParam()) == "whitted.json") {
    RenderOptions shallow = o;
    shallow.maxDepth = 3;
    const Rendered sh = render(s, shallow);
    const Counters& c = sh.stats.counters;
    const double shOff = fractionOff(ref.fb, sh.fb);
    EXPECT_TRUE(shOff > kAgreeMaxFraction || countDiff(c.raysReflect, b.raysReflect) > 0.01 ||
                countDiff(c.raysRefract, b.raysRefract) > 0.01);
    std::printf("  ray at max_depth 3: %.3f%% of pixels off, reflect %llu, refract %llu\n", 100 * shOff,
                (unsigned long long)c.raysReflect, (unsigned long long)c.raysRefract);
  }
}

INSTANTIATE_TEST_SUITE_P(Scenes, RayBundledScene, ::testing::Values("whitted.json", "cornell.json"));

// ----------------------------------------------------------------------------------------
// Determinism, effects, counters

TEST(RayDeterminism, BitIdenticalForThreadsAndTiles) {
  const Scene s = loadScene(kScenes / "whitted.json");
  RenderOptions o = smallOptions(s, 150, 86);  // not a multiple of the tile or block size
  o.spp = 3;
  std::optional<Rendered> first;
  for (int threads : {1, 2})
    for (int tile : {16, 32, 64}) {
      o.threads = threads;
      o.tile = tile;
      Rendered r = render(s, o);
      if (!first) {
        first = std::move(r);
        continue;
      }
      EXPECT_EQ(r.fb.rgb, first->fb.rgb) << threads << " threads, tile " << tile;
      EXPECT_EQ(r.fb.depth, first->fb.depth);
      EXPECT_EQ(r.fb.cost, first->fb.cost);
      EXPECT_EQ(r.stats.counters.rays(), first->stats.counters.rays());
      EXPECT_EQ(r.stats.counters.nodesVisited, first->stats.counters.nodesVisited);
    }
}

TEST(RayEffects, OnlyTheEffectsTheSceneNeeds) {
  // cornell has no refraction; a variant without reflective materials has no reflection
  Scene s = loadScene(kScenes / "cornell.json");
  for (Material& m : s.materials) m.reflect = m.transmit = 0;
  const RenderOptions o = smallOptions(s, 64, 36);
  const Rendered r = render(s, o);
  EXPECT_FALSE(r.stats.effects.has(kReflection));
  EXPECT_EQ(r.stats.counters.raysReflect, 0u);
  EXPECT_EQ(r.stats.counters.raysRefract, 0u);
  EXPECT_EQ(r.stats.counters.raysPrimary, 64u * 36u);
  EXPECT_GT(r.stats.counters.raysShadow, 0u);
  EXPECT_GT(r.stats.counters.nodesVisited, 0u);
  EXPECT_GT(r.stats.counters.triangleTests, 0u);
  EXPECT_EQ(r.stats.counters.samplesShaded, r.stats.counters.raysPrimary);  // closed box: all hit
  ASSERT_TRUE(r.stats.extra.contains("bvh"));
  EXPECT_GT(r.stats.extra["bvh"]["nodes"].get<size_t>(), 0u);
  EXPECT_GT(r.stats.extra["bvh"]["sah_cost"].get<double>(), 0.0);
  EXPECT_EQ(r.stats.extra["ray"]["kernel"].get<std::string>().find("reflection"), std::string::npos);

  // no shadows: no shadow rays
  Scene ns = s;
  for (Light& l : ns.lights) l.shadows = false;
  const Rendered n = render(ns, o);
  EXPECT_FALSE(n.stats.effects.has(kShadows));
  EXPECT_EQ(n.stats.counters.raysShadow, 0u);

}

// --effects all compiles every path into the kernel (the general kernel) and changes nothing
// else: the same image bit for bit and the same rays of every kind, in every backend. bunny.json
// has a light marked "shadows": false, which --effects all once lit with shadow rays
// (twice the shadow rays, a different image); cornell without mirrors has effects to force.
TEST(RayEffects, AllIsTheGeneralKernelWithTheSameImage) {
  Scene plain = loadScene(kScenes / "cornell.json");
  for (Material& m : plain.materials) m.reflect = m.transmit = 0;
  const Scene bunny = loadScene(kScenes / "bunny.json");
  for (const Scene* s : {&bunny, static_cast<const Scene*>(&plain)}) {
    for (const int which : {0, 1, 2}) {
      auto make = [&] {
        return which == 0 ? createRayBackend() : which == 1 ? createReferenceBackend() : createRasterBackend();
      };
      RenderOptions o = smallOptions(*s, 96, 54);
      Rendered r[2];
      for (const bool all : {false, true}) {
        o.effectsAll = all;
        Renderer rr(*s, o, make());
        rr.renderFrame(s->camera, r[all].fb, r[all].stats);
      }
      const std::string where = s->file.string() + " backend " + std::to_string(which);
      if (which != 2) {  // the rasterizer drops some
        EXPECT_EQ(r[1].stats.effects.mask, uint32_t(kAllEffects)) << where;
      }
      EXPECT_TRUE(r[1].stats.effects.forcedAll) << where;
      EXPECT_TRUE(r[0].fb.rgb == r[1].fb.rgb) << where;
      EXPECT_TRUE(r[0].fb.depth == r[1].fb.depth) << where;
      const Counters &a = r[0].stats.counters, &b = r[1].stats.counters;
      EXPECT_EQ(a.raysPrimary, b.raysPrimary) << where;
      EXPECT_EQ(a.raysShadow, b.raysShadow) << where;
      EXPECT_EQ(a.raysReflect, b.raysReflect) << where;
      EXPECT_EQ(a.raysRefract, b.raysRefract) << where;
      EXPECT_EQ(a.samplesShaded, b.samplesShaded) << where;
      if (which == 0) {
        // the work differs in the kernel: auto runs a specialised one, all the general one
        const std::string ka = r[0].stats.extra["ray"]["kernel"], kb = r[1].stats.extra["ray"]["kernel"];
        EXPECT_EQ(ka.find("general"), std::string::npos) << ka;
        EXPECT_EQ(kb.rfind("general (--effects all): shadows+reflection+refraction+specular+checker", 0), 0u) << kb;
      }
      if (s == &bunny && which == 0) {
        EXPECT_GT(a.raysShadow, 0u);
      }
    }
  }
}

TEST(RayCounters, RaysByKindAndSpp) {
  const Scene s = loadScene(kScenes / "whitted.json");
  RenderOptions o = smallOptions(s, 64, 36);
  o.spp = 4;
  const Rendered r = render(s, o);
  const Counters& c = r.stats.counters;
  EXPECT_EQ(c.raysPrimary, 64u * 36u * 4u);
  EXPECT_GT(c.raysShadow, 0u);
  EXPECT_GT(c.raysReflect, 0u);
  EXPECT_GT(c.raysRefract, 0u);
  uint64_t costSum = 0;
  for (uint32_t v : r.fb.cost) costSum += v;
  EXPECT_EQ(costSum, c.rays());  // the cost channel counts every ray of its pixel
  // every ray went by exactly one traversal path, counted per kind (the ray counter group)
  ASSERT_EQ(r.stats.counterGroup, &rayCounterGroup());
  const auto& b = c.backend;
  EXPECT_EQ(b[kPrimaryPacket] + b[kPrimarySingle], c.raysPrimary);
  EXPECT_EQ(b[kShadowPacket] + b[kShadowSingle], c.raysShadow);
  EXPECT_EQ(b[kSecondaryPacket] + b[kSecondarySingle], c.raysReflect + c.raysRefract);
  EXPECT_GT(b[kPrimaryPacket], b[kPrimarySingle]);  // a pinhole camera's 4x4 blocks are coherent
  nlohmann::json j = r.stats.toJson();
  const double share = j["ray"]["path_share"]["primary"]["packet"].get<double>() +
                       j["ray"]["path_share"]["primary"]["single"].get<double>();
  EXPECT_NEAR(share, 1.0, 1e-12);
  EXPECT_EQ(j["ray"]["shadow_packet"].get<uint64_t>(), b[kShadowPacket]);
  // max_depth 0: ray casting only
  o.maxDepth = 0;
  const Rendered z = render(s, o);
  EXPECT_EQ(z.stats.counters.raysReflect + z.stats.counters.raysRefract, 0u);
}

// Every SIMD width renders the same picture (up to the lighting kernel's float rounding).
TEST(RaySimd, EveryTargetAgrees) {
  const Scene s = loadScene(kScenes / "cornell.json");
  const RenderOptions o = smallOptions(s, 96, 54);
  forceSimdTarget("");
  const Rendered best = render(s, o);
  for (const std::string& t : simdTargets()) {
    ASSERT_TRUE(forceSimdTarget(t));
    const Rendered r = render(s, o);
    EXPECT_GE(psnr(best.fb, r.fb), 60.0) << t;
    EXPECT_EQ(r.fb.depth, best.fb.depth) << t;  // geometry is exact at every width
  }
  forceSimdTarget("");
}


// The SIMD surface batch (triangleSurfaces) against the scalar triangleSurface, bit for bit,
// at every SIMD target: rays at random points inside random triangles, at their vertices
// and edge midpoints (where an edge function comes out exactly 0 and the double fallback
// runs), from every side, along every dominant axis; vertex normals that are missing (zero)
// on some vertices; batch sizes that leave partial vectors.
TEST(RaySurfaces, SimdBatchEqualsScalarAtEveryTarget) {
  std::mt19937 rng(23);
  std::uniform_real_distribution<float> u(-2.0f, 2.0f), w01(0.0f, 1.0f);
  const uint32_t nTri = 300;
  std::vector<float> pos, nrm;
  std::vector<uint32_t> tris, mat;
  for (uint32_t t = 0; t < nTri; ++t) {
    for (int k = 0; k < 3; ++k) {
      for (int a = 0; a < 3; ++a) pos.push_back(u(rng));
      for (int a = 0; a < 3; ++a) nrm.push_back(t % 7 == 0 && k == 1 ? 0.0f : u(rng));
      tris.push_back(3 * t + uint32_t(k));
    }
    mat.push_back(t % 5);
  }
  const SurfaceGeometry g{pos.data(), nrm.data(), tris.data(), mat.data()};
  std::vector<Ray1> rays;
  std::vector<uint32_t> prims;
  for (int i = 0; i < 3000; ++i) {
    const uint32_t t = uint32_t(rng() % nTri);
    const float* v[3] = {&pos[9 * t], &pos[9 * t + 3], &pos[9 * t + 6]};
    float b[3];
    const int kind = i % 4;
    if (kind == 0) {  // a vertex
      b[0] = b[1] = b[2] = 0.0f;
      b[rng() % 3] = 1.0f;
    } else if (kind == 1) {  // an edge midpoint
      b[0] = b[1] = b[2] = 0.5f;
      b[rng() % 3] = 0.0f;
    } else {
      b[0] = w01(rng);
      b[1] = (1.0f - b[0]) * w01(rng);
      b[2] = 1.0f - b[0] - b[1];
    }
    Ray1 r;
    float target[3];
    for (int a = 0; a < 3; ++a) target[a] = b[0] * v[0][a] + b[1] * v[1][a] + b[2] * v[2][a];
    for (int a = 0; a < 3; ++a) r.o[a] = target[a] + 3.0f * u(rng);
    if (i % 9 == 0) r.o[i % 3] = target[i % 3];  // a zero direction component
    for (int a = 0; a < 3; ++a) r.d[a] = target[a] - r.o[a];
    rays.push_back(r);
    prims.push_back(t);
  }
  int fallbacks = 0;
  for (const std::string& target : simdTargets()) {
    ASSERT_TRUE(forceSimdTarget(target));
    for (const size_t n : {size_t(1), size_t(7), size_t(17), rays.size()}) {
      SurfaceBatch sb;
      sb.resize(n);
      for (size_t i = 0; i < n; ++i) sb.set(i, rays[i], prims[i]);
      triangleSurfaces(g, sb);
      for (size_t i = 0; i < n; ++i) {
        TriangleSurface a, b;
        triangleSurface(g, rays[i], prims[i], a);
        sb.get(i, b);
        ASSERT_EQ(std::memcmp(&a, &b, sizeof(a)), 0) << target << " ray " << i << " of " << n;
        if (n == rays.size() && a.b[0] * a.b[1] * a.b[2] == 0.0f) ++fallbacks;
      }
    }
  }
  forceSimdTarget("");
  EXPECT_GT(fallbacks, 0) << "no ray reached an edge or vertex exactly";
}


// primaryDirections (SIMD, double) against CameraFrame::rayDirection + glm::normalize, bit
// for bit, at every SIMD target: pixel centres and jittered points, several cameras.
TEST(RaySurfaces, PrimaryDirectionsEqualScalarAtEveryTarget) {
  std::mt19937 rng(29);
  std::uniform_real_distribution<double> u(-5.0, 5.0), px(0.0, 1.0);
  for (const std::string& target : simdTargets()) {
    ASSERT_TRUE(forceSimdTarget(target));
    for (int c = 0; c < 20; ++c) {
      Camera cam;
      cam.eye = Vec3(u(rng), u(rng), u(rng));
      cam.target = cam.eye + Vec3(u(rng), u(rng), u(rng));
      cam.fovY = 10.0 + 150.0 * px(rng);
      const int w = 1 + int(rng() % 2000), h = 1 + int(rng() % 2000);
      const CameraFrame f = CameraFrame::make(cam, w, h);
      double x[32], y[32];
      float d[3][32];
      for (int i = 0; i < 32; ++i) {
        x[i] = (c % 2 ? 0.5 : px(rng)) + double(rng() % uint32_t(w));
        y[i] = (c % 2 ? 0.5 : px(rng)) + double(rng() % uint32_t(h));
      }
      primaryDirections(f, x, y, 32, d[0], d[1], d[2]);
      for (int i = 0; i < 32; ++i) {
        const Vec3 r = glm::normalize(f.rayDirection(x[i], y[i]));
        for (int a = 0; a < 3; ++a)
          ASSERT_EQ(std::bit_cast<uint32_t>(d[a][i]), std::bit_cast<uint32_t>(float(r[a])))
              << target << " camera " << c << " ray " << i;
      }
    }
  }
  forceSimdTarget("");
}


// shadowRays (SIMD, 16 lanes) against shadowRay (scalar), bit for bit, at every SIMD
// target: point and directional lights, origins from 1e-6 to 1e5 of both signs and
// primitive scales from 2^-20 to 2^20 (either term of the offset the larger; +0 and -0
// coordinates, where the two can tie), normals facing toward and away from the light, a lane whose
// point lies on the light (no ray) and inactive lanes.
TEST(RaySurfaces, ShadowRaysEqualScalarAtEveryTarget) {
  std::mt19937 rng(31);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f), e(-6.0f, 5.0f);
  for (const std::string& target : simdTargets()) {
    ASSERT_TRUE(forceSimdTarget(target));
    for (int p = 0; p < 400; ++p) {
      ShadowLight L;
      L.point = p % 2 == 0;
      alignas(64) float scale[16];
      for (float& sc : scale) sc = std::ldexp(1.0f + 0.5f * u(rng), int(rng() % 40) - 20);
      for (int a = 0; a < 3; ++a) L.pos[a] = u(rng) * std::pow(10.0f, e(rng));
      float len = 0;
      for (int a = 0; a < 3; ++a) {
        L.toLight[a] = u(rng);
        len += L.toLight[a] * L.toLight[a];
      }
      for (float& x : L.toLight) x /= std::sqrt(len);
      alignas(64) float from[3][16], ng[3][16], o[3][16], d[3][16], tmax[16];
      for (int k = 0; k < 16; ++k) {
        float nl = 0;
        for (int a = 0; a < 3; ++a) {
          from[a][k] = u(rng) * std::pow(10.0f, e(rng));
          ng[a][k] = u(rng);
          nl += ng[a][k] * ng[a][k];
        }
        for (int a = 0; a < 3; ++a) ng[a][k] /= std::sqrt(nl);
      }
      if (p % 5 == 0)  // signed zeros, where both offset terms can give the same value
        from[p % 3][(p + 1) % 16] = p % 2 ? -0.0f : 0.0f;
      if (L.point && p % 4 == 0)
        for (int a = 0; a < 3; ++a) from[a][p % 16] = L.pos[a];  // the light on the surface
      const uint32_t active0 = p % 3 == 0 ? 0x7ff7u : 0xffffu;
      uint32_t active = active0;
      shadowRays(L, scale, from, ng, o, d, tmax, active);
      for (int k = 0; k < 16; ++k) {
        if (!((active0 >> k) & 1)) continue;
        const float f[3] = {from[0][k], from[1][k], from[2][k]}, n[3] = {ng[0][k], ng[1][k], ng[2][k]};
        Ray1 r;
        const bool ok = shadowRay(L, scale[k], f, n, r);
        ASSERT_EQ(((active >> k) & 1) != 0, ok) << target << " " << p << " lane " << k;
        if (!ok) continue;
        for (int a = 0; a < 3; ++a) {
          ASSERT_EQ(std::bit_cast<uint32_t>(o[a][k]), std::bit_cast<uint32_t>(r.o[a])) << target << " " << p;
          ASSERT_EQ(std::bit_cast<uint32_t>(d[a][k]), std::bit_cast<uint32_t>(r.d[a])) << target << " " << p;
        }
        ASSERT_EQ(std::bit_cast<uint32_t>(tmax[k]), std::bit_cast<uint32_t>(r.tmax)) << target << " " << p;
      }
    }
  }
  forceSimdTarget("");
}

}  // namespace
}  // namespace tegel

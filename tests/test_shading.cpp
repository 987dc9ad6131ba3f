// Tests of the lighting model (core/shading.h): hand-computed cases against the double
// reference and the SIMD kernel, and the random SIMD-vs-double check on every Highway target
// this CPU runs, in exact and fast arithmetic, with the error measured by exponent range.
#include "core/effects.h"
#include "core/shading.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>

namespace tegel {
namespace {

constexpr double kSqrt1_2 = 0.70710678118654752440;

Material matte(Vec3 kd) {
  Material m;
  m.name = "m";
  m.diffuse = kd;
  return m;
}

Light dirLight(Vec3 toLight, Vec3 color = Vec3(1)) {
  Light l;
  l.type = Light::Type::Directional;
  l.direction = -glm::normalize(toLight);
  l.color = color;
  return l;
}

Light pointLight(Vec3 pos, Vec3 color = Vec3(1)) {
  Light l;
  l.type = Light::Type::Point;
  l.position = pos;
  l.color = color;
  return l;
}

Scene sceneWith(std::vector<Material> mats, std::vector<Light> lights, double ambient) {
  Scene s;
  s.materials = std::move(mats);
  s.lights = std::move(lights);
  s.ambient = ambient;
  return s;
}

// Runs the SIMD kernel on one sample (in a padded buffer).
Vec3 shadeOne(const ShadingSetup& s, Vec3 p, Vec3 n, Vec3 e, uint32_t mat, uint32_t effects,
              uint32_t mask = ~0u) {
  SampleBuffer buf;
  buf.reserve(1);
  buf.count = 1;
  buf.px[0] = float(p.x), buf.py[0] = float(p.y), buf.pz[0] = float(p.z);
  buf.nx[0] = float(n.x), buf.ny[0] = float(n.y), buf.nz[0] = float(n.z);
  buf.ex[0] = float(e.x), buf.ey[0] = float(e.y), buf.ez[0] = float(e.z);
  buf.material[0] = mat;
  buf.lightMask[0] = mask;
  shadeBatch(s, buf.batch(), effects);
  return Vec3(buf.outR[0], buf.outG[0], buf.outB[0]);
}

// Expects the reference (to 1e-12) and the kernel in exact (1e-6) and fast (1e-4) mode to
// give `want`, relative to max(|want|, 1e-3).
void expectShade(Scene scene, SpecularModel model, Vec3 p, Vec3 n, Vec3 e, uint32_t mat,
                 Vec3 want, uint32_t effects = kSpecular | kChecker | kShadows,
                 uint32_t mask = ~0u, Vec3 origin = Vec3(0)) {
  for (MathMode math : {MathMode::Exact, MathMode::Fast}) {
    const ShadingSetup s = ShadingSetup::make(scene, model, math, origin);
    if (math == MathMode::Exact) {
      const Vec3 ref = shadeReference(s, p, n, e, mat, (effects & kShadows) ? mask : ~0u);
      for (int c = 0; c < 3; ++c)
        EXPECT_NEAR(ref[c], want[c], 1e-12 * std::max(1.0, std::abs(want[c]))) << "channel " << c;
    }
    const Vec3 got = shadeOne(s, p, n, e, mat, effects, mask);
    const double tol = math == MathMode::Exact ? 1e-6 : 1e-4;
    for (int c = 0; c < 3; ++c)
      EXPECT_NEAR(got[c], want[c], tol * std::max(std::abs(want[c]), 1e-3))
          << "kernel " << toString(math) << " channel " << c << " on " << currentSimdTarget();
  }
}

// ---------------------------------------------------------------------------------------
// hand-computed cases

TEST(ShadingHand, LambertAtSixtyDegrees) {
  // n = +y, light 60 degrees off the normal: n.l = cos 60 = 0.5
  const Vec3 kd(0.5, 0.25, 1.0), cl(1.0, 0.5, 2.0);
  Scene sc = sceneWith({matte(kd)}, {dirLight(Vec3(std::sin(M_PI / 3), 0.5, 0), cl)}, 0.1);
  const Vec3 want = kd * (0.1 + cl * 0.5);  // cr * (ca + cl * n.l)
  expectShade(sc, SpecularModel::Blinn, Vec3(0), Vec3(0, 1, 0), Vec3(0, 1, 1), 0, want);
  expectShade(sc, SpecularModel::Phong, Vec3(0), Vec3(0, 1, 0), Vec3(0, 1, 1), 0, want);
}

TEST(ShadingHand, PhongAndBlinnSpecularAtFortyFiveDegrees) {
  // n = e = +y, l at 45 degrees in the xy plane.
  // Phong: r = 2(n.l)n - l = (-s, s, 0), e.r = s = 1/sqrt2, spec = s^10 = 1/32.
  // Blinn: h = (e + l)/|e + l|, n.h = cos 22.5 = sqrt((1 + s)/2), spec = ((1 + s)/2)^5.
  Material m = matte(Vec3(0));
  m.specular = Vec3(1.0, 0.5, 0.25);
  m.shininess = 10;
  Scene sc = sceneWith({m}, {dirLight(Vec3(1, 1, 0))}, 0.0);
  const double phong = 1.0 / 32.0;
  const double blinn = std::pow((1 + kSqrt1_2) / 2, 5);
  EXPECT_NEAR(blinn, 0.453058, 1e-6);
  expectShade(sc, SpecularModel::Phong, Vec3(0), Vec3(0, 1, 0), Vec3(0, 1, 0), 0,
              m.specular * phong);
  expectShade(sc, SpecularModel::Blinn, Vec3(0), Vec3(0, 1, 0), Vec3(0, 1, 0), 0,
              m.specular * blinn);
  // the same with the diffuse term on: c = cr*(ca + n.l) + ks*spec
  sc.materials[0].diffuse = Vec3(0.5);
  sc.ambient = 0.2;
  expectShade(sc, SpecularModel::Blinn, Vec3(0), Vec3(0, 1, 0), Vec3(0, 1, 0), 0,
              Vec3(0.5 * (0.2 + kSqrt1_2)) + m.specular * blinn);
}

TEST(ShadingHand, AmbientOnceNotPerLight) {
  const Vec3 kd(0.4, 0.6, 0.8);
  // three lights below the surface: only the ambient term remains, counted once
  Scene sc = sceneWith({matte(kd)},
                       {dirLight(Vec3(0, -1, 0)), dirLight(Vec3(1, -1, 0)),
                        pointLight(Vec3(0, -3, 0))},
                       0.25);
  expectShade(sc, SpecularModel::Blinn, Vec3(0), Vec3(0, 1, 0), Vec3(0, 1, 0), 0, kd * 0.25);
  // two lights above: cr * (ca + cl1 n.l1 + cl2 n.l2)
  sc.lights = {dirLight(Vec3(0, 1, 0), Vec3(0.5)), pointLight(Vec3(3, 3, 0), Vec3(0.3))};
  expectShade(sc, SpecularModel::Blinn, Vec3(0), Vec3(0, 1, 0), Vec3(0, 1, 0), 0,
              kd * (0.25 + 0.5 * 1.0 + 0.3 * kSqrt1_2));
}

TEST(ShadingHand, SpecularZeroWhereNDotLNotPositive) {
  // light just below the horizon; the eye sits so that n.h > 0 (Blinn) and e.r > 0 (Phong)
  Material m = matte(Vec3(0));
  m.specular = Vec3(1);
  m.shininess = 2;
  Scene sc = sceneWith({m}, {dirLight(Vec3(1, -0.05, 0))}, 0.0);
  const Vec3 e(-1, 0.2, 0);
  {
    const ShadingSetup s = ShadingSetup::make(sc, SpecularModel::Blinn, MathMode::Exact, Vec3(0));
    const Vec3 h = glm::normalize(glm::normalize(e) + s.lights[0].toLight);
    ASSERT_GT(h.y, 0.0);  // n.h > 0 although n.l < 0
  }
  expectShade(sc, SpecularModel::Blinn, Vec3(0), Vec3(0, 1, 0), e, 0, Vec3(0));
  expectShade(sc, SpecularModel::Phong, Vec3(0), Vec3(0, 1, 0), e, 0, Vec3(0));
  // exactly grazing (n.l = 0): still zero
  sc.lights = {dirLight(Vec3(1, 0, 0))};
  expectShade(sc, SpecularModel::Blinn, Vec3(0), Vec3(0, 1, 0), e, 0, Vec3(0));
}

TEST(ShadingHand, TwoSidedFlipTowardTheEye) {
  Material m = matte(Vec3(0.5));
  m.specular = Vec3(1);
  m.shininess = 10;
  Scene sc = sceneWith({m}, {dirLight(Vec3(1, 1, 0))}, 0.1);
  const Vec3 want = Vec3(0.5 * (0.1 + kSqrt1_2)) + Vec3(std::pow((1 + kSqrt1_2) / 2, 5));
  // normal pointing away from the viewer (and unnormalised): flipped to +y
  expectShade(sc, SpecularModel::Blinn, Vec3(0), Vec3(0, -3, 0), Vec3(0, 1, 0), 0, want);
  expectShade(sc, SpecularModel::Blinn, Vec3(0), Vec3(0, 0.25, 0), Vec3(0, 2, 0), 0, want);
  // viewer below a +y surface lit from above: flipped normal faces away from the light
  expectShade(sc, SpecularModel::Blinn, Vec3(0), Vec3(0, 1, 0), Vec3(0, -1, 0), 0,
              Vec3(0.5 * 0.1));
}

TEST(ShadingHand, CheckerCellsIncludingNegativeCoordinates) {
  Material m;
  m.checker = Checker{Vec3(0.9, 0.8, 0.7), Vec3(0.1, 0.2, 0.3), 1.0};
  struct Case {
    Vec3 p;
    bool odd;
  };
  const Case cases[] = {
      {{0.5, 7, 0.5}, false},   {{1.5, 0, 0.5}, true},   {{-0.5, 0, 0.5}, true},
      {{-0.5, 0, -0.5}, false}, {{-1.5, 0, 0.5}, false}, {{-2.5, 0, -0.25}, false},
      {{0.0, 0, 0.0}, false},   {{-1e-9, 0, 0}, true},   {{-3.0, 0, -4.0}, true},
  };
  for (const Case& c : cases)
    EXPECT_EQ(diffuseAt(m, c.p), c.odd ? m.checker->b : m.checker->a) << c.p.x << "," << c.p.z;
  m.checker->scale = 2.0;
  EXPECT_EQ(diffuseAt(m, Vec3(3, 0, 0)), m.checker->b);   // floor(1.5) = 1
  EXPECT_EQ(diffuseAt(m, Vec3(-3, 0, 1)), m.checker->a);  // floor(-1.5) + floor(0.5) = -2
  EXPECT_EQ(diffuseAt(matte(Vec3(0.3)), Vec3(-5)), Vec3(0.3));

  // the kernel and the reference with a large shading-space origin (camera-relative)
  m.checker->scale = 0.5;
  Scene sc = sceneWith({m, matte(Vec3(0.3))}, {dirLight(Vec3(0, 1, 0))}, 0.0);
  const Vec3 origin(1000.25, 3, -3000.75);
  for (double wx : {-1000.3, -0.75, -0.2, 0.2, 0.6, 999.9, 1000.3})
    for (double wz : {-3000.6, -0.8, -0.1, 0.3, 0.7, 3000.9}) {
      const Vec3 pw(wx, 0, wz);
      const Vec3 want = diffuseAt(m, pw);  // n.l = 1, ca = 0: c = cr
      expectShade(sc, SpecularModel::Blinn, pw - origin, Vec3(0, 1, 0), Vec3(0, 1, 0), 0, want,
                  kChecker, ~0u, origin);
      // a non-checker material in the checker kernel keeps its diffuse colour
      expectShade(sc, SpecularModel::Blinn, pw - origin, Vec3(0, 1, 0), Vec3(0, 1, 0), 1,
                  Vec3(0.3), kChecker, ~0u, origin);
    }
}

TEST(ShadingHand, MaterialAmbientOverridesSceneAmbient) {
  Material a = matte(Vec3(0.5)), b = matte(Vec3(0.5));
  b.ambient = 0.6;
  Scene sc = sceneWith({a, b}, {}, 0.1);
  const ShadingSetup s = ShadingSetup::make(sc, SpecularModel::Blinn, MathMode::Exact, Vec3(0));
  EXPECT_EQ(s.materials[0].ambient.value(), 0.1);
  EXPECT_EQ(s.materials[1].ambient.value(), 0.6);
  expectShade(sc, SpecularModel::Blinn, Vec3(0), Vec3(0, 1, 0), Vec3(0, 1, 0), 0, Vec3(0.05));
  expectShade(sc, SpecularModel::Blinn, Vec3(0), Vec3(0, 1, 0), Vec3(0, 1, 0), 1, Vec3(0.3));
}

TEST(ShadingHand, LightMaskSelectsLights) {
  Scene sc = sceneWith({matte(Vec3(1))},
                       {dirLight(Vec3(0, 1, 0), Vec3(0.5)), dirLight(Vec3(0, 1, 0), Vec3(0.25)),
                        pointLight(Vec3(0, 4, 0), Vec3(0.125))},
                       0.0);
  const Vec3 p(0), n(0, 1, 0), e(0, 1, 0);
  expectShade(sc, SpecularModel::Blinn, p, n, e, 0, Vec3(0.875), kShadows, ~0u);
  expectShade(sc, SpecularModel::Blinn, p, n, e, 0, Vec3(0.5), kShadows, 0b001);
  expectShade(sc, SpecularModel::Blinn, p, n, e, 0, Vec3(0.375), kShadows, 0b110);
  expectShade(sc, SpecularModel::Blinn, p, n, e, 0, Vec3(0.0), kShadows, 0);
  // without kShadows the mask is not read
  const ShadingSetup s = ShadingSetup::make(sc, SpecularModel::Blinn, MathMode::Exact, Vec3(0));
  EXPECT_NEAR(shadeOne(s, p, n, e, 0, 0, 0)[0], 0.875, 1e-6);
  // kShadows with no mask array: all lights visible
  SampleBuffer buf;
  buf.reserve(1);
  buf.count = 1;
  buf.nx[0] = 0, buf.ny[0] = 1, buf.nz[0] = 0, buf.ex[0] = 0, buf.ey[0] = 1, buf.ez[0] = 0;
  buf.px[0] = buf.py[0] = buf.pz[0] = 0;
  buf.material[0] = 0;
  SampleBatch b = buf.batch();
  b.lightMask = nullptr;
  shadeBatch(s, b, kShadows);
  EXPECT_NEAR(buf.outR[0], 0.875, 1e-6);
}

TEST(ShadingHand, PointLightDirectionInShadingSpace) {
  // light at world (3, 4, 0) over a point at world (3, 0, 4): l = (0, 4, -4)/|..|, n.l = s
  const Vec3 origin(10, 20, 30);
  Scene sc = sceneWith({matte(Vec3(1))}, {pointLight(Vec3(3, 4, 0))}, 0.0);
  expectShade(sc, SpecularModel::Phong, Vec3(3, 0, 4) - origin, Vec3(0, 1, 0), Vec3(0, 1, 0), 0,
              Vec3(kSqrt1_2), 0, ~0u, origin);
  // no distance attenuation: a light ten times further away in the same direction
  sc.lights = {pointLight(Vec3(3, 40, -36))};
  expectShade(sc, SpecularModel::Phong, Vec3(3, 0, 4) - origin, Vec3(0, 1, 0), Vec3(0, 1, 0), 0,
              Vec3(kSqrt1_2), 0, ~0u, origin);
}

TEST(ShadingBatch, OutOfRangeMaterialShadesAsLastLikeTheReference) {
  Scene sc = sceneWith({matte(Vec3(0.5)), matte(Vec3(0.25))}, {dirLight(Vec3(0, 1, 0))}, 0.0);
  const ShadingSetup s = ShadingSetup::make(sc, SpecularModel::Blinn, MathMode::Exact, Vec3(0));
  for (uint32_t id : {2u, 1000u, 0x80000000u, ~0u}) {
    EXPECT_EQ(shadeReference(s, Vec3(0), Vec3(0, 1, 0), Vec3(0, 1, 0), id).x, 0.25);
    EXPECT_EQ(shadeOne(s, Vec3(0), Vec3(0, 1, 0), Vec3(0, 1, 0), id, kAllEffects).x, 0.25f);
  }
}

TEST(ShadingBatch, TailsAndPaddingAreNotWritten) {
  Scene sc = sceneWith({matte(Vec3(0.5))}, {dirLight(Vec3(0, 1, 0))}, 0.0);
  const ShadingSetup s = ShadingSetup::make(sc, SpecularModel::Blinn, MathMode::Exact, Vec3(0));
  for (size_t count : {1u, 3u, 7u, 15u, 16u, 17u, 33u}) {
    SampleBuffer buf;
    buf.reserve(count);
    buf.count = count;
    for (size_t i = 0; i < buf.px.size(); ++i) {
      buf.px[i] = buf.py[i] = buf.pz[i] = 0;
      buf.nx[i] = 0, buf.ny[i] = 1, buf.nz[i] = 0;
      buf.ex[i] = 0, buf.ey[i] = 1, buf.ez[i] = 0;
      buf.material[i] = i < count ? 0 : 12345;  // padding: garbage material ids
      buf.outR[i] = buf.outG[i] = buf.outB[i] = -7.0f;
    }
    shadeBatch(s, buf.batch(), kAllEffects);
    for (size_t i = 0; i < buf.px.size(); ++i)
      ASSERT_EQ(buf.outR[i], i < count ? 0.5f : -7.0f) << "count " << count << " lane " << i;
  }
}

// ---------------------------------------------------------------------------------------
// random SIMD-vs-double check

// Rounds to float and back. Through a volatile: GCC 12's SLP vectoriser at -O2 was seen to
// drop the double -> float -> double rounding when it merged neighbouring conversions into
// one vector operation (Vec3(rf(), rf(), rf()) kept two of three values unrounded), which
// silently broke "every input is float-representable".
double roundToFloat(double x) {
  volatile float f = static_cast<float>(x);
  return f;
}

double rf(std::mt19937_64& rng, double lo, double hi) {
  return roundToFloat(std::uniform_real_distribution<double>(lo, hi)(rng));
}

Vec3 randomUnit(std::mt19937_64& rng) {
  std::normal_distribution<double> g;
  for (;;) {
    Vec3 v(g(rng), g(rng), g(rng));
    double len = glm::length(v);
    if (len > 1e-6) return v / len;
  }
}

Vec3 toFloat(Vec3 v) { return Vec3(roundToFloat(v.x), roundToFloat(v.y), roundToFloat(v.z)); }

struct RandomSet {
  Scene scene;
  std::vector<float> px, py, pz, nx, ny, nz, ex, ey, ez;
  std::vector<uint32_t> material, mask;
  std::vector<double> refR, refG, refB;  // reference per sample
  // The lighting equations jump at n.l = 0 (the specular term is cut off there, Lambert is
  // continuous). Float inputs cannot decide the sign of n.l closer to 0 than its rounding
  // (|n.l| < ~1e-7), so where some light has |n.l| < kGrazingCut (in double), either side is
  // a correct answer: alt* is the reference with those lights treated as n.l <= 0.
  std::vector<double> altR, altG, altB;
  size_t grazingAmbiguous = 0;
  // Conditioning of the specular terms (per channel, absolute): sum over lit lights of
  // ks*cl*spec^p * p * |u - v| * kappa, where d = |u - v|^2/2 is the kernel's 1 - cos
  // (u, v = n, h for Blinn; e, r for Phong) and kappa = 1/|e + l| for Blinn (normalising
  // e + l amplifies the rounding of the unit e and l), 1 for Phong. A rounding of eps in the
  // unit vectors moves d by about eps*|u - v|*kappa and spec^p by p times that, relatively.
  // Plus the Lambert terms' cr*cl: n.l of rounded unit vectors is off by a few eps
  // absolutely, which is large relative to a small result (small ambient, grazing light).
  std::vector<double> condR, condG, condB;
};

constexpr double kGrazingCut = 1e-6;

// Fills ref, alt and cond of every sample from `scene`. allVisible: ignore the light masks.
// Directional lights: the reference uses the setup's unit toLight (double); the kernel gets
// its float rounding, whose norm is off by up to ~6e-8. Handing that non-unit vector to the
// reference would be wrong: with |l| = 1 + c, the reference's e.r moves by c, i.e. x^p by
// p*c = 5e-4 at p = 10^4, while the kernel's d = |e - r|^2 / 2 only scales by (1 + O(c)).
void computeReference(RandomSet& r, const Scene& scene, SpecularModel model, bool allVisible) {
  const ShadingSetup s = ShadingSetup::make(scene, model, MathMode::Exact, Vec3(0));
  const size_t count = r.px.size();
  r.refR.resize(count), r.refG.resize(count), r.refB.resize(count);
  r.altR.resize(count), r.altG.resize(count), r.altB.resize(count);
  r.condR.resize(count), r.condG.resize(count), r.condB.resize(count);
  r.grazingAmbiguous = 0;
  for (size_t i = 0; i < count; ++i) {
    const Vec3 p(r.px[i], r.py[i], r.pz[i]), n(r.nx[i], r.ny[i], r.nz[i]),
        e(r.ex[i], r.ey[i], r.ez[i]);
    const uint32_t mat = r.material[i], mask = allVisible ? ~0u : r.mask[i];
    const Material& m = s.materials[mat];
    const Vec3 c = shadeReference(s, p, n, e, mat, mask);
    r.refR[i] = c.x, r.refG[i] = c.y, r.refB[i] = c.z;
    uint32_t altMask = mask;
    for (size_t li = 0; li < s.lights.size(); ++li) {
      const ShadingLight& Li = s.lights[li];
      const Vec3 ll = Li.point ? glm::normalize(Li.position - p) : Li.toLight;
      if (std::abs(glm::dot(glm::normalize(n), ll)) < kGrazingCut) altMask &= ~(1u << li);
    }
    const Vec3 a = altMask == mask ? c : shadeReference(s, p, n, e, mat, altMask);
    r.grazingAmbiguous += altMask != mask;
    r.altR[i] = a.x, r.altG[i] = a.y, r.altB[i] = a.z;
    Vec3 cond(0);
    {
      const Vec3 ev = glm::normalize(e);
      Vec3 nv = glm::normalize(n);
      if (glm::dot(nv, ev) < 0) nv = -nv;
      for (size_t li = 0; li < s.lights.size(); ++li) {
        if (!((mask >> li) & 1u)) continue;
        const ShadingLight& Li = s.lights[li];
        const Vec3 ll = Li.point ? glm::normalize(Li.position - p) : Li.toLight;
        const double cosNL = glm::dot(nv, ll);
        if (cosNL <= 0) continue;
        cond += diffuseAt(m, p) * Li.color;  // Lambert: n.l has an absolute error of ~eps
        if (m.specular == Vec3(0)) continue;
        double dist, kappa = 1;
        if (model == SpecularModel::Blinn) {
          const Vec3 h = glm::normalize(ev + ll);
          dist = glm::length(nv - h);
          kappa = 1 / std::max(glm::length(ev + ll), 1e-30);
        } else {
          dist = glm::length(ev - (2 * cosNL * nv - ll));
        }
        const double cosS = std::max(0.0, 1 - dist * dist / 2);
        cond += m.specular * Li.color * std::pow(cosS, m.shininess) * m.shininess * dist * kappa;
      }
    }
    r.condR[i] = cond.x, r.condG[i] = cond.y, r.condB[i] = cond.z;
  }
}

// Scene and samples for the random check. Every input is float-representable, so the
// reference sees exactly what the kernel sees (directional lights: see computeReference). Samples mix: uniform random directions
// (n.l < 0, n.h < 0 occur), grazing light (|n.l| < 1e-3), and samples inside the specular
// lobe of a light (where huge exponents matter); normals of length 0.5..2; eye vectors of
// length 0.1..10; exponents log-uniform in [1, 1e4]; random light masks.
RandomSet makeRandomSet(uint64_t seed, size_t count, SpecularModel model) {
  std::mt19937_64 rng(seed);
  RandomSet r;
  const int kMaterials = 64;
  for (int i = 0; i < kMaterials; ++i) {
    Material m;
    m.name = "m" + std::to_string(i);
    m.diffuse = Vec3(rf(rng, 0.05, 1), rf(rng, 0.05, 1), rf(rng, 0.05, 1));
    m.specular = Vec3(rf(rng, 0, 1), rf(rng, 0, 1), rf(rng, 0, 1));
    m.shininess = roundToFloat(std::exp(rf(rng, 0, std::log(1e4))));
    if (i % 4 == 1) m.ambient = rf(rng, 0.02, 0.5);
    if (i % 3 == 2)
      m.checker = Checker{Vec3(rf(rng, 0.05, 1), rf(rng, 0.05, 1), rf(rng, 0.05, 1)),
                          Vec3(rf(rng, 0.05, 1), rf(rng, 0.05, 1), rf(rng, 0.05, 1)),
                          std::exp2(std::floor(rf(rng, -2, 3)))};
    r.scene.materials.push_back(m);
  }
  r.scene.ambient = 0.1;
  for (int i = 0; i < 4; ++i) {
    Light l;
    l.color = Vec3(rf(rng, 0.1, 1), rf(rng, 0.1, 1), rf(rng, 0.1, 1));
    if (i % 2 == 0) {
      l.type = Light::Type::Point;
      l.position = toFloat(randomUnit(rng) * double(rf(rng, 2, 20)));
    } else {
      l.type = Light::Type::Directional;
      l.direction = toFloat(-randomUnit(rng));
    }
    r.scene.lights.push_back(l);
  }
  const ShadingSetup s = ShadingSetup::make(r.scene, model, MathMode::Exact, Vec3(0));

  auto resize = [count](auto&... v) { (v.resize(count), ...); };
  resize(r.px, r.py, r.pz, r.nx, r.ny, r.nz, r.ex, r.ey, r.ez, r.material, r.mask, r.refR,
         r.refG, r.refB, r.altR, r.altG, r.altB, r.condR, r.condG, r.condB);
  for (size_t i = 0; i < count; ++i) {
    const uint32_t mat = uint32_t(rng() % kMaterials);
    const Material& m = s.materials[mat];
    Vec3 p = toFloat(Vec3(rf(rng, -5, 5), rf(rng, -5, 5), rf(rng, -5, 5)));
    if (m.checker) {
      // keep away from cell boundaries (1e-4 of a cell): a float position cannot resolve
      // a boundary closer than its own rounding, and there the colour jumps by |a - b|
      auto nudge = [&](double& x) {
        const double u = x / m.checker->scale, f = u - std::floor(u);
        if (f < 1e-4 || f > 1 - 1e-4) x += 0.5 * m.checker->scale;
      };
      nudge(p.x);
      nudge(p.z);
      p = toFloat(p);
    }
    const ShadingLight& L = s.lights[rng() % s.lights.size()];
    const Vec3 l = L.point ? glm::normalize(L.position - p) : L.toLight;
    Vec3 n = randomUnit(rng), e = randomUnit(rng);
    const int kind = int(rng() % 8);
    if (kind == 0) {
      // grazing: n almost perpendicular to l (either side)
      n = glm::normalize(n - glm::dot(n, l) * l + double(rf(rng, -1e-3, 1e-3)) * l);
    } else if (kind <= 3) {
      // inside the lobe: cos^p ~ exp(-k), k in [0, 8] -> angle ~ sqrt(2k/p)
      const double ang = std::sqrt(2.0 * rf(rng, 0, 8) / m.shininess);
      if (glm::dot(n, l) < 0) n = -n;
      const Vec3 t = glm::normalize(glm::cross(randomUnit(rng), n));
      if (model == SpecularModel::Blinn) {
        // e reflected about h, with h tilted from n by ang
        const Vec3 h = glm::normalize(n * std::cos(ang) + t * std::sin(ang));
        e = 2 * glm::dot(h, l) * h - l;
      } else {
        const Vec3 rr = 2 * glm::dot(n, l) * n - l;
        e = glm::normalize(rr * std::cos(ang) + glm::normalize(glm::cross(rr, t)) * std::sin(ang));
      }
    }
    n *= rf(rng, 0.5, 2);  // unnormalised interpolated normal
    e *= rf(rng, 0.1, 10);
    if (rng() % 2) n = -n;  // backfacing normals get flipped
    n = toFloat(n);
    e = toFloat(e);
    r.px[i] = float(p.x), r.py[i] = float(p.y), r.pz[i] = float(p.z);
    r.nx[i] = float(n.x), r.ny[i] = float(n.y), r.nz[i] = float(n.z);
    r.ex[i] = float(e.x), r.ey[i] = float(e.y), r.ez[i] = float(e.z);
    r.material[i] = mat;
    r.mask[i] = (rng() % 4 == 0) ? uint32_t(rng()) : ~0u;
  }
  computeReference(r, r.scene, model, false);
  return r;
}

// Shades the whole set in batches of varying size (tails of every length).
void shadeSet(const ShadingSetup& s, const RandomSet& r, uint32_t effects, std::vector<float>& R,
              std::vector<float>& G, std::vector<float>& B) {
  const size_t count = r.px.size();
  R.resize(count), G.resize(count), B.resize(count);
  SampleBuffer buf;
  buf.reserve(4096);
  size_t i = 0, k = 0;
  while (i < count) {
    const size_t n = std::min(count - i, size_t(4096 - (k++ * 37) % 97));
    buf.count = n;
    auto cp = [&](std::vector<float>& dst, const std::vector<float>& src) {
      std::copy(src.begin() + i, src.begin() + i + n, dst.begin());
    };
    cp(buf.px, r.px), cp(buf.py, r.py), cp(buf.pz, r.pz);
    cp(buf.nx, r.nx), cp(buf.ny, r.ny), cp(buf.nz, r.nz);
    cp(buf.ex, r.ex), cp(buf.ey, r.ey), cp(buf.ez, r.ez);
    std::copy(r.material.begin() + i, r.material.begin() + i + n, buf.material.begin());
    std::copy(r.mask.begin() + i, r.mask.begin() + i + n, buf.lightMask.begin());
    shadeBatch(s, buf.batch(), effects);
    std::copy(buf.outR.begin(), buf.outR.begin() + n, R.begin() + i);
    std::copy(buf.outG.begin(), buf.outG.begin() + n, G.begin() + i);
    std::copy(buf.outB.begin(), buf.outB.begin() + n, B.begin() + i);
    i += n;
  }
}

// Exponent ranges for the error table: [1,10), [10,100), [100,1e3), [1e3,1e4].
int bucketOf(double p) { return std::clamp(int(std::floor(std::log10(p))), 0, 3); }

// Error criterion (per sample and channel), with f = max(|ref|, 1e-3):
//   |simd - ref| <= base * f + kCondFactor * 2^-24 * cond
// base = 1e-5 (exact) or 1e-4 (fast). The second term is the conditioning of x^p (condition
// number p) applied to the rounding of the unit vectors (see RandomSet::cond); it only
// matters for large exponents (and, for Blinn, nearly opposite e and l). kCondFactor = 16
// covers the ~2 eps rounding of each unit vector through normalisation, summed over the
// vectors and components (exact mode); fast mode gets 64 (the Newton-refined rsqrt leaves
// ~2e-7 = 3.4 eps of norm error in e and l, which tilts e + l).
constexpr double kEps = 1.0 / (1 << 24);

struct ErrorStats {
  double maxRel[4] = {0, 0, 0, 0};  // plain |simd - ref| / max(|ref|, 1e-3), by exponent range
  size_t count[4] = {0, 0, 0, 0};
  size_t within1e5 = 0;     // channels meeting the plain 1e-5 criterion
  size_t violations = 0;    // channels outside the conditioned bound
  double worstRatio = 0;    // max error / bound
  size_t worst = 0;
};

ErrorStats measure(const RandomSet& r, const std::vector<float>& R, const std::vector<float>& G,
                   const std::vector<float>& B, double base, double condFactor) {
  ErrorStats st;
  st.worstRatio = -1;
  for (size_t i = 0; i < R.size(); ++i) {
    const int bk = bucketOf(r.scene.materials[r.material[i]].shininess);
    const double got[3] = {R[i], G[i], B[i]}, ref[3] = {r.refR[i], r.refG[i], r.refB[i]};
    const double alt[3] = {r.altR[i], r.altG[i], r.altB[i]};
    const double cond[3] = {r.condR[i], r.condG[i], r.condB[i]};
    for (int c = 0; c < 3; ++c) {
      double best = 1e300, bestRatio = 1e300;
      for (double want : {ref[c], alt[c]}) {
        const double f = std::max(std::abs(want), 1e-3), err = std::abs(got[c] - want);
        best = std::min(best, err / f);
        bestRatio = std::min(bestRatio, err / (base * f + condFactor * kEps * cond[c]));
      }
      if (std::isnan(got[c])) best = bestRatio = 1e300;
      st.maxRel[bk] = std::max(st.maxRel[bk], best);
      st.within1e5 += best <= 1e-5;
      st.violations += bestRatio > 1;
      if (bestRatio > st.worstRatio) st.worstRatio = bestRatio, st.worst = i;
    }
    st.count[bk]++;
  }
  return st;
}

void printStats(const char* what, const std::string& target, const ErrorStats& st,
                const RandomSet& r, const std::vector<float>& R) {
  const size_t n = 3 * R.size(), i = st.worst;
  std::printf("  %-12s %-6s max |simd-ref|/max(|ref|,1e-3) by exponent  [1,10) %.1e  [10,100) "
              "%.1e  [100,1e3) %.1e  [1e3,1e4] %.1e;  within 1e-5: %.4f%%;  worst error/bound "
              "%.2f\n",
              what, target.c_str(), st.maxRel[0], st.maxRel[1], st.maxRel[2], st.maxRel[3],
              100.0 * double(st.within1e5) / double(n), st.worstRatio);
  if (st.violations)
    std::printf("    worst sample %zu: p (%.9g %.9g %.9g) n (%.9g %.9g %.9g) e (%.9g %.9g %.9g) "
                "material %u mask %08x ref %.9g got %.9g cond %.3g\n",
                i, r.px[i], r.py[i], r.pz[i], r.nx[i], r.ny[i], r.nz[i], r.ex[i], r.ey[i],
                r.ez[i], r.material[i], r.mask[i], r.refR[i], R[i], r.condR[i]);
}

// Distance in units in the last place between two finite floats of any sign.
int64_t ulpDistance(float a, float b) {
  auto key = [](float x) {
    int32_t i;
    std::memcpy(&i, &x, 4);
    return i < 0 ? int64_t(INT32_MIN) - i : int64_t(i);
  };
  return std::abs(key(a) - key(b));
}

class ShadingRandom : public ::testing::TestWithParam<SpecularModel> {
 protected:
  void TearDown() override { forceSimdTarget(""); }
};

// 10^6 random samples (every input class of makeRandomSet) per model, on every target, in
// exact and fast arithmetic; then every target against the one-lane target.
TEST_P(ShadingRandom, EveryTargetMatchesDoubleReference) {
  const SpecularModel model = GetParam();
  const RandomSet r = makeRandomSet(model == SpecularModel::Blinn ? 1 : 2, 1000000, model);
  std::printf("  %zu samples, %zu with a light at |n.l| < %g (either side accepted)\n",
              r.px.size(), r.grazingAmbiguous, kGrazingCut);
  const uint32_t effects = kSpecular | kChecker | kShadows;
  const std::vector<std::string> targets = simdTargets();
  ASSERT_FALSE(targets.empty());
  for (MathMode math : {MathMode::Exact, MathMode::Fast}) {
    const ShadingSetup s = ShadingSetup::make(r.scene, model, math, Vec3(0));
    const double base = math == MathMode::Exact ? 1e-5 : 1e-4;
    const double condFactor = math == MathMode::Exact ? 16 : 64;
    std::vector<float> R, G, B, oneR, oneG, oneB;
    // the one-lane target (last in the list: SCALAR or EMU128) first
    ASSERT_TRUE(forceSimdTarget(targets.back()));
    shadeSet(s, r, effects, oneR, oneG, oneB);
    for (const std::string& t : targets) {
      ASSERT_TRUE(forceSimdTarget(t)) << t;
      ASSERT_EQ(currentSimdTarget(), t);
      shadeSet(s, r, effects, R, G, B);
      const ErrorStats st = measure(r, R, G, B, base, condFactor);
      printStats((std::string(toString(model)) + "/" + toString(math)).c_str(), t, st, r, R);
      for (int bk = 0; bk < 4; ++bk) ASSERT_GT(st.count[bk], 10000u) << "exponent range " << bk;
      EXPECT_EQ(st.violations, 0u) << t << " " << toString(math) << ": worst error/bound "
                                   << st.worstRatio;
      // Against the one-lane target (exact mode only: the fast approximations are
      // target-specific, rsqrt14 vs rsqrtps vs a bit trick). Widths differ in FMA contraction
      // (AVX2/AVX3 fuse, SSE4/SSSE3/scalar do not), so sums of several rounded terms land a
      // few ULP apart (measured: over 99% within 4 ULP); allowed: 16 ULP plus the
      // conditioning of x^p applied to the difference. Grazing-ambiguous samples (see
      // RandomSet::alt) may legitimately flip between targets and are skipped.
      if (math == MathMode::Fast) continue;
      int64_t maxUlp = 0;
      size_t over4 = 0, outside = 0;
      for (size_t i = 0; i < R.size(); ++i) {
        if (r.altR[i] != r.refR[i] || r.altG[i] != r.refG[i] || r.altB[i] != r.refB[i]) continue;
        const float got[3] = {R[i], G[i], B[i]}, one[3] = {oneR[i], oneG[i], oneB[i]};
        const double cond[3] = {r.condR[i], r.condG[i], r.condB[i]};
        for (int c = 0; c < 3; ++c) {
          const int64_t u = ulpDistance(got[c], one[c]);
          maxUlp = std::max(maxUlp, u);
          if (u <= 4) continue;
          ++over4;
          const bool out = std::abs(double(got[c]) - one[c]) >
                           2 * condFactor * kEps * cond[c] + 16 * kEps * std::abs(one[c]);
          if (out && outside < 3)
            std::printf("    outside: sample %zu channel %d: %.9g vs %.9g (%lld ULP), cond %.3g\n",
                        i, c, got[c], one[c], (long long)u, cond[c]);
          outside += out;
        }
      }
      std::printf("    vs %s: max %lld ULP, %.4f%% of channels > 4 ULP, %zu outside 16 ULP + "
                  "conditioned bound\n",
                  targets.back().c_str(), (long long)maxUlp,
                  100.0 * double(over4) / double(3 * R.size()), outside);
      EXPECT_EQ(outside, 0u) << t << " vs " << targets.back();
    }
  }
}

// Every one of the 32 kernel instantiations (kSpecular x kChecker x kShadows x model x
// math) on the best target: an effect that is off is not simulated (no specular term,
// checker materials keep their plain diffuse colour, light masks ignored), and what is on
// matches the reference of the correspondingly reduced scene, to the same bounds.
TEST_P(ShadingRandom, EveryEffectInstantiationMatchesReference) {
  const SpecularModel model = GetParam();
  RandomSet r = makeRandomSet(model == SpecularModel::Blinn ? 3 : 4, 50000, model);
  const Scene original = r.scene;
  std::vector<float> R, G, B;
  for (uint32_t fx = 0; fx < 8; ++fx) {
    const uint32_t effects = ((fx & 1) ? kSpecular : 0u) | ((fx & 2) ? kChecker : 0u) |
                             ((fx & 4) ? kShadows : 0u);
    Scene reduced = original;
    for (Material& m : reduced.materials) {
      if (!(effects & kSpecular)) m.specular = Vec3(0);
      if (!(effects & kChecker)) m.checker.reset();
    }
    computeReference(r, reduced, model, !(effects & kShadows));
    for (MathMode math : {MathMode::Exact, MathMode::Fast}) {
      const ShadingSetup s = ShadingSetup::make(original, model, math, Vec3(0));
      shadeSet(s, r, effects, R, G, B);
      const double base = math == MathMode::Exact ? 1e-5 : 1e-4;
      const double condFactor = math == MathMode::Exact ? 16 : 64;
      const ErrorStats st = measure(r, R, G, B, base, condFactor);
      const size_t w = st.worst;
      EXPECT_EQ(st.violations, 0u)
          << "effects " << fx << " " << toString(math) << ": worst error/bound "
          << st.worstRatio << " at sample " << w << ": got " << R[w] << " " << G[w] << " "
          << B[w] << ", ref " << r.refR[w] << " " << r.refG[w] << " " << r.refB[w] << ", cond "
          << r.condR[w] << " " << r.condG[w] << " " << r.condB[w];
      if (fx == 7 && math == MathMode::Exact)
        std::printf("  %s: all effects, exact: worst error/bound %.2f\n", toString(model),
                    st.worstRatio);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Models, ShadingRandom,
                         ::testing::Values(SpecularModel::Blinn, SpecularModel::Phong),
                         [](const auto& info) { return std::string(toString(info.param)); });

TEST(ShadingTargets, ListAndForce) {
  const std::vector<std::string> t = simdTargets();
  ASSERT_FALSE(t.empty());
  for (const std::string& name : t) {
    EXPECT_TRUE(forceSimdTarget(name));
    EXPECT_EQ(currentSimdTarget(), name);
    EXPECT_GE(simdLanes(), 1);
    EXPECT_LE(size_t(simdLanes()), kMaxLanes);
    std::printf("  target %-7s %2d float lanes\n", name.c_str(), simdLanes());
  }
  EXPECT_FALSE(forceSimdTarget("NOSUCH"));
  EXPECT_TRUE(forceSimdTarget(""));
  EXPECT_EQ(currentSimdTarget(), t.front());
}

}  // namespace
}  // namespace tegel

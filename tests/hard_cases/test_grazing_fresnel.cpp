// H5 and H6 (docs/hard-cases.md).
//  - H5 grazing angles: rays at 0.01..1 degree to a skinny triangle (edge ratio 1:1e4) give
//    no hit whose double-precision crossing point lies outside the triangle by more than
//    1e-6 of the scene scale (false positives = 0), every hit lies on the plane (<= 1e-5
//    scene scale) with barycentrics in [-1e-6, 1 + 1e-6]; a plane seen at
//    89..89.99 degrees renders with no NaN and no negative radiance in every backend.
//  - H6 Fresnel and TIR: a glass interface seen through a camera whose reflected rays see a
//    white wall and whose refracted rays see black gives pixel = F(theta) exactly as the
//    double Fresnel formula: R = 0.04 +- 1e-4 at normal incidence for ior 1.5, R = 1 beyond
//    the critical angle (inside the glass), R + T = 1; a hall of mirrors stays within
//    max_depth, and radiance is monotone non-decreasing in max_depth.
#include "hard_case_util.h"
#include "raytrace/reference_tracer.h"

namespace tegel {
namespace {

TEST(H5Grazing, SkinnyTriangleHasNoFalseHits) {
  // skinny triangle in the plane z = 0: 1e4 long in x, 1 wide in y
  const float v0[3] = {0, 0, 0}, v1[3] = {10000, 0, 0}, v2[3] = {5000, 1, 0};
  BvhInput in;
  in.triVerts = {v0[0], v0[1], v0[2], v1[0], v1[1], v1[2], v2[0], v2[1], v2[2]};
  Bvh8 bvh;
  bvh.build(in, 16, 1);
  const size_t n = hc::scaled(100000, 1000000) / kPacketSize * kPacketSize;
  std::mt19937 rng(31);
  std::uniform_real_distribution<double> u01(0, 1);
  std::vector<Ray1> rays(n);
  std::vector<double> angle(n);
  for (size_t i = 0; i < n; ++i) {
    const double deg = std::pow(10.0, -2 + 2 * u01(rng));  // 0.01 .. 1 degree
    const double a = deg * M_PI / 180, ph = 2 * M_PI * u01(rng);
    const Vec3 d(std::cos(a) * std::cos(ph), std::cos(a) * std::sin(ph), (i % 2 ? 1 : -1) * std::sin(a));
    // aim at a point near the triangle (half inside its box, some just outside)
    const Vec3 target(-100 + 10200 * u01(rng), -0.2 + 1.4 * u01(rng), 0);
    const Vec3 o = target - 50.0 * d;
    for (int k = 0; k < 3; ++k) { rays[i].o[k] = float(o[k]); rays[i].d[k] = float(d[k]); }
    angle[i] = deg;
  }
  hc::forEachConfig([&](const hc::Config& c) {
    std::vector<Hit1> hits;
    size_t mism = 0;
    hc::traceBoth(bvh, rays, hits, mism, c.threads);
    EXPECT_EQ(mism, 0u);
    size_t hitCount = 0, falsePos = 0, offPlane = 0, badBary = 0;
    for (size_t i = 0; i < n; ++i) {
      if (hits[i].prim == kNoHit) continue;
      ++hitCount;
      // the float ray in double: where does it cross z = 0, and is that inside?
      const Vec3 o(rays[i].o[0], rays[i].o[1], rays[i].o[2]), d(rays[i].d[0], rays[i].d[1], rays[i].d[2]);
      const double tPlane = -o.z / d.z;
      const Vec3 p = o + tPlane * d;
      // barycentrics in double (area coordinates in the z = 0 plane)
      auto area = [](double ax, double ay, double bx, double by, double cx, double cy) {
        return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax);
      };
      const double A = area(v0[0], v0[1], v1[0], v1[1], v2[0], v2[1]);
      const double b0 = area(p.x, p.y, v1[0], v1[1], v2[0], v2[1]) / A;
      const double b1 = area(v0[0], v0[1], p.x, p.y, v2[0], v2[1]) / A;
      const double b2 = 1 - b0 - b1;
      // distance of the double crossing point outside the triangle, relative to the scene
      // scale (1e4): b_k * h_k, h_k the triangle's height over edge k
      const double h0 = A / std::hypot(v2[0] - v1[0], v2[1] - v1[1]), h1 = A / std::hypot(v2[0] - v0[0], v2[1] - v0[1]),
                   h2 = A / std::hypot(v1[0] - v0[0], v1[1] - v0[1]);
      const double outside = std::max({0.0, -b0 * h0, -b1 * h1, -b2 * h2}) / 10000;
      const double tol = 1e-6;
      if (!(tPlane > 0) || outside > tol) {
        if (falsePos < 3)
          std::printf("false positive: angle %.4g deg, b %.3g %.3g %.3g, t %.9g vs plane %.9g\n", angle[i], b0, b1, b2,
                      hits[i].t, tPlane);
        ++falsePos;
      }
      // the reported hit point lies on the plane
      const Vec3 q = o + double(hits[i].t) * d;
      if (std::fabs(q.z) > 1e-5 * 10000) ++offPlane;
      // the intersector's own barycentrics for the reported hit
      float uvwd[4] = {0, 0, 0, 1};
      const Shear sh = makeShear(rays[i].d);
      const float tt = intersectTriangle(rays[i].o, sh, v0, v1, v2, uvwd);
      EXPECT_EQ(tt, hits[i].t);
      for (int k = 0; k < 3; ++k) {
        const double bk = double(uvwd[k]) / uvwd[3];
        if (bk < -tol || bk > 1 + tol) ++badBary;
      }
    }
    EXPECT_EQ(falsePos, 0u);
    EXPECT_EQ(offPlane, 0u);
    EXPECT_EQ(badBary, 0u);
    EXPECT_GT(hitCount, n / 20);
    std::printf("[measured] H5 skinny triangle %s: %zu rays at 0.01-1 deg, %zu hits, %zu false positives, %zu off-plane\n",
                c.str().c_str(), n, hitCount, falsePos, offPlane);
  });
}

TEST(H5Grazing, PlaneAtGrazingIncidenceRendersFinite) {
  for (const double inc : {89.0, 89.9, 89.99}) {
    const double a = (90 - inc) * M_PI / 180;
    const std::string json = R"({ "version": 1,
      "camera": { "eye": [0, )" + hc::num(10 * std::sin(a)) + R"(, 10], "target": [0, 0, )" + hc::num(10 - 10 * std::cos(a)) + R"(], "fov_y": 20 },
      "image": { "width": 96, "height": 54, "background": [0.1, 0.1, 0.1] },
      "render": { "shading": "phong", "max_depth": 2, "cull_backfaces": false },
      "lights": [ { "type": "point", "position": [0, 0.5, -20] }, { "type": "directional", "direction": [0.3, -0.02, -1] } ],
      "materials": { "m": { "diffuse": { "checker": { "a": [0.9, 0.9, 0.9], "b": [0.1, 0.1, 0.1], "scale": 0.5 } },
                            "specular": 1, "shininess": 200, "reflect": 0.3 } },
      "objects": [ { "type": "quad", "corners": [[-1e4, 0, -1e4], [1e4, 0, -1e4], [1e4, 0, 1e4], [-1e4, 0, 1e4]], "material": "m" } ] })";
    const Scene scene = hc::sceneFromJson(json);
    size_t negatives = 0;
    for (std::string b : {"raster", "ray", "reference"}) {
      hc::forEachConfig([&](const hc::Config& c) {
        const hc::Rendered r = hc::render(scene, b, c.threads);
        HC_EXPECT_FINITE(r.fb);
        for (float v : r.fb.rgb) negatives += v < 0 ? 1 : 0;
      }, b != "reference");
    }
    EXPECT_EQ(negatives, 0u) << inc;
    std::printf("[measured] H5 plane at %.2f deg incidence, 3 backends: 0 non-finite, %zu negative values\n", inc, negatives);
  }
}

// Camera at z = cz looking along dz at the glass quad in z = 0 (normal +z, ior 1.5, no
// diffuse or specular). A white wall (ambient 1, diffuse 1, no lights) sits at z = wallZ;
// everything else is black background.
std::string glassScene(double cz, double dz, double wallZ) {
  const double W = 1e4;
  return R"({ "version": 1,
    "camera": { "eye": [0, 0, )" + hc::num(cz) + R"(], "target": [0, 0, )" + hc::num(cz + dz) + R"(], "fov_y": 100 },
    "image": { "width": 64, "height": 64, "background": [0, 0, 0] },
    "render": { "shading": "phong", "max_depth": 3, "cull_backfaces": false },
    "ambient": 1,
    "lights": [],
    "materials": { "glass": { "diffuse": [0, 0, 0], "transmit": 1, "ior": 1.5, "ambient": 0 },
                   "wall": { "diffuse": [1, 1, 1] } },
    "objects": [
      { "type": "quad", "corners": [[)" + hc::num(-W) + ", " + hc::num(-W) + R"(, 0], [)" + hc::num(W) + ", " + hc::num(-W) +
         R"(, 0], [)" + hc::num(W) + ", " + hc::num(W) + R"(, 0], [)" + hc::num(-W) + ", " + hc::num(W) + R"(, 0]], "material": "glass" },
      { "type": "quad", "corners": [[)" + hc::num(-W) + ", " + hc::num(-W) + ", " + hc::num(wallZ) + "], [" + hc::num(-W) + ", " +
         hc::num(W) + ", " + hc::num(wallZ) + "], [" + hc::num(W) + ", " + hc::num(W) + ", " + hc::num(wallZ) + "], [" +
         hc::num(W) + ", " + hc::num(-W) + ", " + hc::num(wallZ) + R"(]], "material": "wall" } ] })";
}

TEST(H6Fresnel, ReflectanceMatchesExactFresnelIncludingTIR) {
  // analytic values of the exact formula
  EXPECT_NEAR(ref::fresnelDielectric(1.0, 1.0 / 1.5), 0.04, 1e-4);
  const double crit = std::asin(1 / 1.5);
  EXPECT_EQ(ref::fresnelDielectric(std::cos(crit + 1e-6), 1.5), 1.0);
  // outside (camera at z = 1 looking down at the glass, wall behind the camera): pixel = R;
  // wall behind the glass instead: pixel = T. Inside (camera at z = -1 looking up, wall
  // below): pixel = R with eta = 1.5, R = 1 beyond the critical angle.
  struct Setup { const char* what; double cz, dz, wallZ, eta; bool transmitted; };
  const Setup setups[] = {{"outside R", 1, -1, 2, 1 / 1.5, false},
                          {"outside T", 1, -1, -2, 1 / 1.5, true},
                          {"inside R (TIR)", -1, 1, -2, 1.5, false}};
  for (std::string b : {"ray", "reference"}) {
    std::vector<Framebuffer> outsideRT;
    for (const Setup& s : setups) {
      const Scene scene = hc::sceneFromJson(glassScene(s.cz, s.dz, s.wallZ));
      const CameraFrame cam = CameraFrame::make(scene.camera, 64, 64);
      hc::forEachConfig([&](const hc::Config& c) {
        const hc::Rendered r = hc::render(scene, b, c.threads);
        HC_EXPECT_FINITE(r.fb);
        double maxErr = 0, centre = 0;
        size_t tirPixels = 0, tirExact = 0;
        for (int y = 0; y < 64; ++y)
          for (int x = 0; x < 64; ++x) {
            const Vec3 d = glm::normalize(cam.rayDirection(x + 0.5, y + 0.5));
            const double cosI = std::fabs(d.z);
            const double R = ref::fresnelDielectric(cosI, s.eta);
            const double expect = s.transmitted ? 1 - R : R;
            const double got = r.fb.pixel(x, y)[1];
            maxErr = std::max(maxErr, std::fabs(got - expect));
            if (x == 31 && y == 31) centre = got;
            if (s.eta > 1 && std::sqrt(1 - cosI * cosI) * s.eta > 1 + 1e-4) {
              ++tirPixels;
              tirExact += got == 1.0 ? 1 : 0;
            }
          }
        EXPECT_LE(maxErr, 1e-5) << s.what;
        if (!s.transmitted && s.eta < 1) {
          EXPECT_NEAR(centre, 0.04, 1e-4) << s.what;
        }
        if (s.eta > 1) {
          EXPECT_GT(tirPixels, 100u);
          EXPECT_EQ(tirExact, tirPixels) << "R = 1 exactly beyond the critical angle";
        }
        std::printf("[measured] H6 %s %s %s: max |pixel - exact Fresnel| %.2g, centre %.6f%s\n", b.c_str(), s.what,
                    c.str().c_str(), maxErr, centre,
                    s.eta > 1 ? (", TIR pixels exactly 1: " + std::to_string(tirExact) + "/" + std::to_string(tirPixels)).c_str() : "");
        if (c.threads == 1 && c.simd == simdTargets()[0] && s.eta < 1) outsideRT.push_back(r.fb);
      }, b == "ray");
    }
    ASSERT_EQ(outsideRT.size(), 2u);
    double maxSum = 0;
    for (size_t i = 0; i < outsideRT[0].rgb.size(); ++i)
      maxSum = std::max(maxSum, std::fabs(double(outsideRT[0].rgb[i]) + outsideRT[1].rgb[i] - 1.0));
    EXPECT_LE(maxSum, 1e-6) << "R + T = 1";
    std::printf("[measured] H6 %s: max |R + T - 1| = %.2g\n", b.c_str(), maxSum);
  }
}

TEST(H6Fresnel, HallOfMirrorsStopsAtMaxDepth) {
  const std::string json = R"({ "version": 1,
    "camera": { "eye": [0, 0, 0], "target": [0.3, 0.1, -1], "fov_y": 60 },
    "image": { "width": 64, "height": 36, "background": [0, 0, 0] },
    "render": { "shading": "phong", "cull_backfaces": false },
    "ambient": 0.2,
    "lights": [ { "type": "point", "position": [0, 0.5, 0] } ],
    "materials": { "mirror": { "diffuse": [0.05, 0.05, 0.05], "reflect": 1 } },
    "objects": [ { "type": "quad", "corners": [[-50, -50, -1], [50, -50, -1], [50, 50, -1], [-50, 50, -1]], "material": "mirror" },
                 { "type": "quad", "corners": [[-50, -50, 1], [-50, 50, 1], [50, 50, 1], [50, -50, 1]], "material": "mirror" } ] })";
  const Scene scene = hc::sceneFromJson(json);
  for (std::string b : {"ray", "reference"}) {
    PlaneVector<float> prev;
    for (const int depth : {1, 4, 8, 16, 64}) {
      const hc::Rendered r = hc::render(scene, b, 2, [&](RenderOptions& o) {
        o.maxDepth = depth;
        o.minWeight = 0;  // no contribution cut-off: only max_depth ends the paths
      });
      HC_EXPECT_FINITE(r.fb);
      const uint64_t pixels = uint64_t(r.fb.width) * r.fb.height;
      EXPECT_LE(r.stats.counters.raysReflect, pixels * uint64_t(depth)) << b.c_str() << " depth " << depth;
      if (depth <= 8) {
        EXPECT_EQ(r.stats.counters.raysReflect, pixels * uint64_t(depth)) << "every ray bounces to the cap";
      }
      if (!prev.empty()) {
        size_t decreasing = 0;
        for (size_t i = 0; i < prev.size(); ++i) decreasing += r.fb.rgb[i] < prev[i] ? 1 : 0;
        EXPECT_EQ(decreasing, 0u) << b.c_str() << " depth " << depth;
      }
      prev = r.fb.rgb;
      std::printf("[measured] H6 hall of mirrors %s max_depth %d: %llu reflection rays (cap %llu), %.3f s\n", b.c_str(),
                  depth, (unsigned long long)r.stats.counters.raysReflect, (unsigned long long)(pixels * depth),
                  r.stats.seconds.render);
    }
  }
}

}  // namespace
}  // namespace tegel

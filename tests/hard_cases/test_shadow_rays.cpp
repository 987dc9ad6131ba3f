// H3 and H4 (docs/hard-cases.md): shadow rays that start on a
// surface.
//  - H3 self-intersection: a lit plane with no occluders, plane scale 1e-3..1e5, translated
//    by 0 and 1e5, light elevations 90..0.1 degrees: 0 shadowed pixels, every pixel equals
//    albedo * N.L to 1e-4 relative; a cube resting on the plane casts a contact shadow with
//    no lit gap under its edge (<= 1 px).
//  - H4 shadow terminator: coarse smooth-shaded icospheres (subdivision 1 and 2), light at 60
//    degrees from the view axis: no self-shadowed pixel where the shading normal gives
//    n.l > 0.2 (Hanika 2021, RayConfig::terminatorFix; the count without the fix is printed as
//    the "before"); an occluder between light and sphere still casts its full shadow. The
//    icospheres are convex, and no pixel centre falls in their artifact band (n_s.l > 0 >
//    n_g.l), so the before/after is shown on a coarse non-convex torus (144 triangles, light
//    20 degrees above the torus plane): self-shadowed pixels with n_s.l > 0.2 that the
//    analytic torus leaves lit, without the fix (> 0, the artifact) and with it (0).
// Backends: ray (every SIMD target, 1 and 2 threads) and reference. Phong shading throughout:
// flat and Gouraud lighting is unshadowed by design (docs/scene-format.md "Shading models").
#include "hard_case_util.h"
#include "core/image_io.h"
#include "raytrace/reference_tracer.h"

namespace tegel {
namespace {

std::string planeScene(double scale, double translate, double elevationDeg, bool shadows) {
  const double e = elevationDeg * M_PI / 180;
  const Vec3 dir(-std::cos(e), -std::sin(e), 0);  // light travels down and toward -x
  const Vec3 T(translate, 0.5 * translate, -translate);
  const double s = scale;
  Mesh plane;
  plane.positions = {T + s * Vec3(-2, 0, -2), T + s * Vec3(2, 0, -2), T + s * Vec3(2, 0, 2), T + s * Vec3(-2, 0, 2)};
  plane.indices = {{0, 2, 1}, {0, 3, 2}};
  return R"({ "version": 1,
    "camera": { "eye": )" + hc::vec(T + s * Vec3(0.3, 1.6, 1.2)) + R"(, "target": )" + hc::vec(T) + R"(, "fov_y": 50 },
    "image": { "width": 64, "height": 36, "background": [0, 0, 0] },
    "render": { "shading": "phong", "max_depth": 0 },
    "ambient": 0,
    "lights": [ { "type": "directional", "direction": )" + hc::vec(dir) + R"(, "shadows": )" + (shadows ? "true" : "false") + R"( } ],
    "materials": { "m": { "diffuse": [0.5, 0.5, 0.5] } },
    "objects": [ )" + hc::trianglesJson(plane, "m", false) + " ] }";
}

TEST(H3SelfIntersection, LitPlaneHasNoAcneAtAnyScaleTranslationOrElevation) {
  size_t worstShadowed = 0;
  double worstRel = 0;
  for (const double scale : {1e-3, 1.0, 1e3, 1e5})
    for (const double translate : {0.0, 1e5})
      for (const double elev : {90.0, 45.0, 10.0, 1.0, 0.1}) {
        SCOPED_TRACE("scale " + hc::num(scale) + " translate " + hc::num(translate) + " elevation " + hc::num(elev));
        const Scene scene = hc::sceneFromJson(planeScene(scale, translate, elev, true));
        const double expected = 0.5 * std::sin(elev * M_PI / 180);
        auto checkImage = [&](const hc::Rendered& r) {
          HC_EXPECT_FINITE(r.fb);
          size_t shadowed = 0, plane = 0;
          double maxRel = 0;
          for (size_t i = 0; i < r.fb.depth.size(); ++i) {
            if (!std::isfinite(r.fb.depth[i])) continue;
            ++plane;
            const double v = r.fb.rgb[3 * i];
            const double rel = std::fabs(v - expected) / expected;
            maxRel = std::max(maxRel, rel);
            shadowed += v < 0.5 * expected ? 1 : 0;
          }
          EXPECT_GT(plane, r.fb.depth.size() / 2);
          EXPECT_GE(r.stats.counters.raysShadow, plane) << "every plane pixel must trace a shadow ray";
          EXPECT_EQ(shadowed, 0u);
          EXPECT_LE(maxRel, 1e-4);
          worstShadowed = std::max(worstShadowed, shadowed);
          worstRel = std::max(worstRel, maxRel);
        };
        hc::forEachConfig([&](const hc::Config& c) {
          checkImage(hc::render(scene, "ray", c.threads));
        }, /*simd=*/elev == 1.0);
        checkImage(hc::render(scene, "reference", 2));
      }
  std::printf("[measured] H3 lit plane (40 scenes, ray + reference): max shadowed pixels %zu, max rel error %.3g\n",
              worstShadowed, worstRel);
}

// A unit cube on the plane, light from +x at 45 degrees; the camera looks at the cube's
// shadowed -x face from the -x side. Below every column of that face, the first plane pixel
// must already be in shadow (a lit pixel there is a gap between cube and shadow).
TEST(H3SelfIntersection, CubeContactShadowHasNoGap) {
  for (const double translate : {0.0, 1e5}) {
    const Vec3 T(translate, 0, translate);
    Mesh plane;
    plane.positions = {T + Vec3(-6, 0, -6), T + Vec3(6, 0, -6), T + Vec3(6, 0, 6), T + Vec3(-6, 0, 6)};
    plane.indices = {{0, 2, 1}, {0, 3, 2}};
    // a box with unshared corners, so the computed vertex normals are the face normals
    Mesh box = makeBox(T + Vec3(-0.5, 0, -0.5), T + Vec3(0.5, 1, 0.5)), cube;
    for (const auto& t : box.indices) {
      const uint32_t b = uint32_t(cube.positions.size());
      for (uint32_t k : t) cube.positions.push_back(box.positions[k]);
      cube.indices.push_back({b, b + 1, b + 2});
    }
    const std::string json = R"({ "version": 1,
      "camera": { "eye": )" + hc::vec(T + Vec3(-3.5, 0.8, 0.4)) + R"(, "target": )" + hc::vec(T + Vec3(0, 0.3, 0)) + R"(, "fov_y": 40 },
      "image": { "width": 160, "height": 90, "background": [0, 0, 0] },
      "render": { "shading": "phong", "max_depth": 0 },
      "ambient": 0.05,
      "lights": [ { "type": "directional", "direction": [-0.70710678, -0.70710678, 0] } ],
      "materials": { "m": { "diffuse": [0.8, 0.8, 0.8] }, "c": { "diffuse": [0.8, 0.2, 0.2] } },
      "objects": [ )" + hc::trianglesJson(plane, "m", false) + ", " + hc::trianglesJson(cube, "c", false) + " ] }";
    const Scene scene = hc::sceneFromJson(json);
    auto check = [&](const hc::Rendered& r) {
      HC_EXPECT_FINITE(r.fb);
      const int W = r.fb.width, H = r.fb.height;
      size_t columns = 0, gaps = 0;
      for (int x = 0; x < W; ++x) {
        // lowest pixel of the cube (red) in this column
        int bottom = -1;
        for (int y = 0; y < H; ++y) {
          const float* p = r.fb.pixel(x, y);
          if (p[0] > 2 * p[1] + 1e-3f) bottom = y;
        }
        if (bottom < 0 || bottom + 2 >= H) continue;
        ++columns;
        // the plane pixel below the edge: lit plane = 0.8 * (0.05 + 0.707), shadowed = 0.04
        const float* below = r.fb.pixel(x, bottom + 2);
        gaps += below[1] > 0.3f ? 1 : 0;
      }
      if (std::getenv("HC_DEBUG")) writeImage("/tmp/hc_contact.png", r.fb);
      EXPECT_GT(columns, 20u);
      EXPECT_EQ(gaps, 0u) << "lit pixels between cube and shadow";
      return gaps;
    };
    size_t gaps = 0;
    hc::forEachConfig([&](const hc::Config& c) { gaps += check(hc::render(scene, "ray", c.threads)); },
                      translate == 0);
    gaps += check(hc::render(scene, "reference", 2));
    std::printf("[measured] H3 contact shadow, translate %g: %zu columns with a lit gap (> 1 px)\n", translate, gaps);
  }
}

std::string terminatorScene(int sub, bool occluder) {
  Mesh ico = makeIcosphere(sub);  // unit sphere, smooth vertex normals
  // light at 60 degrees from the view axis (camera on +z)
  const Vec3 toLight(std::sin(M_PI / 3), 0, std::cos(M_PI / 3));
  std::string objs = hc::trianglesJson(ico, "m", true);
  if (occluder) objs += R"(, { "type": "sphere", "center": )" + hc::vec(3.0 * toLight + Vec3(0, 0.3, 0)) + R"(, "radius": 0.35, "material": "m" })";
  return R"({ "version": 1,
    "camera": { "eye": [0, 0, 4], "target": [0, 0, 0], "fov_y": 35 },
    "image": { "width": 96, "height": 96, "background": [0, 0, 0] },
    "render": { "shading": "phong", "max_depth": 0 },
    "ambient": 0,
    "lights": [ { "type": "directional", "direction": )" + hc::vec(-toLight) + R"( } ],
    "materials": { "m": { "diffuse": [1, 1, 1] } },
    "objects": [ )" + objs + " ] }";
}

// Per pixel centre, by a double-precision ray cast of the icosphere: the interpolated shading
// normal's n.l, or -1 where the ray misses or the shading normal faces away from the viewer
// (two-sided lighting flips it there, which is not the terminator case).
size_t terminatorBand_ = 0;  // pixels with n_s.l > 0 > n_g.l (where the artifact can occur)
std::vector<double> shadingNdotL(const Scene& scene) {
  terminatorBand_ = 0;
  const Mesh& m = scene.meshes[0];
  const CameraFrame cam = CameraFrame::make(scene.camera, scene.image.width, scene.image.height);
  const Vec3 l = -scene.lights[0].direction;
  std::vector<double> out(size_t(cam.width) * cam.height, -1.0);
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x) {
      const Vec3 d = glm::normalize(cam.rayDirection(x + 0.5, y + 0.5));
      const ref::RefRay r = ref::RefRay::make(cam.eye, d);
      double best = 1e300;
      Vec3 ns(0), ng(0);
      for (const auto& t : m.indices) {
        ref::TriangleHit h;
        if (ref::intersectTriangle(r, m.positions[t[0]], m.positions[t[1]], m.positions[t[2]], best, h) && h.t < best) {
          best = h.t;
          ns = glm::normalize(h.b0 * m.normals[t[0]] + h.b1 * m.normals[t[1]] + h.b2 * m.normals[t[2]]);
          ng = glm::cross(m.positions[t[1]] - m.positions[t[0]], m.positions[t[2]] - m.positions[t[0]]);
        }
      }
      if (best < 1e300 && glm::dot(ns, -d) > 0) out[size_t(y) * cam.width + x] = glm::dot(ns, l);
      if (best < 1e300 && glm::dot(ns, l) > 0 && glm::dot(ng, l) < 0) ++terminatorBand_;
    }
  return out;
}

// Pixels with n_s.l > 0.2 that the shadowed render darkens below the unshadowed one.
size_t selfShadowed(const std::vector<double>& ndotl, const Framebuffer& lit, const Framebuffer& shadowed,
                    double threshold = 0.2) {
  size_t n = 0;
  for (size_t i = 0; i < lit.depth.size(); ++i)
    if (ndotl[i] > threshold && shadowed.rgb[3 * i] < lit.rgb[3 * i] - 1e-4f) ++n;
  return n;
}

TEST(H4ShadowTerminator, NoSelfShadowWhereShadingNormalFacesLight) {
  for (const int sub : {1, 2}) {
    SCOPED_TRACE("subdivision " + std::to_string(sub));
    Scene scene = hc::sceneFromJson(terminatorScene(sub, false));
    Scene noShadow = scene;
    noShadow.lights[0].shadows = false;
    const hc::Rendered lit = hc::render(noShadow, "reference", 2);
    const std::vector<double> ndotl = shadingNdotL(scene);
    size_t before = 0, after = 0, before02 = 0, after02 = 0;
    hc::forEachConfig([&](const hc::Config& c) {
      const hc::Rendered on = hc::render(scene, "ray", c.threads);
      const hc::Rendered off = hc::render(scene, "ray", c.threads, [](RenderOptions& o) { o.knobs["terminator_fix"] = 0; });
      const hc::Rendered litRay = hc::render(noShadow, "ray", c.threads);
      HC_EXPECT_FINITE(on.fb);
      HC_EXPECT_FINITE(off.fb);
      after = selfShadowed(ndotl, litRay.fb, on.fb);
      EXPECT_EQ(after, 0u);
      before = selfShadowed(ndotl, litRay.fb, off.fb);
      EXPECT_EQ(before, 0u) << "without the fix";
      before02 = selfShadowed(ndotl, litRay.fb, off.fb, 0.02);
      after02 = selfShadowed(ndotl, litRay.fb, on.fb, 0.02);
    });
    const hc::Rendered ref = hc::render(scene, "reference", 2);
    const size_t refCount = selfShadowed(ndotl, lit.fb, ref.fb);
    EXPECT_EQ(refCount, 0u) << "reference";
    size_t eligible = 0;
    for (double v : ndotl) eligible += v > 0.2 ? 1 : 0;
    std::printf("[measured] H4 icosphere sub %d: self-shadowed pixels among %zu with n.l > 0.2: ray %zu without the fix, "
                "%zu with it; reference (fix on) %zu; with n.l > 0.02: %zu without the fix, %zu with it; %zu pixels have n_s.l > 0 > n_g.l\n", sub, eligible,
                before, after, refCount, before02, after02, terminatorBand_);
  }
}

TEST(H4ShadowTerminator, OccluderStillCastsItsShadow) {
  const Scene scene = hc::sceneFromJson(terminatorScene(2, true));
  Scene noShadow = scene;
  noShadow.lights[0].shadows = false;
  auto shadowedCount = [](const Framebuffer& lit, const Framebuffer& sh) {
    size_t n = 0;
    for (size_t i = 0; i < lit.depth.size(); ++i) n += sh.rgb[3 * i] < 0.5f * lit.rgb[3 * i] ? 1 : 0;
    return n;
  };
  const hc::Rendered refLit = hc::render(noShadow, "reference", 2);
  const size_t refCount = shadowedCount(refLit.fb, hc::render(scene, "reference", 2).fb);
  hc::forEachConfig([&](const hc::Config& c) {
    const hc::Rendered lit = hc::render(noShadow, "ray", c.threads);
    const size_t on = shadowedCount(lit.fb, hc::render(scene, "ray", c.threads).fb);
    const size_t off = shadowedCount(lit.fb, hc::render(scene, "ray", c.threads, [](RenderOptions& o) {
                                       o.knobs["terminator_fix"] = 0;
                                     }).fb);
    EXPECT_GT(refCount, 30u);
    EXPECT_LE(std::fabs(double(on) - double(refCount)), 0.01 * refCount + 1) << on << " vs reference " << refCount;
    std::printf("[measured] H4 occluder shadow %s: %zu px with the fix, %zu without, %zu reference\n", c.str().c_str(), on,
                off, refCount);
  });
}


// ---- H4 on a non-convex mesh: a coarse torus -------------------------------------------
// On a convex mesh the artifact needs n_s.l > 0 > n_g.l, a band no pixel centre of the
// icospheres above falls in. A coarse torus (axis y, major radius 1, minor radius kTorusR,
// kTorusNu x kTorusNv quads, exact torus normals at the vertices) has saddle regions and
// long facets whose neighbours stand above their plane. Ground truth for "really shadowed":
// the analytic torus, by sphere tracing its exact distance function in double.
constexpr double kTorusR = 0.45;

Mesh makeCoarseTorus(int nu, int nv) {
  Mesh m;
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < nv; ++j) {
      const double th = 2 * M_PI * i / nu, ph = 2 * M_PI * j / nv;
      const Vec3 n(std::cos(ph) * std::cos(th), std::sin(ph), std::cos(ph) * std::sin(th));
      m.positions.push_back(Vec3(std::cos(th), 0, std::sin(th)) + kTorusR * n);
      m.normals.push_back(n);
    }
  auto id = [&](int i, int j) { return uint32_t(((i + nu) % nu) * nv + (j + nv) % nv); };
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < nv; ++j) {
      // outward: (d/dtheta) x (d/dphi) points inward here, so the order is (i,j),(i,j+1),(i+1,j+1)
      m.indices.push_back({id(i, j), id(i, j + 1), id(i + 1, j + 1)});
      m.indices.push_back({id(i, j), id(i + 1, j + 1), id(i + 1, j)});
    }
  return m;
}

double torusSdf(const Vec3& p) {
  const double q = std::sqrt(p.x * p.x + p.z * p.z) - 1.0;
  return std::sqrt(q * q + p.y * p.y) - kTorusR;
}

// Smallest distance of the analytic torus to the ray p + t l, t in [t0, 6] (the torus lies
// within 1.5 of the origin), by sphere tracing; <= 0 when the ray enters the torus.
double torusClearance(const Vec3& p, const Vec3& l, double t0) {
  double t = t0, best = 1e300;
  for (int it = 0; it < 2000 && t < 6; ++it) {
    const double d = torusSdf(p + t * l);
    best = std::min(best, d);
    if (d < 1e-9) return 0;
    t += std::max(d, 1e-6);
  }
  return best;
}

struct TorusPixels {
  std::vector<double> ndotl;   // per pixel: interpolated (unflipped) n_s.l, -1 on a miss / back-facing
  std::vector<char> eligible;  // n_s.l > 0.2 and the analytic torus leaves the light free
  size_t eligibleCount = 0, realShadow = 0;
  std::vector<std::array<double, 3>> clear;  // analytic clearance from t = 1e-3, 0.05, 0.3 (printed)
};

// Per pixel centre, by a double ray cast of the coarse mesh: n_s.l, and whether the light is
// free for the analytic torus from the corresponding analytic surface point (same theta,
// phi), with a margin of `margin` beyond the start's neighbourhood (the coarse facets stand
// up to ~0.05 off the torus, so near the boundary of a real shadow both answers are right).
TorusPixels torusPixels(const Scene& scene, double margin) {
  TorusPixels out;
  const Mesh& m = scene.meshes[0];
  const CameraFrame cam = CameraFrame::make(scene.camera, scene.image.width, scene.image.height);
  const Vec3 l = -scene.lights[0].direction;
  out.ndotl.assign(size_t(cam.width) * cam.height, -1.0);
  out.eligible.assign(out.ndotl.size(), 0);
  out.clear.assign(out.ndotl.size(), {0, 0, 0});
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x) {
      const Vec3 d = glm::normalize(cam.rayDirection(x + 0.5, y + 0.5));
      const ref::RefRay r = ref::RefRay::make(cam.eye, d);
      double best = 1e300;
      Vec3 ns(0), p(0);
      for (const auto& t : m.indices) {
        ref::TriangleHit h;
        if (ref::intersectTriangle(r, m.positions[t[0]], m.positions[t[1]], m.positions[t[2]], best, h) && h.t < best) {
          best = h.t;
          ns = glm::normalize(h.b0 * m.normals[t[0]] + h.b1 * m.normals[t[1]] + h.b2 * m.normals[t[2]]);
          p = h.b0 * m.positions[t[0]] + h.b1 * m.positions[t[1]] + h.b2 * m.positions[t[2]];
        }
      }
      if (best >= 1e300 || glm::dot(ns, -d) <= 0) continue;
      const size_t i = size_t(y) * cam.width + x;
      out.ndotl[i] = glm::dot(ns, l);
      if (out.ndotl[i] <= 0.2) continue;
      // analytic point with the same theta and phi
      const double th = std::atan2(p.z, p.x);
      const Vec3 c(std::cos(th), 0, std::sin(th));
      const Vec3 pa = c + kTorusR * glm::normalize(p - c);
      const bool free = torusClearance(pa, l, 1e-3) > 0 && torusClearance(pa, l, 0.3) > margin;
      out.realShadow += free ? 0 : 1;
      out.clear[i] = {torusClearance(pa, l, 1e-3), torusClearance(pa, l, 0.05), torusClearance(pa, l, 0.3)};
      out.eligible[i] = free;
      out.eligibleCount += free;
    }
  return out;
}

std::string torusScene(int nu, int nv, const Vec3& toLight) {
  const Mesh torus = makeCoarseTorus(nu, nv);
  return R"({ "version": 1,
    "camera": { "eye": [0, 2.4, 3.0], "target": [0, -0.1, 0], "fov_y": 40 },
    "image": { "width": 128, "height": 96, "background": [0, 0, 0] },
    "render": { "shading": "phong", "max_depth": 0, "cull_backfaces": false },
    "ambient": 0,
    "lights": [ { "type": "directional", "direction": )" + hc::vec(-toLight) + R"( } ],
    "materials": { "m": { "diffuse": [1, 1, 1] } },
    "objects": [ )" + hc::trianglesJson(torus, "m", true) + " ] }";
}

Vec3 lightFrom(double elevDeg, double azDeg) {
  const double e = elevDeg * M_PI / 180, a = azDeg * M_PI / 180;
  return Vec3(std::cos(e) * std::sin(a), std::sin(e), std::cos(e) * std::cos(a));
}

struct TorusCounts {
  size_t eligible = 0, realShadow = 0, off = 0, on = 0;
};

// Self-shadowed eligible pixels of `kind` without and with the fix (one configuration).
TorusCounts torusCounts(const Scene& scene, const TorusPixels& tp, const std::string& kind, int threads,
                        const char* debugName = nullptr) {
  Scene noShadow = scene;
  noShadow.lights[0].shadows = false;
  const hc::Rendered lit = hc::render(noShadow, kind, threads);
  const hc::Rendered off = hc::render(scene, kind, threads, [](RenderOptions& o) { o.knobs["terminator_fix"] = 0; });
  const hc::Rendered on = hc::render(scene, kind, threads);
  HC_EXPECT_FINITE(off.fb);
  HC_EXPECT_FINITE(on.fb);
  auto bad = [&](const Framebuffer& sh, size_t i) { return tp.eligible[i] && sh.rgb[3 * i] < lit.fb.rgb[3 * i] - 1e-4f; };
  TorusCounts c;
  c.eligible = tp.eligibleCount;
  c.realShadow = tp.realShadow;
  for (size_t i = 0; i < lit.fb.depth.size(); ++i) {
    c.off += bad(off.fb, i);
    c.on += bad(on.fb, i);
    if (debugName && bad(on.fb, i))
      std::printf("  with the fix: pixel %zu,%zu n_s.l %.3f, analytic shadow ray clears the torus by %.4f (t >= 1e-3), "
                  "%.4f (t >= 0.05), %.4f (t >= 0.3)\n", i % lit.fb.width, i / lit.fb.width, tp.ndotl[i], tp.clear[i][0],
                  tp.clear[i][1], tp.clear[i][2]);
  }
  if (debugName && std::getenv("HC_DEBUG")) {
    // 4x nearest-neighbour enlargements, to look at: without, with the fix, and a mask (green:
    // eligible, red/yellow: eligible and self-shadowed without the fix)
    auto big = [](const Framebuffer& f) {
      Framebuffer b;
      b.resize(4 * f.width, 4 * f.height);
      for (int y = 0; y < b.height; ++y)
        for (int x = 0; x < b.width; ++x)
          for (int k = 0; k < 3; ++k) b.rgb[3 * (size_t(y) * b.width + x) + k] = f.pixel(x / 4, y / 4)[k];
      return b;
    };
    const std::string base = std::string("/tmp/hc_torus_") + debugName;
    writeImage(base + "_off.png", big(off.fb));
    writeImage(base + "_on.png", big(on.fb));
    Framebuffer mk = off.fb;
    for (size_t i = 0; i < mk.depth.size(); ++i) {
      mk.rgb[3 * i] = bad(off.fb, i) ? 1.0f : 0.3f * off.fb.rgb[3 * i];
      mk.rgb[3 * i + 1] = tp.eligible[i] ? 0.5f : 0.3f * off.fb.rgb[3 * i];
      mk.rgb[3 * i + 2] = 0.3f * off.fb.rgb[3 * i];
    }
    writeImage(base + "_mask.png", big(mk));
  }
  return c;
}

// The non-convex before/after: a 12 x 6 torus (144 triangles) lit at 20 degrees elevation
// from the side. Without the fix a whole facet on the lower right turns black although its
// interpolated normals face the light (docs/hard-cases.md; HC_DEBUG=1 writes
// /tmp/hc_torus_main_{off,on,mask}.png); with the fix no eligible pixel is self-shadowed.
TEST(H4ShadowTerminator, CoarseTorusBeforeAndAfterTheFix) {
  const Scene scene = hc::sceneFromJson(torusScene(12, 6, lightFrom(20, 90)));
  const TorusPixels tp = torusPixels(scene, 0.06);
  bool first = true;
  hc::forEachConfig([&](const hc::Config& cfg) {
    const TorusCounts c = torusCounts(scene, tp, "ray", cfg.threads, first ? "main" : nullptr);
    first = false;
    EXPECT_GT(c.eligible, 2000u);
    EXPECT_GE(c.off, 20u) << "the artifact must be visible without the fix, or this scene shows nothing";
    EXPECT_EQ(c.on, 0u);
    std::printf("[measured] H4 coarse torus 12x6, light 20 deg elevation ray %s: self-shadowed pixels among %zu with "
                "n_s.l > 0.2 and the analytic torus unshadowed (%zu really shadowed, excluded): %zu without the fix, "
                "%zu with it\n", cfg.str().c_str(), c.eligible, c.realShadow, c.off, c.on);
  });
  const TorusCounts r = torusCounts(scene, tp, "reference", 2);
  EXPECT_GE(r.off, 20u) << "reference";
  EXPECT_EQ(r.on, 0u) << "reference";
  std::printf("[measured] H4 coarse torus 12x6 reference: %zu without the fix, %zu with it\n", r.off, r.on);
}

// Other light directions (best target, 2 threads): printed, and the fix must never make it
// worse. At 35 degrees elevation a few pixels stay shadowed with the fix, at the concave
// inner rim: there the facets stand out of the analytic torus (chords in theta, toward the
// axis) and Hanika's lift is a no-op (the point lies above its vertices' tangent planes).
TEST(H4ShadowTerminator, CoarseTorusLightSweep) {
  size_t sumOff = 0, sumOn = 0;
  for (const double elev : {10.0, 20.0, 35.0})
    for (const double az : {0.0, 30.0, 90.0}) {
      const Scene scene = hc::sceneFromJson(torusScene(12, 6, lightFrom(elev, az)));
      const TorusPixels tp = torusPixels(scene, 0.06);
      std::printf("[measured] H4 coarse torus 12x6, light elevation %g azimuth %g:\n", elev, az);
      const TorusCounts c = torusCounts(scene, tp, "ray", 2, "sweep");
      std::printf("[measured]   %zu eligible (%zu really shadowed): %zu without the fix, %zu with it\n", c.eligible,
                  c.realShadow, c.off, c.on);
      EXPECT_LE(c.on, c.off) << "elevation " << elev << " azimuth " << az;
      sumOff += c.off;
      sumOn += c.on;
    }
  EXPECT_LE(10 * sumOn, sumOff) << "the fix must remove at least 90% of the artifact";
  std::printf("[measured] H4 coarse torus sweep (9 light directions): %zu self-shadowed pixels without the fix, %zu with it\n",
              sumOff, sumOn);
}

}  // namespace
}  // namespace tegel

// The raster front end (raster/frontend.h): the one-pass SIMD vertex stage against a scalar
// statement of its contract (camera-relative in double, then float projection) and the SIMD
// triangle filter of the binning stage against its one-triangle reference, at every SIMD
// target, on random, degenerate, off-screen, flagged and tie-rule inputs.
#include "core/shading.h"
#include "raster/frontend.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

namespace tegel {
namespace {

using namespace raster;

TEST(RasterFrontEnd, VertexStageMatchesScalarContractAtEveryTarget) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1, 1);
  const double eye[3] = {1.0e7 + 0.25, -3.0e6, 2.5};  // huge coordinates near the eye (H10)
  std::vector<double> wx, wy, wz;
  for (int i = 0; i < 1003; ++i) {  // not a multiple of any lane count
    const double s = i % 7 == 0 ? 1e4 : (i % 7 == 1 ? 1e-3 : 10.0);
    wx.push_back(eye[0] + s * u(rng));
    wy.push_back(eye[1] + s * u(rng));
    wz.push_back(eye[2] + s * u(rng) - (i % 3 == 0 ? 0.0 : 5.0));
  }
  wx[5] = std::numeric_limits<double>::quiet_NaN();
  wy[6] = std::numeric_limits<double>::infinity();
  wz[7] = eye[2];  // on the eye plane: w = 0
  VertexJob job;
  job.wx = wx.data(); job.wy = wy.data(); job.wz = wz.data();
  for (int k = 0; k < 3; ++k) job.eye[k] = eye[k];
  // looking down -z, slightly rotated
  const float c = std::cos(0.1f), s = std::sin(0.1f);
  const float right[3] = {c, s, 0}, up[3] = {-s, c, 0}, fwd[3] = {0, 0, -1};
  for (int k = 0; k < 3; ++k) { job.right[k] = right[k]; job.up[k] = up[k]; job.forward[k] = fwd[k]; }
  job.halfW = 80; job.halfH = 45; job.kx = 96; job.ky = 108; job.nearW = 1e-3f;
  // the contract, one vertex at a time
  std::vector<VertexOut> ref(wx.size());
  std::vector<float> refAttr(wx.size() * kAttrStride, -1.f);
  for (size_t i = 0; i < wx.size(); ++i) {
    const float px = cameraRelative(wx[i], eye[0]), py = cameraRelative(wy[i], eye[1]),
                pz = cameraRelative(wz[i], eye[2]);
    refAttr[i * kAttrStride + 0] = px;
    refAttr[i * kAttrStride + 1] = py;
    refAttr[i * kAttrStride + 2] = pz;
    const float vx = (px * right[0] + py * right[1]) + pz * right[2];
    const float vy = (px * up[0] + py * up[1]) + pz * up[2];
    const float w = (px * fwd[0] + py * fwd[1]) + pz * fwd[2];
    const float q = 1.0f / w;
    const float x = job.halfW + (job.kx * vx) * q, y = job.halfH - (job.ky * vy) * q;
    uint32_t f = 0;
    if (!(w > job.nearW)) f |= kOutNear;
    if (!(x >= -float(kGuardBand))) f |= kOutLeft;
    if (!(x <= float(kGuardBand))) f |= kOutRight;
    if (!(y >= -float(kGuardBand))) f |= kOutTop;
    if (!(y <= float(kGuardBand))) f |= kOutBottom;
    if (!(std::abs(px) < INFINITY && std::abs(py) < INFINITY && std::abs(pz) < INFINITY)) f |= kInvalid | kOutAny;
    ref[i] = f ? VertexOut{kFlaggedX, 0, 0.f, f}
               : VertexOut{int32_t(std::nearbyint(x * kSubPixel)), int32_t(std::nearbyint(y * kSubPixel)), q, 0};
  }
  int flagged = 0;
  for (const VertexOut& v : ref) flagged += v.flags != 0;
  EXPECT_GT(flagged, 100);
  EXPECT_LT(flagged, 900);
  for (const std::string& t : simdTargets()) {
    ASSERT_TRUE(forceSimdTarget(t));
    std::vector<VertexOut> out(wx.size());
    std::vector<float> attr(wx.size() * kAttrStride, -1.f);
    // two ranges, the second starting off any lane boundary
    for (auto [b, e] : {std::pair<size_t, size_t>{0, 517}, {517, wx.size()}}) {
      VertexJob j = job;
      j.begin = b; j.end = e;
      j.out = out.data();
      j.attr = attr.data();
      vertexStageWorld(j);
    }
    for (size_t i = 0; i < wx.size(); ++i) {
      ASSERT_EQ(out[i].flags, ref[i].flags) << t << " vertex " << i;
      ASSERT_EQ(out[i].x, ref[i].x) << t << " vertex " << i;
      ASSERT_EQ(out[i].y, ref[i].y) << t << " vertex " << i;
      ASSERT_EQ(out[i].q, ref[i].q) << t << " vertex " << i;
    }
    for (size_t i = 0; i < wx.size(); ++i)  // bit for bit (unspecified for invalid vertices)
      if (!(ref[i].flags & kInvalid)) {
        ASSERT_EQ(std::memcmp(&attr[i * kAttrStride], &refAttr[i * kAttrStride], kAttrStride * 4), 0)
            << t << " vertex " << i;
      }
  }
  forceSimdTarget("");
}

TEST(RasterFrontEnd, TriangleFilterMatchesScalarAtEveryTarget) {
  std::mt19937 rng(5);
  const int W = 160, H = 90;
  // vertices: on and off screen, pixel-centre ties, a few flagged (clip or invalid)
  std::vector<VertexOut> verts;
  std::uniform_int_distribution<int32_t> on(-4 * kSubPixel, (W + 4) * kSubPixel);
  std::uniform_int_distribution<int32_t> far(-3000 * kSubPixel, 3000 * kSubPixel);
  for (int i = 0; i < 600; ++i) {
    VertexOut v{on(rng), on(rng) * H / W, 1.0f / (1 + i), 0};
    if (i % 9 == 0) { v.x = far(rng); v.y = far(rng); }
    if (i % 4 == 1) v.x = (v.x / kSubPixel) * kSubPixel + kHalfPixel;  // sample-centre ties
    if (i % 31 == 3) v = {kFlaggedX, 0, 0.f, kOutNear};
    if (i % 97 == 5) v = {kFlaggedX, 0, 0.f, kInvalid | kOutAny};
    verts.push_back(v);
  }
  std::vector<uint32_t> idx;
  std::uniform_int_distribution<uint32_t> pick(0, 599);
  for (int t = 0; t < 5000; ++t) {
    uint32_t a = pick(rng), b = pick(rng), c = pick(rng);
    if (t % 10 == 0) { b = (a + 1) % 600; c = (a + 2) % 600; }  // small, nearby triangles
    if (t % 53 == 0) c = a;                                      // degenerate
    idx.insert(idx.end(), {a, b, c});
  }
  // triangles with vertices of their own: tiny ones (most between sample positions), and
  // ones entirely left of, above, right of or below the screen
  std::uniform_int_distribution<int32_t> nearby(0, 90);
  for (int t = 0; t < 1200; ++t) {
    int32_t bx = on(rng), by = on(rng) * H / W;
    if (t % 4 == 1) bx = -bx - 2 * kSubPixel;
    if (t % 4 == 2) by = -by - 2 * kSubPixel;
    if (t % 4 == 3) bx += (W + 4) * kSubPixel;
    for (int k = 0; k < 3; ++k) {
      verts.push_back({bx + (t % 4 ? 10 : 1) * nearby(rng), by + (t % 4 ? 10 : 1) * nearby(rng), 1.f, 0});
      idx.push_back(uint32_t(verts.size() - 1));
    }
  }
  // a sliver of three almost collinear vertices, and tiny ones between pixel centres
  verts.push_back({10 * kSubPixel, 10 * kSubPixel, 1, 0});
  verts.push_back({20 * kSubPixel, 10 * kSubPixel + 1, 1, 0});
  verts.push_back({30 * kSubPixel, 10 * kSubPixel + 2, 1, 0});
  verts.push_back({10 * kSubPixel + 10, 10 * kSubPixel + 10, 1, 0});
  verts.push_back({10 * kSubPixel + 40, 10 * kSubPixel + 12, 1, 0});
  verts.push_back({10 * kSubPixel + 20, 10 * kSubPixel + 60, 1, 0});
  const uint32_t v0 = uint32_t(verts.size()) - 6;
  for (uint32_t k : {0u, 1u, 2u, 3u, 4u, 5u, 3u, 5u, 4u}) idx.push_back(v0 + k);
  const size_t nTris = idx.size() / 3;
  struct Out {
    std::vector<uint32_t> tri, kind, rx, ry;
    TriFilterJob job;
  };
  auto run = [&](bool simd, bool cull, int32_t sMin, int32_t sMax, size_t b, size_t e) {
    Out o;
    for (auto* v : {&o.tri, &o.kind, &o.rx, &o.ry}) v->assign(nTris + kMaxFilterLanes, 0);
    TriFilterJob& j = o.job;
    j.indices = idx.data();
    j.verts = verts.data();
    j.begin = b; j.end = e;
    // cull every triangle but every seventh (per-triangle flags, as render.cull_backfaces
    // "auto" gives them)
    static std::vector<uint8_t> flags;
    flags.assign(nTris + kMaxFilterLanes, 0);
    for (size_t t = 0; t < nTris; ++t) flags[t] = t % 7 != 0;
    j.cull = cull ? flags.data() : nullptr;
    j.width = W; j.height = H;
    j.sMinX = sMin; j.sMaxX = sMax; j.sMinY = sMin; j.sMaxY = sMax;
    j.tri = o.tri.data(); j.kind = o.kind.data(); j.rectX = o.rx.data(); j.rectY = o.ry.data();
    if (simd) filterTriangles(j);
    else filterTrianglesScalar(j);
    for (auto* v : {&o.tri, &o.kind, &o.rx, &o.ry}) v->resize(j.count);
    return o;
  };
  for (const bool cull : {true, false})
    for (const auto& [sMin, sMax] : std::vector<std::pair<int32_t, int32_t>>{{0, 0}, {-96, 96}})
      for (const auto& [b, e] : std::vector<std::pair<size_t, size_t>>{{0, nTris}, {3, nTris - 5}}) {
        const Out r = run(false, cull, sMin, sMax, b, e);
        const TriFilterJob& rj = r.job;
        // every outcome occurs
        EXPECT_GT(rj.count, 100u);
        EXPECT_GT(rj.degenerate, 10u);
        EXPECT_GT(rj.frustum, 10u);
        EXPECT_GT(rj.missed, 10u);
        if (cull) EXPECT_GT(rj.backface, 100u); else EXPECT_EQ(rj.backface, 0u);
        size_t clip = 0;
        for (uint32_t k : r.kind) clip += k == kClip;
        EXPECT_GT(clip, 10u);
        EXPECT_EQ(rj.count + rj.degenerate + rj.frustum + rj.missed + rj.backface, e - b);
        for (const std::string& t : simdTargets()) {
          ASSERT_TRUE(forceSimdTarget(t));
          const Out s = run(true, cull, sMin, sMax, b, e);
          EXPECT_EQ(s.tri, r.tri) << t;
          EXPECT_EQ(s.kind, r.kind) << t;
          EXPECT_EQ(s.rx, r.rx) << t;
          EXPECT_EQ(s.ry, r.ry) << t;
          EXPECT_EQ(s.job.degenerate, rj.degenerate) << t;
          EXPECT_EQ(s.job.backface, rj.backface) << t;
          EXPECT_EQ(s.job.frustum, rj.frustum) << t;
          EXPECT_EQ(s.job.missed, rj.missed) << t;
        }
        forceSimdTarget("");
      }
}

}  // namespace
}  // namespace tegel

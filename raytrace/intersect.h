// Ray/primitive intersection shared by the packet and single-ray traversals, written once
// so that every path computes bit-identical distances (required for images that do not
// depend on tile size or packet composition).
//
//  - Triangles: the watertight test of Woop, Benthin and Wald 2013 ("Watertight Ray/Triangle
//    Intersection", JCGT 2(1)): the ray is translated to the origin, sheared so that it runs
//    along +kz, and the 2D edge functions U, V, W of the sheared vertices decide the hit; when
//    one of them is exactly 0 it is recomputed in double, so rays through shared edges and
//    vertices always hit one of the neighbouring triangles. kz is the axis of the largest
//    direction component; kx, ky follow cyclically. The winding swap of the paper (for
//    d[kz] < 0) is left out: it negates U, V, W and det together, which changes neither the
//    hit decision nor t (we do not cull back faces).
//  - Spheres: double precision, with the discriminant computed from the distance of the
//    centre to the ray line (Haines, Guenther and Akenine-Moeller 2019, "Precision
//    Improvements for Ray/Sphere Intersection", Ray Tracing Gems ch. 7).
//  - Box slabs use 1/d with zero components replaced by +-1e-30 (no 0 * inf NaNs) and widen
//    the far distance by 1 + 2 gamma(3) (Ize 2013, "Robust BVH Ray Traversal", JCGT 2(2)).
// All arithmetic is plain IEEE float without fused multiply-add (the project compiles with
// -std=c++20, where GCC does not contract), in the same operation order as the SIMD kernels.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

namespace tegel {

constexpr float kRayInf = std::numeric_limits<float>::infinity();
constexpr uint32_t kNoHit = 0xffffffffu;
// 1 + 2 gamma(3), gamma(n) = n u / (1 - n u), u = 2^-24 (Ize 2013, section 3.3).
constexpr float kSlabWiden = 1.0f + 2.0f * (3.0f * 0x1p-24f) / (1.0f - 3.0f * 0x1p-24f);
// Absolute slack added to every cull bound (tbest * kSlabWiden + slack): a triangle's
// computed t may lie below its exact value by about u |v - o| / |d|, with v its vertices, not
// by a multiple of t (a ray running along a large triangle close to its origin), so a box
// entered just beyond tbest * kSlabWiden may still hold a triangle whose computed t is
// smaller than the best one's, or equal with a lower id. Hard case H2 found 4 of 35,248
// in-plane rays in Sponza picking a neighbour whose computed t was 8-100 ulps low (t =
// 0.0037, |o| ~ 16). Slack: 4u times the largest distance from the origin to the scene
// bounds over the largest direction component, over 100x the errors seen there.
constexpr float kCullSlackScale = 4.0f * 0x1p-24f * 1.0001f;
inline float cullSlack(const float o[3], const float d[3], const float lo[3], const float hi[3]) {
  float r = 0.0f, dm = 0.0f;
  for (int a = 0; a < 3; ++a) {
    r = std::max(r, std::max(std::fabs(lo[a] - o[a]), std::fabs(hi[a] - o[a])));
    dm = std::max(dm, std::fabs(d[a]));
  }
  const float s = kCullSlackScale * r / dm;
  return s < kRayInf ? s : 0.0f;  // no finite bound (empty bounds, zero direction): none
}
// Direction components below this are replaced by +-kMinDir in the slab reciprocal.
constexpr float kMinDir = 1e-30f;

// A ray in BVH space. Hits are accepted for t in (0, tmax).
struct Ray1 {
  float o[3], d[3];
  float tmax = kRayInf;
};

struct Hit1 {
  float t = kRayInf;
  uint32_t prim = kNoHit;
};

// Axis of the largest |d| component (ties: the lowest axis).
inline int dominantAxis(const float* d) {
  const float ax = std::fabs(d[0]), ay = std::fabs(d[1]), az = std::fabs(d[2]);
  if (ax >= ay && ax >= az) return 0;
  return ay >= az ? 1 : 2;
}

inline float slabInv(float d) {
  if (std::fabs(d) < kMinDir) d = std::copysign(kMinDir, d);
  return 1.0f / d;
}

// Per-ray shear constants of the watertight test.
struct Shear {
  int kx, ky, kz;
  float sx, sy, sz;
};

inline Shear makeShear(const float* d) {
  Shear s;
  s.kz = dominantAxis(d);
  s.kx = s.kz == 2 ? 0 : s.kz + 1;
  s.ky = s.kx == 2 ? 0 : s.kx + 1;
  s.sx = d[s.kx] / d[s.kz];
  s.sy = d[s.ky] / d[s.kz];
  s.sz = 1.0f / d[s.kz];
  return s;
}

// The exact-zero fallback of the watertight test: edge functions recomputed in double.
inline void edgeFunctionsDouble(float ax, float ay, float bx, float by, float cx, float cy,
                                float& u, float& v, float& w) {
  u = float(double(cx) * double(by) - double(cy) * double(bx));
  v = float(double(ax) * double(cy) - double(ay) * double(cx));
  w = float(double(bx) * double(ay) - double(by) * double(ax));
}

// Watertight ray/triangle test. Returns t (> 0) on a hit, or +inf; u, v, w, det are the
// unnormalised barycentric weights of v0, v1, v2 (hit = (u v0 + v w1 + w v2) / det).
inline float intersectTriangle(const float* o, const Shear& s, const float* v0, const float* v1,
                               const float* v2, float* uvwd = nullptr) {
  // vertices relative to the ray origin
  const float az0 = v0[s.kz] - o[s.kz], bz0 = v1[s.kz] - o[s.kz], cz0 = v2[s.kz] - o[s.kz];
  // shear into the ray's frame
  const float ax = (v0[s.kx] - o[s.kx]) - s.sx * az0;
  const float ay = (v0[s.ky] - o[s.ky]) - s.sy * az0;
  const float bx = (v1[s.kx] - o[s.kx]) - s.sx * bz0;
  const float by = (v1[s.ky] - o[s.ky]) - s.sy * bz0;
  const float cx = (v2[s.kx] - o[s.kx]) - s.sx * cz0;
  const float cy = (v2[s.ky] - o[s.ky]) - s.sy * cz0;
  // edge functions
  float u = cx * by - cy * bx;
  float v = ax * cy - ay * cx;
  float w = bx * ay - by * ax;
  if (u == 0.0f || v == 0.0f || w == 0.0f) edgeFunctionsDouble(ax, ay, bx, by, cx, cy, u, v, w);
  if ((u < 0.0f || v < 0.0f || w < 0.0f) && (u > 0.0f || v > 0.0f || w > 0.0f)) return kRayInf;
  const float det = u + v + w;
  if (det == 0.0f) return kRayInf;
  // scaled hit distance
  const float tt = u * (s.sz * az0) + v * (s.sz * bz0) + w * (s.sz * cz0);
  const float t = tt / det;
  if (!(t > 0.0f)) return kRayInf;
  if (uvwd) {
    uvwd[0] = u; uvwd[1] = v; uvwd[2] = w; uvwd[3] = det;
  }
  return t;
}

// Smallest double that rounds to +inf as a float (0x1.ffffffp127): sphere roots at or
// beyond it are misses.
constexpr double kSphereRootLimit = 0x1.ffffffp127;

// Ray/sphere test in double; returns the nearest t > 0 (as float, > 0) or +inf.
inline float intersectSphere(const float* o, const float* d, const float* c, float r) {
  const double fx = double(o[0]) - c[0], fy = double(o[1]) - c[1], fz = double(o[2]) - c[2];
  const double dx = d[0], dy = d[1], dz = d[2];
  const double a = dx * dx + dy * dy + dz * dz;
  const double b = -(fx * dx + fy * dy + fz * dz);  // = -b/2 of the textbook form
  // squared distance of the centre from the ray line, robustly: |f + (b/a) d|^2
  const double k = b / a;
  const double lx = fx + k * dx, ly = fy + k * dy, lz = fz + k * dz;
  const double rr = double(r) * double(r);
  const double disc = rr - (lx * lx + ly * ly + lz * lz);
  if (disc < 0) return kRayInf;
  const double cc = fx * fx + fy * fy + fz * fz - rr;
  const double q = b + std::copysign(std::sqrt(a * disc), b);
  double t0 = q != 0 ? cc / q : 0.0, t1 = q / a;
  if (t0 > t1) std::swap(t0, t1);
  // float(t) must stay > 0 so that every path applies the same t > 0 test; a root beyond
  // float range (it would round to +-inf, and the conversion is undefined there) or NaN
  // counts as no root, as the SIMD packet test does
  const auto narrow = [](double t) { return std::abs(t) < kSphereRootLimit ? float(t) : -1.0f; };
  const float f0 = narrow(t0), f1 = narrow(t1);
  if (f0 > 0.0f) return f0;
  if (f1 > 0.0f) return f1;
  return kRayInf;
}

}  // namespace tegel

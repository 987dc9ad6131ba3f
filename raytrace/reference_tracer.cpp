// Scalar double-precision intersection and optics of the reference renderer (see the header
// for the papers each routine follows).
#include "raytrace/reference_tracer.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

namespace tegel::ref {

namespace {

// gamma(n) = n*eps / (1 - n*eps), eps = 2^-53 (unit roundoff of double); Ize 2013 widens the
// far slab distance by 1 + 2*gamma(3) so that rounding in the slab test never drops a box
// that the ray touches.
constexpr double kEps = std::numeric_limits<double>::epsilon() * 0.5;
constexpr double kGamma3 = 3 * kEps / (1 - 3 * kEps);
constexpr double kFarWiden = 1 + 2 * kGamma3;

double axis(const Vec3& v, int k) { return k == 0 ? v.x : (k == 1 ? v.y : v.z); }

}  // namespace

RefRay RefRay::make(const Vec3& origin, const Vec3& unitDir) {
  RefRay r;
  r.o = origin;
  r.d = unitDir;
  r.invD = Vec3(1.0 / unitDir.x, 1.0 / unitDir.y, 1.0 / unitDir.z);  // +-inf for zero components
  // watertight test: kz = dominant axis; swap kx/ky to keep the winding when d[kz] < 0
  const Vec3 a = glm::abs(unitDir);
  r.kz = (a.x >= a.y && a.x >= a.z) ? 0 : (a.y >= a.z ? 1 : 2);
  r.kx = (r.kz + 1) % 3;
  r.ky = (r.kx + 1) % 3;
  if (axis(unitDir, r.kz) < 0) std::swap(r.kx, r.ky);
  r.sx = axis(unitDir, r.kx) / axis(unitDir, r.kz);
  r.sy = axis(unitDir, r.ky) / axis(unitDir, r.kz);
  r.sz = 1.0 / axis(unitDir, r.kz);
  return r;
}

bool intersectTriangle(const RefRay& r, const Vec3& v0, const Vec3& v1, const Vec3& v2,
                       double tMax, TriangleHit& hit) {
  // vertices relative to the ray origin
  const Vec3 A = v0 - r.o, B = v1 - r.o, C = v2 - r.o;
  // shear and scale into ray space (the ray becomes the +z axis)
  const double Az0 = axis(A, r.kz), Bz0 = axis(B, r.kz), Cz0 = axis(C, r.kz);
  const double Ax = axis(A, r.kx) - r.sx * Az0, Ay = axis(A, r.ky) - r.sy * Az0;
  const double Bx = axis(B, r.kx) - r.sx * Bz0, By = axis(B, r.ky) - r.sy * Bz0;
  const double Cx = axis(C, r.kx) - r.sx * Cz0, Cy = axis(C, r.ky) - r.sy * Cz0;
  // 2D edge functions (U weights v0, V weights v1, W weights v2)
  double U = Cx * By - Cy * Bx;
  double V = Ax * Cy - Ay * Cx;
  double W = Bx * Ay - By * Ax;
  // exactly zero: recompute one precision step up (Woop et al. section 3, fallback)
  if (U == 0.0 || V == 0.0 || W == 0.0) {
    using LD = long double;
    U = double(LD(Cx) * LD(By) - LD(Cy) * LD(Bx));
    V = double(LD(Ax) * LD(Cy) - LD(Ay) * LD(Cx));
    W = double(LD(Bx) * LD(Ay) - LD(By) * LD(Ax));
  }
  // edge tests: all of one sign (zero belongs to both, so shared edges never leak)
  if ((U < 0 || V < 0 || W < 0) && (U > 0 || V > 0 || W > 0)) return false;
  const double det = U + V + W;
  if (det == 0.0 || !std::isfinite(det)) return false;  // degenerate or parallel
  // scaled hit distance, compared against [0, tMax] without dividing
  const double Az = r.sz * Az0, Bz = r.sz * Bz0, Cz = r.sz * Cz0;
  const double T = U * Az + V * Bz + W * Cz;
  if (det > 0 ? (T <= 0 || T > tMax * det) : (T >= 0 || T < tMax * det)) return false;
  const double inv = 1.0 / det;
  hit.t = T * inv;
  hit.b0 = U * inv;
  hit.b1 = V * inv;
  hit.b2 = W * inv;
  return hit.t > 0 && hit.t <= tMax;
}

bool intersectSphere(const RefRay& r, const Vec3& center, double radius, double tMax, double& t) {
  // |f + t d|^2 = R^2 with |d| = 1:  t^2 - 2 b t + c = 0,  b = -f.d,  c = f.f - R^2
  const Vec3 f = r.o - center;
  const double b = -glm::dot(f, r.d);
  // discriminant b^2 - c = R^2 - |f + b d|^2 (the perpendicular distance; no cancellation)
  const Vec3 perp = f + b * r.d;
  const double disc = radius * radius - glm::dot(perp, perp);
  if (!(disc >= 0)) return false;  // also rejects NaN
  const double c = glm::dot(f, f) - radius * radius;
  // q has the magnitude of the larger root; the smaller one is c / q (Vieta)
  const double q = b + std::copysign(std::sqrt(disc), b);
  double t0 = q != 0 ? c / q : 0.0, t1 = q;
  if (t0 > t1) std::swap(t0, t1);
  if (t0 > 0 && t0 <= tMax) {
    t = t0;
    return true;
  }
  if (t1 > 0 && t1 <= tMax) {
    t = t1;
    return true;
  }
  return false;
}

bool intersectBox(const RefRay& r, const Vec3& lo, const Vec3& hi, double tMax) {
  double tNear = 0, tFar = tMax;
  for (int k = 0; k < 3; ++k) {
    const double inv = axis(r.invD, k), o = axis(r.o, k);
    double t0 = (axis(lo, k) - o) * inv;
    double t1 = (axis(hi, k) - o) * inv;
    if (t0 > t1) std::swap(t0, t1);
    t1 *= kFarWiden;
    // NaN (0 * inf: origin on the slab plane, direction parallel) fails both compares and
    // leaves the interval unchanged, i.e. it counts as inside the slab (conservative)
    tNear = t0 > tNear ? t0 : tNear;
    tFar = t1 < tFar ? t1 : tFar;
    if (tNear > tFar) return false;
  }
  return true;
}

double fresnelDielectric(double cosI, double eta) {
  cosI = std::clamp(cosI, 0.0, 1.0);
  const double sin2T = eta * eta * (1.0 - cosI * cosI);
  if (sin2T >= 1.0) return 1.0;  // total internal reflection
  const double cosT = std::sqrt(1.0 - sin2T);
  // Fresnel equations divided by n_t (eta = n_i / n_t)
  const double rs = (eta * cosI - cosT) / (eta * cosI + cosT);
  const double rp = (eta * cosT - cosI) / (eta * cosT + cosI);
  return 0.5 * (rs * rs + rp * rp);
}

Vec3 reflectDir(const Vec3& d, const Vec3& n) { return d - 2.0 * glm::dot(d, n) * n; }

Refraction refract(const Vec3& d, const Vec3& n, double eta) {
  Refraction out;
  const double cosI = std::clamp(-glm::dot(d, n), 0.0, 1.0);
  const double sin2T = eta * eta * (1.0 - cosI * cosI);
  if (sin2T >= 1.0) {  // k = 1 - eta^2 (1 - cos^2) <= 0: no transmitted ray
    out.tir = true;
    out.fresnel = 1.0;
    return out;
  }
  const double cosT = std::sqrt(1.0 - sin2T);
  out.dir = glm::normalize(eta * d + (eta * cosI - cosT) * n);
  out.fresnel = fresnelDielectric(cosI, eta);
  return out;
}

}  // namespace tegel::ref

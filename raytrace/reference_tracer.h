// Geometric and optical building blocks of the reference renderer, all scalar and double
// precision, kept free of backend state so tests can check them one by one:
//  - RefRay: origin, unit direction, reciprocal direction and the shear constants of the
//    watertight ray/triangle test;
//  - intersectTriangle: Woop, Benthin & Wald, "Watertight Ray/Triangle Intersection",
//    JCGT 2(1) 2013 (jcgt.org/published/0002/01/05), in double with a long-double retry when
//    an edge function is exactly zero (the paper's fallback, one precision step up);
//  - intersectSphere: the robust quadratic of Haines et al., "Precision Improvements for
//    Ray/Sphere Intersection", Ray Tracing Gems ch. 7 (2019): discriminant from the
//    perpendicular distance, the smaller root from the product of the roots;
//  - intersectBox: slab test with Ize's far-distance widening, "Robust BVH Ray Traversal",
//    JCGT 2(2) 2013 (1 + 2*gamma(3) for double), NaN-safe for zero direction components;
//  - Snell refraction and the exact unpolarised dielectric Fresnel reflectance (average of
//    the s- and p-polarised Fresnel equations), F = 1 under total internal reflection.
// Conventions: hits are accepted for t in (0, tMax]; barycentrics (b0, b1, b2) weight
// (v0, v1, v2); the geometric normal of a triangle is cross(v1 - v0, v2 - v0) (counter-
// clockwise = front).
#pragma once

#include "core/types.h"

namespace tegel::ref {

struct RefRay {
  Vec3 o{0, 0, 0}, d{0, 0, 1};  // d has unit length
  Vec3 invD{0, 0, 0};
  int kx = 0, ky = 1, kz = 2;    // watertight test: kz = dominant axis of d
  double sx = 0, sy = 0, sz = 1; // shear constants
  static RefRay make(const Vec3& origin, const Vec3& unitDir);
};

struct TriangleHit {
  double t = 0, b0 = 0, b1 = 0, b2 = 0;
};

// Closest-hit tests; return true and fill the hit when a hit with t in (0, tMax] exists.
bool intersectTriangle(const RefRay& r, const Vec3& v0, const Vec3& v1, const Vec3& v2,
                       double tMax, TriangleHit& hit);
// Smallest root in (0, tMax] (a ray starting inside the sphere finds the far side).
bool intersectSphere(const RefRay& r, const Vec3& center, double radius, double tMax, double& t);
// True when the ray overlaps the box [lo, hi] somewhere in [0, tMax].
bool intersectBox(const RefRay& r, const Vec3& lo, const Vec3& hi, double tMax);

// Exact unpolarised Fresnel reflectance of a dielectric interface. cosI = cosine between the
// reversed incident direction and the normal on the incident side (clamped to [0, 1]);
// eta = n_incident / n_transmitted. Returns 1 under total internal reflection.
double fresnelDielectric(double cosI, double eta);

// Mirror direction of d about the unit normal n (either orientation).
Vec3 reflectDir(const Vec3& d, const Vec3& n);

struct Refraction {
  bool tir = false;  // total internal reflection: no transmitted ray, F = 1
  Vec3 dir{0, 0, 0}; // unit transmitted direction (when !tir)
  double fresnel = 1;
};
// Snell's law for unit d hitting a surface whose unit normal n faces the incident side
// (dot(d, n) <= 0), with eta = n_incident / n_transmitted.
Refraction refract(const Vec3& d, const Vec3& n, double eta);

}  // namespace tegel::ref

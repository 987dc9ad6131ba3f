// Secondary-ray origins of the ray backend (float, BVH space).
//
//  - offsetRayOrigin: after Waechter and Binder, "A Fast and Robust Method for Avoiding
//    Self-Intersection", Ray Tracing Gems ch. 6 (2019). The hit point is moved along the
//    geometric normal (oriented to the side the new ray leaves by), per axis by the larger
//    of kIntScale units in the last place of the coordinate (the paper's integer offset) and
//    kFloatScale * s, where s is the hit primitive's own magnitude in BVH space (the largest
//    |coordinate| of a triangle's vertices, |centre| + radius of a sphere). Both terms follow
//    the error of this hit alone: a point interpolated from a triangle's vertices, and the
//    distance a watertight test computes from them, are off by a few units of
//    2^-24 * s, so kFloatScale = 2^-16 = 256 * 2^-24 clears them with a wide margin. Nothing
//    depends on the size of the rest of the scene: a sphere beside a 1e7-unit floor gets the
//    offsets it would get alone (hard case H18). Huge triangles near the BVH-space origin
//    (where s would dwarf the hit's distance) are split before the BVH is built
//    (ray_backend.cpp, splitLargeTriangles), so s stays within a small factor of the
//    distance from the origin, and the offset below a pixel.
//  - shadingPosition: Hanika, "Hacking the Shadow Terminator", Ray Tracing Gems II ch. 4
//    (2021): the start of shadow rays on a smooth-shaded triangle, lifted onto the surface
//    the vertex normals imply (for each vertex where the point lies below its tangent
//    plane, the projection onto that plane, mixed with the barycentrics; normals turned to
//    the side the ray came from). A no-op where
//    the vertex normals equal the face normal. Same definition as the reference backend.
#pragma once

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>

namespace tegel {

// 256 ULPs clear the few-ULP error of a point computed near its own magnitude; 2^-16 * s
// (256 units of 2^-24 s) the error of one computed from vertices of magnitude s.
constexpr float kOffsetIntScale = 256.0f;
constexpr float kOffsetFloatScale = 1.0f / 65536.0f;

// p moved along unit n (pointing to the side the ray leaves by); s the primitive's magnitude.
inline void offsetRayOrigin(const float* p, const float* n, float s, float* out) {
  const float step = kOffsetFloatScale * s;
  for (int a = 0; a < 3; ++a) {
    const int32_t of = int32_t(kOffsetIntScale * n[a]);
    // in uint32_t: -0.0f is INT32_MIN, and int32_t arithmetic would overflow (UB, found by
    // UBSan); the wrapped result is a NaN, which the comparisons below never pick
    const uint32_t bits = std::bit_cast<uint32_t>(p[a]);
    const float pi = std::bit_cast<float>(bits + uint32_t(p[a] < 0.0f ? -of : of));
    const float pf = p[a] + step * n[a];
    out[a] = n[a] >= 0.0f ? (pi > pf ? pi : pf) : (pi < pf ? pi : pf);  // the farther (ties: pf)
  }
}

// Hanika's shading position of point p = b0 v0 + b1 v1 + b2 v2 with unit vertex normals n_k,
// hit by a ray of direction d on the triangle with face normal ng. Each vertex normal is
// first turned to the side the ray came from (the side of -d), as the shading normal is:
// seen from behind (the inside of a closed smooth mesh) the lift goes inward, where from
// the front it goes outward; lifting along the outward normals would move an inner point
// through the surface, out of the shadow the surface casts on itself.
inline void shadingPosition(const float* p, const float* const v[3], const float* const n[3],
                            const float b[3], const float* ng, const float* d, float* out) {
  const float side = d[0] * ng[0] + d[1] * ng[1] + d[2] * ng[2] < 0.0f ? 1.0f : -1.0f;
  float q[3] = {p[0], p[1], p[2]};
  for (int k = 0; k < 3; ++k) {
    const float sk = (n[k][0] * ng[0] + n[k][1] * ng[1] + n[k][2] * ng[2]) * side >= 0.0f ? 1.0f : -1.0f;
    const float nk[3] = {sk * n[k][0], sk * n[k][1], sk * n[k][2]};
    const float below = std::min(0.0f, (p[0] - v[k][0]) * nk[0] + (p[1] - v[k][1]) * nk[1] +
                                           (p[2] - v[k][2]) * nk[2]);
    for (int a = 0; a < 3; ++a) q[a] -= b[k] * below * nk[a];
  }
  for (int a = 0; a < 3; ++a) out[a] = q[a];
}

}  // namespace tegel

// Secondary-ray origins of the ray backend (float, BVH space).
//
//  - offsetRayOrigin: Waechter and Binder, "A Fast and Robust Method for Avoiding
//    Self-Intersection", Ray Tracing Gems ch. 6 (2019). The hit point is moved along the
//    geometric normal (oriented to the side the new ray leaves by) by kIntScale units in the
//    last place of each coordinate, so the offset grows with the point's magnitude and
//    clears the float error of the hit point at any distance from the origin; within
//    kOriginFrac * scale of the origin, where ULPs get arbitrarily small, by a fixed
//    kFloatScale * scale instead. The paper's constants (1/32, 1/65536, 256) assume scenes
//    of size ~1; here they are multiplied by `scale`, a power of two at least as large as
//    the scene's extent (exact in float), which makes the method scale-invariant: a scene
//    of size 1e-3 gets the same relative offsets as one of size 1.
//  - shadingPosition: Hanika, "Hacking the Shadow Terminator", Ray Tracing Gems II ch. 4
//    (2021): the start of shadow rays on a smooth-shaded triangle, lifted onto the surface
//    the vertex normals imply (for each vertex where the point lies below its tangent
//    plane, the projection onto that plane, mixed with the barycentrics). A no-op where
//    the vertex normals equal the face normal. Same definition as the reference backend.
#pragma once

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>

namespace tegel {

// 256 ULPs clear the few-ULP error of a barycentric hit point with a wide margin and stay
// below any visible gap (2^-15 relative); 1/32 and 1/65536 are the paper's values.
constexpr float kOffsetIntScale = 256.0f;
constexpr float kOffsetOriginFrac = 1.0f / 32.0f;
constexpr float kOffsetFloatScale = 1.0f / 65536.0f;

// p moved along unit n (pointing to the side the ray leaves by).
inline void offsetRayOrigin(const float* p, const float* n, float scale, float* out) {
  for (int a = 0; a < 3; ++a) {
    const int32_t of = int32_t(kOffsetIntScale * n[a]);
    const int32_t bits = std::bit_cast<int32_t>(p[a]);
    const float pi = std::bit_cast<float>(bits + (p[a] < 0.0f ? -of : of));
    out[a] = std::fabs(p[a]) < kOffsetOriginFrac * scale ? p[a] + kOffsetFloatScale * scale * n[a] : pi;
  }
}

// Hanika's shading position of point p = b0 v0 + b1 v1 + b2 v2 with unit vertex normals n_k.
inline void shadingPosition(const float* p, const float* const v[3], const float* const n[3],
                            const float b[3], float* out) {
  float q[3] = {p[0], p[1], p[2]};
  for (int k = 0; k < 3; ++k) {
    const float below = std::min(0.0f, (p[0] - v[k][0]) * n[k][0] + (p[1] - v[k][1]) * n[k][1] +
                                           (p[2] - v[k][2]) * n[k][2]);
    for (int a = 0; a < 3; ++a) q[a] -= b[k] * below * n[k][a];
  }
  for (int a = 0; a < 3; ++a) out[a] = q[a];
}

}  // namespace tegel

// SIMD pieces shared by the traversal kernels (traverse_simd.cpp) and the ray backend's
// per-hit kernels (ray_surface_simd.cpp). Per-target header: include it after
// hwy/highway.h inside a foreach_target translation unit, as Highway's own -inl.h headers
// are included.
#if defined(TEGEL_RAY_SIMD_INL_H_) == defined(HWY_TARGET_TOGGLE)
#ifdef TEGEL_RAY_SIMD_INL_H_
#undef TEGEL_RAY_SIMD_INL_H_
#else
#define TEGEL_RAY_SIMD_INL_H_
#endif

#ifndef TEGEL_CORE_HWY_POLICY_H_
#error "include core/hwy_policy.h first in the translation unit (the Highway target policy)"
#endif

#include <hwy/highway.h>

#include "raytrace/intersect.h"

#include <cstddef>
#include <cstdint>

HWY_BEFORE_NAMESPACE();
namespace tegel {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

// Edge functions of a sheared triangle (Woop, Benthin and Wald 2013) in W lanes; lanes of
// `active` where one of them comes out exactly 0 are recomputed in double, lane by lane, as
// intersectTriangle does, so every width gives the scalar test's values.
template <class D, class V, class M>
HWY_INLINE void edgeFunctions(D d, V ax, V ay, V bx, V by, V cx, V cy, M active, V& u, V& v, V& w) {
  constexpr size_t N = hn::MaxLanes(d);
  const auto zero = hn::Zero(d);
  u = hn::Sub(hn::Mul(cx, by), hn::Mul(cy, bx));
  v = hn::Sub(hn::Mul(ax, cy), hn::Mul(ay, cx));
  w = hn::Sub(hn::Mul(bx, ay), hn::Mul(by, ax));
  const auto anyZero = hn::And(active, hn::Or(hn::Or(u == zero, v == zero), w == zero));
  if (HWY_UNLIKELY(!hn::AllFalse(d, anyZero))) {
    alignas(64) float a[6][N], uvw[3][N];
    hn::Store(ax, d, a[0]); hn::Store(ay, d, a[1]); hn::Store(bx, d, a[2]);
    hn::Store(by, d, a[3]); hn::Store(cx, d, a[4]); hn::Store(cy, d, a[5]);
    hn::Store(u, d, uvw[0]); hn::Store(v, d, uvw[1]); hn::Store(w, d, uvw[2]);
    for (size_t l = 0; l < N; ++l)
      if (uvw[0][l] == 0.0f || uvw[1][l] == 0.0f || uvw[2][l] == 0.0f)
        edgeFunctionsDouble(a[0][l], a[1][l], a[2][l], a[3][l], a[4][l], a[5][l], uvw[0][l], uvw[1][l], uvw[2][l]);
    u = hn::Load(d, uvw[0]);
    v = hn::Load(d, uvw[1]);
    w = hn::Load(d, uvw[2]);
  }
}

// A mask as bits, lane k in bit k (at most 32 lanes).
template <class D, class M>
HWY_INLINE uint32_t laneBits(D d, M m) {
  alignas(8) uint8_t bits[8] = {0};
  hn::StoreMaskBits(d, m, bits);
  uint32_t b = 0;
  for (size_t k = 0; k < (hn::MaxLanes(d) + 7) / 8; ++k) b |= uint32_t(bits[k]) << (8 * k);
  return hn::MaxLanes(d) >= 32 ? b : b & ((1u << hn::MaxLanes(d)) - 1u);
}

}  // namespace HWY_NAMESPACE
}  // namespace tegel
HWY_AFTER_NAMESPACE();

#endif  // TEGEL_RAY_SIMD_INL_H_

// Triangle hit surfaces in SIMD (see ray_surface.h), compiled per target by Highway's
// foreach_target and dispatched at run time, as the traversal kernels are. Compiled without
// fused multiply-add contraction (raytrace/CMakeLists.txt): every lane performs the scalar
// triangleSurface()'s float operations in its order, so the results are the same bits.
#include "core/hwy_policy.h"

#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "raytrace/ray_surface_simd.cpp"
#include <hwy/foreach_target.h>  // IWYU pragma: keep
#include <hwy/highway.h>

#include "raytrace/ray_offset.h"
#include "raytrace/ray_simd-inl.h"
#include "raytrace/ray_surface.h"

#include <algorithm>
#include <cassert>
#include <cmath>

HWY_BEFORE_NAMESPACE();
namespace tegel {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

void TriangleSurfacesImpl(const SurfaceGeometry& g, SurfaceBatch& sb) {
  const hn::ScalableTag<float> df;
  const hn::RebindToSigned<decltype(df)> di;
  const size_t N = hn::Lanes(df);
  const auto zero = hn::Zero(df), one = hn::Set(df, 1.0f), three = hn::Set(df, 3.0f);
  const auto three32 = hn::Set(di, 3);
  const int32_t* tris = reinterpret_cast<const int32_t*>(g.tris);
  const int32_t* mats = reinterpret_cast<const int32_t*>(g.triMaterial);
  for (size_t i = 0; i < sb.count; i += N) {
    const auto prim = hn::BitCast(di, hn::LoadU(hn::RebindToUnsigned<decltype(df)>(), sb.prim.data() + i));
    const auto t3 = hn::Mul(prim, three32);
    hn::Vec<decltype(di)> vi[3];
    for (int k = 0; k < 3; ++k) vi[k] = hn::Mul(hn::GatherIndex(di, tris + k, t3), three32);
    hn::Vec<decltype(df)> v[3][3], o[3], d[3];  // v[vertex][axis]
    for (int k = 0; k < 3; ++k)
      for (int a = 0; a < 3; ++a) v[k][a] = hn::GatherIndex(df, g.pos + a, vi[k]);
    for (int a = 0; a < 3; ++a) {
      o[a] = hn::LoadU(df, sb.o[a].data() + i);
      d[a] = hn::LoadU(df, sb.d[a].data() + i);
    }
    // makeShear(): kz the largest |d| (ties: the lower axis), kx and ky cyclic after it
    const auto ax = hn::Abs(d[0]), ay = hn::Abs(d[1]), az = hn::Abs(d[2]);
    const auto isX = hn::And(hn::Ge(ax, ay), hn::Ge(ax, az));
    const auto isY = hn::AndNot(isX, hn::Ge(ay, az));
    // component kz, kx, ky of a vector per lane: (kz, kx, ky) = (0,1,2), (1,2,0) or (2,0,1)
    const auto pickZ = [&](const hn::Vec<decltype(df)>* c) {
      return hn::IfThenElse(isX, c[0], hn::IfThenElse(isY, c[1], c[2]));
    };
    const auto pickX = [&](const hn::Vec<decltype(df)>* c) {
      return hn::IfThenElse(isX, c[1], hn::IfThenElse(isY, c[2], c[0]));
    };
    const auto pickY = [&](const hn::Vec<decltype(df)>* c) {
      return hn::IfThenElse(isX, c[2], hn::IfThenElse(isY, c[0], c[1]));
    };
    const auto dz = pickZ(d);
    const auto sx = hn::Div(pickX(d), dz), sy = hn::Div(pickY(d), dz), sz = hn::Div(one, dz);
    const auto oz = pickZ(o), ox = pickX(o), oy = pickY(o);
    // intersectTriangle()
    const auto az0 = hn::Sub(pickZ(v[0]), oz), bz0 = hn::Sub(pickZ(v[1]), oz), cz0 = hn::Sub(pickZ(v[2]), oz);
    const auto axs = hn::Sub(hn::Sub(pickX(v[0]), ox), hn::Mul(sx, az0));
    const auto ays = hn::Sub(hn::Sub(pickY(v[0]), oy), hn::Mul(sy, az0));
    const auto bxs = hn::Sub(hn::Sub(pickX(v[1]), ox), hn::Mul(sx, bz0));
    const auto bys = hn::Sub(hn::Sub(pickY(v[1]), oy), hn::Mul(sy, bz0));
    const auto cxs = hn::Sub(hn::Sub(pickX(v[2]), ox), hn::Mul(sx, cz0));
    const auto cys = hn::Sub(hn::Sub(pickY(v[2]), oy), hn::Mul(sy, cz0));
    hn::Vec<decltype(df)> u, w1, w2;
    edgeFunctions(df, axs, ays, bxs, bys, cxs, cys, hn::FirstN(df, N), u, w1, w2);
    const auto neg = hn::Or(hn::Or(hn::Lt(u, zero), hn::Lt(w1, zero)), hn::Lt(w2, zero));
    const auto pos = hn::Or(hn::Or(hn::Gt(u, zero), hn::Gt(w1, zero)), hn::Gt(w2, zero));
    const auto det = hn::Add(hn::Add(u, w1), w2);
    const auto tt = hn::Add(hn::Add(hn::Mul(u, hn::Mul(sz, az0)), hn::Mul(w1, hn::Mul(sz, bz0))),
                            hn::Mul(w2, hn::Mul(sz, cz0)));
    // lanes where the test misses (not expected for a traversal's hit) keep surfaceAt's
    // defaults: weights 1, 1, 1 over 3
    const auto hit = hn::And(hn::AndNot(hn::And(neg, pos), hn::Ne(det, zero)),
                             hn::Gt(hn::Div(tt, hn::IfThenElse(hn::Eq(det, zero), one, det)), zero));
    const auto uu = hn::IfThenElse(hit, u, one), vv = hn::IfThenElse(hit, w1, one),
               ww = hn::IfThenElse(hit, w2, one), dd = hn::IfThenElse(hit, det, three);
    const hn::Vec<decltype(df)> b[3] = {hn::Div(uu, dd), hn::Div(vv, dd), hn::Div(ww, dd)};
    hn::Vec<decltype(df)> ng[3], p[3];
    for (int a = 0; a < 3; ++a) {
      hn::StoreU(b[a], df, sb.b[a].data() + i);
      p[a] = hn::Add(hn::Add(hn::Mul(b[0], v[0][a]), hn::Mul(b[1], v[1][a])), hn::Mul(b[2], v[2][a]));
      hn::StoreU(p[a], df, sb.p[a].data() + i);
    }
    {
      hn::Vec<decltype(df)> e1[3], e2[3];
      for (int a = 0; a < 3; ++a) {
        e1[a] = hn::Sub(v[1][a], v[0][a]);
        e2[a] = hn::Sub(v[2][a], v[0][a]);
      }
      ng[0] = hn::Sub(hn::Mul(e1[1], e2[2]), hn::Mul(e1[2], e2[1]));
      ng[1] = hn::Sub(hn::Mul(e1[2], e2[0]), hn::Mul(e1[0], e2[2]));
      ng[2] = hn::Sub(hn::Mul(e1[0], e2[1]), hn::Mul(e1[1], e2[0]));
      const auto l = hn::Sqrt(hn::Add(hn::Add(hn::Mul(ng[0], ng[0]), hn::Mul(ng[1], ng[1])), hn::Mul(ng[2], ng[2])));
      const auto scale = hn::Gt(l, zero);
      const auto ls = hn::IfThenElse(scale, l, one);
      for (int a = 0; a < 3; ++a) {
        ng[a] = hn::IfThenElse(scale, hn::Div(ng[a], ls), ng[a]);
        hn::StoreU(ng[a], df, sb.ng[a].data() + i);
      }
    }
    hn::Vec<decltype(df)> n[3], vn[3][3];  // vn[vertex][axis]
    for (int k = 0; k < 3; ++k)
      for (int a = 0; a < 3; ++a) vn[k][a] = hn::GatherIndex(df, g.nrm + a, vi[k]);
    for (int a = 0; a < 3; ++a)
      n[a] = hn::Add(hn::Add(hn::Mul(b[0], vn[0][a]), hn::Mul(b[1], vn[1][a])), hn::Mul(b[2], vn[2][a]));
    {  // shadingPosition() with each vertex's normal, or the face normal where it has none
      hn::Vec<decltype(df)> q[3] = {p[0], p[1], p[2]};
      const auto negOne = hn::Set(df, -1.0f);
      const auto dng = hn::Add(hn::Add(hn::Mul(d[0], ng[0]), hn::Mul(d[1], ng[1])), hn::Mul(d[2], ng[2]));
      const auto side = hn::IfThenElse(hn::Lt(dng, zero), one, negOne);
      for (int k = 0; k < 3; ++k) {
        const auto has = hn::Gt(hn::Add(hn::Add(hn::Mul(vn[k][0], vn[k][0]), hn::Mul(vn[k][1], vn[k][1])),
                                        hn::Mul(vn[k][2], vn[k][2])),
                                hn::Set(df, 1e-20f));
        hn::Vec<decltype(df)> nk[3];
        for (int a = 0; a < 3; ++a) nk[a] = hn::IfThenElse(has, vn[k][a], ng[a]);
        const auto nng = hn::Add(hn::Add(hn::Mul(nk[0], ng[0]), hn::Mul(nk[1], ng[1])), hn::Mul(nk[2], ng[2]));
        const auto sk = hn::IfThenElse(hn::Ge(hn::Mul(nng, side), zero), one, negOne);
        for (int a = 0; a < 3; ++a) nk[a] = hn::Mul(sk, nk[a]);
        const auto dot = hn::Add(hn::Add(hn::Mul(hn::Sub(p[0], v[k][0]), nk[0]), hn::Mul(hn::Sub(p[1], v[k][1]), nk[1])),
                                 hn::Mul(hn::Sub(p[2], v[k][2]), nk[2]));
        const auto below = hn::IfThenElse(hn::Lt(dot, zero), dot, zero);  // std::min(0, dot)
        for (int a = 0; a < 3; ++a) q[a] = hn::Sub(q[a], hn::Mul(hn::Mul(b[k], below), nk[a]));
      }
      for (int a = 0; a < 3; ++a) hn::StoreU(q[a], df, sb.from[a].data() + i);
    }
    const auto len2 = hn::Add(hn::Add(hn::Mul(n[0], n[0]), hn::Mul(n[1], n[1])), hn::Mul(n[2], n[2]));
    const auto ok = hn::Gt(len2, hn::Set(df, 1e-20f));
    const auto l = hn::IfThenElse(ok, hn::Sqrt(len2), one);
    for (int a = 0; a < 3; ++a) hn::StoreU(hn::IfThenElse(ok, hn::Div(n[a], l), ng[a]), df, sb.ns[a].data() + i);
    hn::StoreU(hn::BitCast(hn::RebindToUnsigned<decltype(df)>(), hn::GatherIndex(di, mats, prim)),
               hn::RebindToUnsigned<decltype(df)>(), sb.material.data() + i);
  }
}

void ShadowRaysImpl(const ShadowLight& L, const float* scale, const float (*from)[16], const float (*ng)[16],
                    float (*o)[16], float (*d)[16], float* tmax, uint32_t& active) {
  const hn::ScalableTag<float> df;
  const hn::RebindToSigned<decltype(df)> di;
  const size_t N = hn::Lanes(df);
  const auto zero = hn::Zero(df), one = hn::Set(df, 1.0f);
  const auto floatScale = hn::Set(df, kOffsetFloatScale);
  const auto intScale = hn::Set(df, kOffsetIntScale);
  const auto dot3 = [](const hn::Vec<decltype(df)>* a, const hn::Vec<decltype(df)>* b) {
    return hn::Add(hn::Add(hn::Mul(a[0], b[0]), hn::Mul(a[1], b[1])), hn::Mul(a[2], b[2]));
  };
  uint32_t onSurface = 0;
  for (size_t c = 0; c < 16; c += N) {
    hn::Vec<decltype(df)> f[3], n[3], dir[3], org[3];
    const auto step = hn::Mul(floatScale, hn::LoadU(df, scale + c));
    for (int a = 0; a < 3; ++a) {
      f[a] = hn::LoadU(df, from[a] + c);
      n[a] = hn::LoadU(df, ng[a] + c);
    }
    if (L.point) {
      for (int a = 0; a < 3; ++a) dir[a] = hn::Sub(hn::Set(df, L.pos[a]), f[a]);
      const auto dd = dot3(dir, dir);
      onSurface |= laneBits(df, hn::Eq(dd, zero)) << c;
      const auto l = hn::Sqrt(dd);  // normalize3()
      const auto pos = hn::Gt(l, zero);
      const auto ls = hn::IfThenElse(pos, l, one);
      for (int a = 0; a < 3; ++a) dir[a] = hn::IfThenElse(pos, hn::Div(dir[a], ls), dir[a]);
    } else {
      for (int a = 0; a < 3; ++a) dir[a] = hn::Set(df, L.toLight[a]);
    }
    const auto side = hn::IfThenElse(hn::Ge(dot3(dir, n), zero), one, hn::Set(df, -1.0f));
    for (int a = 0; a < 3; ++a) {  // offsetRayOrigin()
      const auto nn = hn::Mul(side, n[a]);
      const auto of = hn::ConvertTo(di, hn::Mul(intScale, nn));
      const auto bits = hn::BitCast(di, f[a]);
      const auto moved = hn::BitCast(
          df, hn::Add(bits, hn::IfThenElse(hn::RebindMask(di, hn::Lt(f[a], zero)), hn::Neg(of), of)));
      const auto stepped = hn::Add(f[a], hn::Mul(step, nn));
      // offsetRayOrigin(): the farther of the two along nn (ties: the stepped one)
      org[a] = hn::IfThenElse(hn::Ge(nn, zero), hn::IfThenElse(hn::Gt(moved, stepped), moved, stepped),
                              hn::IfThenElse(hn::Lt(moved, stepped), moved, stepped));
      hn::StoreU(org[a], df, o[a] + c);
      hn::StoreU(dir[a], df, d[a] + c);
    }
    if (L.point) {
      hn::Vec<decltype(df)> dl[3];
      for (int a = 0; a < 3; ++a) dl[a] = hn::Sub(hn::Set(df, L.pos[a]), org[a]);
      hn::StoreU(hn::Sqrt(dot3(dl, dl)), df, tmax + c);
    } else {
      hn::StoreU(hn::Set(df, kRayInf), df, tmax + c);
    }
  }
  active &= ~onSurface;
}

void PrimaryDirectionsImpl(const CameraFrame& c, const double* x, const double* y, size_t n, float* dx,
                           float* dy, float* dz) {
  const hn::ScalableTag<double> dd;
  const hn::Rebind<float, decltype(dd)> df;
  const size_t N = hn::Lanes(dd);
  const auto two = hn::Set(dd, 2.0), one = hn::Set(dd, 1.0);
  const auto w = hn::Set(dd, double(c.width)), h = hn::Set(dd, double(c.height)), th = hn::Set(dd, c.tanHalfY),
             asp = hn::Set(dd, c.aspect);
  for (size_t i = 0; i < n; i += N) {
    const auto xv = hn::LoadU(dd, x + i), yv = hn::LoadU(dd, y + i);
    // CameraFrame::rayDirection()
    const auto sx = hn::Mul(hn::Mul(hn::Sub(hn::Div(hn::Mul(two, xv), w), one), th), asp);
    const auto sy = hn::Mul(hn::Sub(one, hn::Div(hn::Mul(two, yv), h)), th);
    hn::Vec<decltype(dd)> v[3];
    for (int a = 0; a < 3; ++a)
      v[a] = hn::Add(hn::Add(hn::Set(dd, c.forward[a]), hn::Mul(sx, hn::Set(dd, c.right[a]))),
                     hn::Mul(sy, hn::Set(dd, c.up[a])));
    // glm::normalize(): v * (1 / sqrt(dot(v, v)))
    const auto inv = hn::Div(one, hn::Sqrt(hn::Add(hn::Add(hn::Mul(v[0], v[0]), hn::Mul(v[1], v[1])), hn::Mul(v[2], v[2]))));
    float* out[3] = {dx, dy, dz};
    for (int a = 0; a < 3; ++a) hn::StoreU(hn::DemoteTo(df, hn::Mul(v[a], inv)), df, out[a] + i);
  }
}

}  // namespace HWY_NAMESPACE
}  // namespace tegel
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
namespace tegel {
namespace {
constexpr size_t kPad = 16;  // the widest target's lanes
inline float dot3(const float* a, const float* b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
}  // namespace

HWY_EXPORT(TriangleSurfacesImpl);
HWY_EXPORT(PrimaryDirectionsImpl);
HWY_EXPORT(ShadowRaysImpl);

void shadowRays(const ShadowLight& light, const float* scale, const float (*from)[16], const float (*ng)[16],
                float (*o)[16], float (*d)[16], float* tmax, uint32_t& active) {
  HWY_DYNAMIC_DISPATCH(ShadowRaysImpl)(light, scale, from, ng, o, d, tmax, active);
}

bool shadowRay(const ShadowLight& L, float scale, const float* from, const float* ng, Ray1& ray) {
  float dir[3];
  if (L.point) {
    for (int a = 0; a < 3; ++a) dir[a] = L.pos[a] - from[a];
    if (dot3(dir, dir) == 0.0f) return false;  // light on the surface: nothing in between
    const float l = std::sqrt(dot3(dir, dir));
    if (l > 0)
      for (float& x : dir) x /= l;
  } else {
    for (int a = 0; a < 3; ++a) dir[a] = L.toLight[a];
  }
  const float side = dot3(dir, ng) >= 0 ? 1.0f : -1.0f;
  const float nn[3] = {side * ng[0], side * ng[1], side * ng[2]};
  offsetRayOrigin(from, nn, scale, ray.o);
  for (int a = 0; a < 3; ++a) ray.d[a] = dir[a];
  ray.tmax = kRayInf;
  if (L.point) {
    const float dl[3] = {L.pos[0] - ray.o[0], L.pos[1] - ray.o[1], L.pos[2] - ray.o[2]};
    ray.tmax = std::sqrt(dot3(dl, dl));
  }
  return true;
}

void primaryDirections(const CameraFrame& cam, const double* x, const double* y, size_t n, float* dx,
                       float* dy, float* dz) {
  assert(n % 16 == 0);
  HWY_DYNAMIC_DISPATCH(PrimaryDirectionsImpl)(cam, x, y, n, dx, dy, dz);
}

void SurfaceBatch::resize(size_t n) {
  count = n;
  const size_t m = (n + kPad - 1) / kPad * kPad;
  if (prim.size() < m) {  // grows only: batches of every wavefront reuse the arrays
    for (int a = 0; a < 3; ++a)
      for (auto* v : {&o[a], &d[a], &p[a], &ng[a], &ns[a], &b[a], &from[a]}) v->resize(m);
    prim.resize(m);
    material.resize(m);
  }
  // padding lanes: a valid ray toward +z against triangle 0 (results unused)
  for (size_t i = n; i < m; ++i) {
    for (int a = 0; a < 3; ++a) {
      o[a][i] = 0.0f;
      d[a][i] = a == 2 ? 1.0f : 0.0f;
    }
    prim[i] = 0;
  }
}

void triangleSurface(const SurfaceGeometry& g, const Ray1& r, uint32_t prim, TriangleSurface& s) {
  const uint32_t* ix = &g.tris[3 * size_t(prim)];
  const float *v0 = &g.pos[3 * size_t(ix[0])], *v1 = &g.pos[3 * size_t(ix[1])], *v2 = &g.pos[3 * size_t(ix[2])];
  // the traversal's own test again, for the barycentrics (same t, bit for bit)
  float uvwd[4] = {1, 1, 1, 3};
  intersectTriangle(r.o, makeShear(r.d), v0, v1, v2, uvwd);
  for (int k = 0; k < 3; ++k) s.b[k] = uvwd[k] / uvwd[3];
  for (int a = 0; a < 3; ++a) s.p[a] = s.b[0] * v0[a] + s.b[1] * v1[a] + s.b[2] * v2[a];
  const float e1[3] = {v1[0] - v0[0], v1[1] - v0[1], v1[2] - v0[2]};
  const float e2[3] = {v2[0] - v0[0], v2[1] - v0[1], v2[2] - v0[2]};
  s.ng[0] = e1[1] * e2[2] - e1[2] * e2[1];
  s.ng[1] = e1[2] * e2[0] - e1[0] * e2[2];
  s.ng[2] = e1[0] * e2[1] - e1[1] * e2[0];
  const float lg = std::sqrt(dot3(s.ng, s.ng));
  if (lg > 0)
    for (float& x : s.ng) x /= lg;
  const float *n0 = &g.nrm[3 * size_t(ix[0])], *n1 = &g.nrm[3 * size_t(ix[1])], *n2 = &g.nrm[3 * size_t(ix[2])];
  float n[3];
  for (int a = 0; a < 3; ++a) n[a] = s.b[0] * n0[a] + s.b[1] * n1[a] + s.b[2] * n2[a];
  const float len2 = dot3(n, n);
  if (len2 > 1e-20f) {
    const float l = std::sqrt(len2);
    for (int a = 0; a < 3; ++a) s.ns[a] = n[a] / l;
  } else {
    for (int a = 0; a < 3; ++a) s.ns[a] = s.ng[a];
  }
  const float* nv[3];
  for (int k = 0; k < 3; ++k) {
    const float* nk = &g.nrm[3 * size_t(ix[k])];
    nv[k] = dot3(nk, nk) > 1e-20f ? nk : s.ng;
  }
  const float* v[3] = {v0, v1, v2};
  shadingPosition(s.p, v, nv, s.b, s.ng, r.d, s.shadowFrom);
  s.material = g.triMaterial[prim];
}

void triangleSurfaces(const SurfaceGeometry& g, SurfaceBatch& batch) {
  if (batch.count > 0) HWY_DYNAMIC_DISPATCH(TriangleSurfacesImpl)(g, batch);
}

}  // namespace tegel
#endif  // HWY_ONCE

// Surfaces of triangle hits (the ray backend's shading inputs): the hit's barycentrics
// (the traversal's watertight test again, so the same weights bit for bit), its position,
// unit face normal and interpolated unit vertex normal, the point its shadow rays start from
// (the terminator fix; before the offset along the normal) and its material.
// triangleSurface() is one hit in scalar code; triangleSurfaces() is a batch in SIMD
// (Highway, dispatched per target), lane by lane the same IEEE operations in the same order,
// so the two give the same bits (tests/test_ray.cpp checks every target).
#pragma once

#include "core/camera.h"
#include "raytrace/intersect.h"

#include <cstddef>
#include <cstdint>
#include <vector>

namespace tegel {

// Geometry in BVH space, as the backend keeps it.
struct SurfaceGeometry {
  const float* pos = nullptr;          // 3 per vertex
  const float* nrm = nullptr;          // 3 per vertex, zero where undefined
  const uint32_t* tris = nullptr;      // 3 vertex indices per triangle
  const uint32_t* triMaterial = nullptr;
};

struct TriangleSurface {
  float p[3], ng[3], ns[3], b[3];
  float shadowFrom[3];  // Hanika's shading position (shadingPosition() in ray_offset.h)
  uint32_t material;
};

void triangleSurface(const SurfaceGeometry& g, const Ray1& r, uint32_t prim, TriangleSurface& s);

// A batch in SoA: the caller sets count, the rays' o and d and the (triangle) prims with
// resize() and set(); triangleSurfaces() fills the outputs.
struct SurfaceBatch {
  size_t count = 0;
  std::vector<float> o[3], d[3];
  std::vector<uint32_t> prim;
  std::vector<float> p[3], ng[3], ns[3], b[3], from[3];
  std::vector<uint32_t> material;
  void resize(size_t n);  // count = n; arrays padded to whole SIMD vectors
  void set(size_t i, const Ray1& r, uint32_t triangle) {
    for (int a = 0; a < 3; ++a) {
      o[a][i] = r.o[a];
      d[a][i] = r.d[a];
    }
    prim[i] = triangle;
  }
  void get(size_t i, TriangleSurface& s) const {
    for (int a = 0; a < 3; ++a) {
      s.p[a] = p[a][i];
      s.ng[a] = ng[a][i];
      s.ns[a] = ns[a][i];
      s.b[a] = b[a][i];
      s.shadowFrom[a] = from[a][i];
    }
    s.material = material[i];
  }
};

void triangleSurfaces(const SurfaceGeometry& g, SurfaceBatch& batch);

// Shadow rays toward one light, 16 lanes: lane k starts at from[k] (a surface's shadow start
// point), leaves along its unit geometric normal ng[k] turned to the light's side, offset by
// offsetRayOrigin() with the magnitude scale[k] of lane k's primitive; toward a point light, d is the unit vector to it and tmax the distance
// from the offset origin, toward a directional light d = toLight and tmax = inf.
// shadowRay() is one lane in scalar code (false: the light lies on the surface, no ray);
// shadowRays() the same in SIMD for the lanes in `active`, which loses such lanes.
struct ShadowLight {
  bool point = false;
  float pos[3] = {0, 0, 0}, toLight[3] = {0, 0, 1};
};
bool shadowRay(const ShadowLight& light, float scale, const float* from, const float* ng, Ray1& ray);
void shadowRays(const ShadowLight& light, const float* scale, const float (*from)[16], const float (*ng)[16],
                float (*o)[16], float (*d)[16], float* tmax, uint32_t& active);

// Camera rays in SIMD: d[i] = float(glm::normalize(cam.rayDirection(x[i], y[i]))), the same
// double operations in the same order, so the same bits (n a multiple of 16).
void primaryDirections(const CameraFrame& cam, const double* x, const double* y, size_t n, float* dx,
                       float* dy, float* dz);

}  // namespace tegel

// AOV layers (`tegel render --aov depth,normal,albedo,cost,object_id,triangle_id`,
// docs/aov.md): per-pixel values of the surface seen through the pixel centre, written
// beside the colour (named channels of the EXR, or one 8-bit file per layer).
//
// Definitions shared by every backend (each finds the surface with its own visibility:
// z-buffer, wide BVH, reference BVH; AovSample is what it reports per pixel):
//  - one sample per pixel, at the pixel centre, whatever spp and the AA pattern: ids cannot
//    be averaged, and a depth blended from a foreground and a background is no depth;
//  - depth (EXR channel Z): distance along the camera's view axis, dot(p - eye, forward),
//    the eye-space z of the hit, in scene units; +inf where no surface is seen;
//  - normal (N.X N.Y N.Z): the unit world-space shading normal, turned toward the camera
//    (two-sided lighting sees that side): the face normal on flat-shaded meshes, the
//    barycentric vertex normals renormalised otherwise (the face normal where they
//    vanish), the exact normal of an analytic sphere; 0 where nothing is seen;
//  - albedo (albedo.R/G/B): the material's linear diffuse colour at the hit (the checker
//    cell's colour there); 0 where nothing is seen;
//  - cost: the backend's per-pixel work counter (Framebuffer::cost: rays traced per pixel
//    by the ray tracers; the rasterizer: triangles covering the pixel centre, before the
//    depth test), a uint32 channel;
//  - object_id: 1 + the object's index in the scene file's "objects" array, 0 = nothing
//    (uint32);
//  - triangle_id: 1 + the triangle's index within its object's mesh (file order), 0 where
//    nothing or an analytic sphere is seen (uint32).
// Cost when not asked for: none. The planes are allocated only for the layers asked for
// (Framebuffer::aovs), and the Renderer calls the backends' AOV pass (Backend::renderAov)
// only then; the colour kernels never see AOV state.
#pragma once

#include "framebuffer.h"
#include "scene.h"

#include <string>
#include <vector>

namespace tegel {

enum AovLayer : uint32_t {
  kAovDepth = 1u << 0,
  kAovNormal = 1u << 1,
  kAovAlbedo = 1u << 2,
  kAovCost = 1u << 3,
  kAovObjectId = 1u << 4,
  kAovTriangleId = 1u << 5,
  kAovAll = (1u << 6) - 1,
};

struct AovInfo {
  AovLayer layer;
  const char* name;                    // --aov name, and the suffix of its 8-bit file
  std::vector<const char*> channels;   // EXR channel names (OpenEXR conventions)
  bool integer;                        // uint32 channels (else float)
};
// Every layer, in the order they are written.
const std::vector<AovInfo>& aovLayers();
// "depth,normal,albedo" -> bit set; InputError naming `where` for an unknown or repeated name.
uint32_t parseAovList(const std::string& list, const std::string& where);
std::string aovListString(uint32_t layers);  // "depth,normal" (the order of aovLayers())

// What a backend's AOV pass reports for one pixel centre.
struct AovSample {
  bool hit = false;
  Vec3 position{0.0};   // world-space hit point (albedo: checker cells)
  Vec3 normal{0.0};     // world-space shading normal, any length and side (normalised and
                        // turned toward the camera here)
  uint32_t material = 0;
  uint32_t object = 0;    // Mesh::object / Sphere::object (0-based)
  uint32_t triangle = 0;  // within its mesh, 0-based; UINT32_MAX for a sphere
};

// Writes sample s of pixel (x, y) into the AOV planes fb.aovs has (not cost: the backend
// writes fb.cost). `eye` and `forward` are the frame's camera (CameraFrame).
void storeAov(Framebuffer& fb, int x, int y, const AovSample& s, const Scene& scene, const Vec3& eye,
              const Vec3& forward);

}  // namespace tegel

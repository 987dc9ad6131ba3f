// Ray workloads for benchmarks and peer comparisons (bench/bench_ray.cpp, bench/embree/):
// a scene's triangles and spheres in BVH space, its Bvh8, and the frame's primary rays
// (4x4 pixel packets through the pixel centres, the same rays the backend traces) and the
// shadow rays of their hits toward the first light (offset origins, as the backend makes
// them). Built once; timing loops only trace.
#pragma once

#include "core/scene.h"
#include "raytrace/bvh.h"
#include "raytrace/traverse.h"

#include <vector>

namespace tegel {

// Centre of the scene's bounding box (the origin of BVH space, see bvh.h).
Vec3 sceneCentre(const Scene& scene);
// The scene's triangles (id order) and spheres, world minus `centre`, as float.
BvhInput bvhInputFromScene(const Scene& scene, const Vec3& centre);

struct RayWorkload {
  Vec3 centre{0.0};
  BvhInput input;
  Bvh8 bvh;
  int width = 0, height = 0;
  std::vector<RayPacket> primary;  // one per 4x4 block, row-major blocks
  std::vector<uint32_t> primaryActive;
  std::vector<RayPacket> shadow;  // hits of the primary packets, toward the first light
  std::vector<uint32_t> shadowActive;
  size_t primaryRays = 0, shadowRays = 0;

  static RayWorkload make(const Scene& scene, int width, int height, int sahBins, int threads);
  // The same rays one by one (for single-ray throughput).
  static std::vector<Ray1> flatten(const std::vector<RayPacket>& packets, const std::vector<uint32_t>& active);
  // Traces single rays once (closest hit, or any hit for shadow rays), in parallel over
  // chunks of 64 in the caller's task arena, discarding the results: the timing loop of the
  // single-ray benchmarks.
  static void traceSingle(const Bvh8& bvh, const std::vector<Ray1>& rays, bool shadow);
};

}  // namespace tegel

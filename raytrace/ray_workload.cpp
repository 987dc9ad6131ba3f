#include "raytrace/ray_workload.h"

#include "core/camera.h"
#include "raytrace/ray_offset.h"

#include <algorithm>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <cmath>
#include <limits>

namespace tegel {

Vec3 sceneCentre(const Scene& scene) {
  Vec3 lo(std::numeric_limits<double>::infinity()), hi(-std::numeric_limits<double>::infinity());
  for (const Mesh& m : scene.meshes)
    for (const Vec3& p : m.positions) {
      lo = glm::min(lo, p);
      hi = glm::max(hi, p);
    }
  for (const Sphere& s : scene.spheres) {
    lo = glm::min(lo, s.center - Vec3(s.radius));
    hi = glm::max(hi, s.center + Vec3(s.radius));
  }
  return lo.x <= hi.x ? 0.5 * (lo + hi) : Vec3(0.0);
}

BvhInput bvhInputFromScene(const Scene& scene, const Vec3& centre) {
  BvhInput in;
  in.triVerts.reserve(9 * scene.triangleCount());
  for (const Mesh& m : scene.meshes)
    for (const auto& t : m.indices)
      for (int k = 0; k < 3; ++k) {
        const Vec3 p = m.positions[t[k]] - centre;
        in.triVerts.insert(in.triVerts.end(), {float(p.x), float(p.y), float(p.z)});
      }
  for (const Sphere& s : scene.spheres) {
    const Vec3 c = s.center - centre;
    in.sphereCR.insert(in.sphereCR.end(), {float(c.x), float(c.y), float(c.z), float(s.radius)});
  }
  return in;
}

RayWorkload RayWorkload::make(const Scene& scene, int width, int height, int sahBins, int threads) {
  RayWorkload w;
  w.width = width;
  w.height = height;
  w.centre = sceneCentre(scene);
  w.input = bvhInputFromScene(scene, w.centre);
  w.bvh.build(w.input, sahBins, threads);
  const CameraFrame cam = CameraFrame::make(scene.camera, width, height);
  const Vec3 eye = cam.eye - w.centre;
  // offset scale as in the backend: a power of two >= the scene extent
  float extent = 0;
  for (int a = 0; a < 3; ++a) extent = std::max(extent, w.bvh.boundsHi()[a] - w.bvh.boundsLo()[a]);
  const float scale = std::ldexp(1.0f, int(std::ceil(std::log2(std::max(extent, 1e-30f)))));
  const bool haveLight = !scene.lights.empty();
  const Light light = haveLight ? scene.lights[0] : Light();
  const Vec3 lightPos = light.position - w.centre;
  const Vec3 toLight = -glm::normalize(light.direction);
  const uint32_t nTri = uint32_t(w.input.triangles());
  TraversalCounters tc;
  for (int by = 0; by < height; by += 4)
    for (int bx = 0; bx < width; bx += 4) {
      RayPacket pk{};
      uint32_t active = 0;
      for (int i = 0; i < kPacketSize; ++i) {
        const int x = bx + i % 4, y = by + i / 4;
        const Vec3 d = glm::normalize(cam.rayDirection(std::min(x, width - 1) + 0.5, std::min(y, height - 1) + 0.5));
        for (int a = 0; a < 3; ++a) {
          pk.o[a][i] = float(eye[a]);
          pk.d[a][i] = float(d[a]);
        }
        pk.tmax[i] = kRayInf;
        if (x < width && y < height) active |= 1u << i;
      }
      w.primary.push_back(pk);
      w.primaryActive.push_back(active);
      w.primaryRays += std::popcount(active);
      if (!haveLight) continue;
      HitPacket hp;
      intersectPacket(w.bvh, pk, active, hp, tc);
      RayPacket sp{};
      uint32_t sActive = 0;
      for (int i = 0; i < kPacketSize; ++i) {
        if (!((active >> i) & 1) || hp.prim[i] == kNoHit) continue;
        float p[3], ng[3];
        for (int a = 0; a < 3; ++a) p[a] = pk.o[a][i] + hp.t[i] * pk.d[a][i];
        if (hp.prim[i] < nTri) {
          const float* v = &w.input.triVerts[9 * size_t(hp.prim[i])];
          const float e1[3] = {v[3] - v[0], v[4] - v[1], v[5] - v[2]};
          const float e2[3] = {v[6] - v[0], v[7] - v[1], v[8] - v[2]};
          ng[0] = e1[1] * e2[2] - e1[2] * e2[1];
          ng[1] = e1[2] * e2[0] - e1[0] * e2[2];
          ng[2] = e1[0] * e2[1] - e1[1] * e2[0];
        } else {
          const float* c = &w.input.sphereCR[4 * size_t(hp.prim[i] - nTri)];
          for (int a = 0; a < 3; ++a) ng[a] = p[a] - c[a];
        }
        const float len = std::sqrt(ng[0] * ng[0] + ng[1] * ng[1] + ng[2] * ng[2]);
        for (float& x : ng) x /= len;
        float dir[3];
        for (int a = 0; a < 3; ++a) dir[a] = light.type == Light::Type::Point ? float(lightPos[a]) - p[a] : float(toLight[a]);
        const float dl = std::sqrt(dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]);
        for (float& x : dir) x /= dl;
        const float side = ng[0] * dir[0] + ng[1] * dir[1] + ng[2] * dir[2] >= 0 ? 1.0f : -1.0f;
        for (float& x : ng) x *= side;
        float o[3];
        offsetRayOrigin(p, ng, scale, o);
        for (int a = 0; a < 3; ++a) {
          sp.o[a][i] = o[a];
          sp.d[a][i] = dir[a];
        }
        sp.tmax[i] = light.type == Light::Type::Point ? dl : kRayInf;
        sActive |= 1u << i;
      }
      if (sActive) {
        w.shadow.push_back(sp);
        w.shadowActive.push_back(sActive);
        w.shadowRays += std::popcount(sActive);
      }
    }
  return w;
}

std::vector<Ray1> RayWorkload::flatten(const std::vector<RayPacket>& packets,
                                       const std::vector<uint32_t>& active) {
  std::vector<Ray1> out;
  for (size_t p = 0; p < packets.size(); ++p)
    for (int i = 0; i < kPacketSize; ++i) {
      if (!((active[p] >> i) & 1)) continue;
      Ray1 r;
      for (int a = 0; a < 3; ++a) {
        r.o[a] = packets[p].o[a][i];
        r.d[a] = packets[p].d[a][i];
      }
      r.tmax = packets[p].tmax[i];
      out.push_back(r);
    }
  return out;
}

void RayWorkload::traceSingle(const Bvh8& bvh, const std::vector<Ray1>& rays, bool shadow) {
  tbb::parallel_for(tbb::blocked_range<size_t>(0, rays.size(), 4096), [&](const tbb::blocked_range<size_t>& r) {
    TraversalCounters tc;
    constexpr size_t kChunk = 64;
    Hit1 hits[kChunk];
    uint8_t occ[kChunk];
    for (size_t i = r.begin(); i < r.end(); i += kChunk) {
      const size_t n = std::min(kChunk, r.end() - i);
      if (shadow) occludedRays(bvh, &rays[i], occ, n, tc);
      else intersectRays(bvh, &rays[i], hits, n, tc);
    }
  });
}

}  // namespace tegel

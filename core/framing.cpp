#include "framing.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace tegel {

double enclosedFraction(const Scene& scene) {
  const auto [lo, hi] = scene.bounds();
  if (!(hi.x >= lo.x)) return 0;
  if (scene.triangleCount() > kMaxEnclosureTriangles) return 0;
  const Vec3 c = 0.5 * (lo + hi);
  // directions on a Fibonacci sphere (even, deterministic)
  const double golden = 3.14159265358979323846 * (3.0 - std::sqrt(5.0));
  int enclosed = 0;
  for (int i = 0; i < kEnclosureRays; ++i) {
    const double y = 1.0 - 2.0 * (i + 0.5) / kEnclosureRays, r = std::sqrt(1.0 - y * y), phi = golden * i;
    const Vec3 d(r * std::cos(phi), y, r * std::sin(phi));
    double best = std::numeric_limits<double>::infinity();
    Vec3 bestN(0);
    for (const Mesh& m : scene.meshes)
      for (const auto& t : m.indices) {  // Moller-Trumbore, both sides
        const Vec3 &a = m.positions[t[0]], &b = m.positions[t[1]], &e = m.positions[t[2]];
        const Vec3 e1 = b - a, e2 = e - a, p = glm::cross(d, e2);
        const double det = glm::dot(e1, p);
        if (det == 0 || !std::isfinite(det)) continue;
        const double inv = 1.0 / det;
        const Vec3 s0 = c - a;
        const double u = glm::dot(s0, p) * inv;
        if (u < 0 || u > 1) continue;
        const Vec3 q = glm::cross(s0, e1);
        const double v = glm::dot(d, q) * inv;
        if (v < 0 || u + v > 1) continue;
        const double dist = glm::dot(e2, q) * inv;
        if (dist > 0 && dist < best) {
          best = dist;
          Vec3 n(0);
          if (m.normals.size() == m.positions.size()) n = m.normals[t[0]] + m.normals[t[1]] + m.normals[t[2]];
          bestN = glm::length(n) > 0 ? n : glm::cross(e1, e2);
        }
      }
    for (const Sphere& sp : scene.spheres) {  // seen from outside only
      const Vec3 oc = c - sp.center;
      const double bq = glm::dot(oc, d), cq = glm::dot(oc, oc) - sp.radius * sp.radius, disc = bq * bq - cq;
      if (cq <= 0 || disc < 0) continue;
      const double dist = -bq - std::sqrt(disc);
      if (dist > 0 && dist < best) best = dist, bestN = c + dist * d - sp.center;
    }
    if (std::isfinite(best) && glm::dot(bestN, d) < 0) ++enclosed;
  }
  return double(enclosed) / kEnclosureRays;
}

Framing frameScene(const Scene& scene, double aspect) {
  Framing f;
  auto [lo, hi] = scene.bounds();
  if (!(hi.x >= lo.x)) lo = hi = Vec3(0);
  const Vec3 c = 0.5 * (lo + hi);
  const Vec3 half = 0.5 * (hi - lo);
  const double radius = std::max(glm::length(half), 1e-12);
  f.enclosed = enclosedFraction(scene);
  f.interior = f.enclosed >= kInteriorEnclosed;
  Camera& cam = f.camera;
  cam.up = Vec3(0, 1, 0);
  if (f.interior) {
    const int axis = half.x >= half.z ? 0 : 2;
    Vec3 along(0);
    along[axis] = 1;
    cam.fovY = 60;
    // a person's eye height in a room, a fifth of the way up (the centre's height looked across
    // Sponza's upper galleries into a column)
    const Vec3 eye(c.x, lo.y + 0.2 * (hi.y - lo.y), c.z);
    cam.eye = eye - 0.75 * half[axis] * along;
    cam.target = eye + 0.25 * half[axis] * along;
    return f;
  }
  cam.fovY = 40;
  const double halfY = 0.5 * cam.fovY * 3.14159265358979323846 / 180.0;
  const double halfX = std::atan(std::tan(halfY) * (aspect > 0 ? aspect : 1.0));
  const double dist = radius / std::sin(std::min(halfY, halfX));
  const Vec3 dir = glm::normalize(Vec3(0.45, 0.35, 1.0));
  cam.eye = c + dist * dir;
  cam.target = c;
  return f;
}

void addDefaultLights(Scene& scene) {
  const Camera& cam = scene.camera;
  const Vec3 forward = glm::normalize(cam.target - cam.eye);
  const Vec3 right = glm::normalize(glm::cross(forward, cam.up));
  const Vec3 up = glm::cross(right, forward);
  Light head;
  head.type = Light::Type::Point;
  head.position = cam.eye;
  head.color = Vec3(0.4);
  head.shadows = false;  // at the eye its shadows hide behind what casts them
  Light key;
  key.type = Light::Type::Directional;
  key.direction = glm::normalize(-1.0 * up + 0.5 * right + 0.7 * forward);
  key.color = Vec3(0.7);
  key.shadows = true;
  scene.lights.push_back(head);
  scene.lights.push_back(key);
}

}  // namespace tegel

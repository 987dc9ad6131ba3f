#include "scene.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace tegel {

const char* toString(ShadingModel m) {
  switch (m) {
    case ShadingModel::Flat: return "flat";
    case ShadingModel::Gouraud: return "gouraud";
    case ShadingModel::Phong: return "phong";
  }
  return "?";
}
const char* toString(SpecularModel m) { return m == SpecularModel::Phong ? "phong" : "blinn"; }
const char* toString(MathMode m) { return m == MathMode::Fast ? "fast" : "exact"; }
const char* toString(CullMode m) { return m == CullMode::Auto ? "auto" : m == CullMode::On ? "true" : "false"; }

ShadingModel parseShading(const std::string& s, const std::string& where) {
  if (s == "flat") return ShadingModel::Flat;
  if (s == "gouraud") return ShadingModel::Gouraud;
  if (s == "phong") return ShadingModel::Phong;
  throw InputError(where + ": unknown shading '" + s + "' (flat, gouraud, phong)");
}
SpecularModel parseSpecular(const std::string& s, const std::string& where) {
  if (s == "phong") return SpecularModel::Phong;
  if (s == "blinn" || s == "blinn-phong") return SpecularModel::Blinn;
  throw InputError(where + ": unknown specular model '" + s + "' (phong, blinn)");
}
MathMode parseMath(const std::string& s, const std::string& where) {
  if (s == "exact") return MathMode::Exact;
  if (s == "fast") return MathMode::Fast;
  throw InputError(where + ": unknown math mode '" + s + "' (exact, fast)");
}

size_t Scene::triangleCount() const {
  size_t n = 0;
  for (const Mesh& m : meshes) n += m.indices.size();
  return n;
}

std::pair<Vec3, Vec3> Scene::bounds() const {
  Vec3 lo(std::numeric_limits<double>::infinity()), hi(-std::numeric_limits<double>::infinity());
  for (const Mesh& m : meshes)
    for (const Vec3& p : m.positions) {
      lo = glm::min(lo, p);
      hi = glm::max(hi, p);
    }
  for (const Sphere& s : spheres) {
    lo = glm::min(lo, s.center - Vec3(s.radius));
    hi = glm::max(hi, s.center + Vec3(s.radius));
  }
  return {lo, hi};
}

uint32_t Scene::materialIndex(const std::string& name) const {
  for (size_t i = 0; i < materials.size(); ++i)
    if (materials[i].name == name) return uint32_t(i);
  return UINT32_MAX;
}

Camera Scene::cameraAtFrame(int frame) const {
  Camera c = camera;
  const auto& k = animation.keys;
  if (animation.frames <= 0 || k.empty()) return c;
  if (frame <= k.front().frame) {
    c.eye = k.front().eye;
    c.target = k.front().target;
    return c;
  }
  if (frame >= k.back().frame) {
    c.eye = k.back().eye;
    c.target = k.back().target;
    return c;
  }
  for (size_t i = 0; i + 1 < k.size(); ++i) {
    if (frame >= k[i].frame && frame <= k[i + 1].frame) {
      const double span = k[i + 1].frame - k[i].frame;
      const double t = span > 0 ? (frame - k[i].frame) / span : 0.0;
      c.eye = glm::mix(k[i].eye, k[i + 1].eye, t);
      c.target = glm::mix(k[i].target, k[i + 1].target, t);
      break;
    }
  }
  return c;
}

}  // namespace tegel

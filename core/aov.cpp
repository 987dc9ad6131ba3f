#include "aov.h"

#include "shading.h"

#include <cmath>
#include <limits>

namespace tegel {

const std::vector<AovInfo>& aovLayers() {
  static const std::vector<AovInfo> layers = {
      {kAovDepth, "depth", {"Z"}, false},
      {kAovNormal, "normal", {"N.X", "N.Y", "N.Z"}, false},
      {kAovAlbedo, "albedo", {"albedo.R", "albedo.G", "albedo.B"}, false},
      {kAovCost, "cost", {"cost"}, true},
      {kAovObjectId, "object_id", {"object_id"}, true},
      {kAovTriangleId, "triangle_id", {"triangle_id"}, true},
  };
  return layers;
}

static std::string layerNames() {
  std::string s;
  for (const AovInfo& a : aovLayers()) s += (s.empty() ? "" : ", ") + std::string(a.name);
  return s;
}

uint32_t parseAovList(const std::string& list, const std::string& where) {
  uint32_t mask = 0;
  size_t pos = 0;
  while (true) {
    const size_t comma = list.find(',', pos);
    const std::string name = list.substr(pos, comma == std::string::npos ? std::string::npos : comma - pos);
    const AovInfo* found = nullptr;
    for (const AovInfo& a : aovLayers())
      if (name == a.name) found = &a;
    if (!found)
      throw InputError(where + ": unknown layer '" + name + "' in '" + list + "' (" + layerNames() + ")");
    if (mask & found->layer) throw InputError(where + ": layer '" + name + "' given twice in '" + list + "'");
    mask |= found->layer;
    if (comma == std::string::npos) break;
    pos = comma + 1;
  }
  return mask;
}

std::string aovListString(uint32_t layers) {
  std::string s;
  for (const AovInfo& a : aovLayers())
    if (layers & a.layer) s += (s.empty() ? "" : ",") + std::string(a.name);
  return s;
}

void storeAov(Framebuffer& fb, int x, int y, const AovSample& s, const Scene& scene, const Vec3& eye,
              const Vec3& forward) {
  const size_t i = size_t(y) * fb.width + x;
  if (!s.hit) {
    fb.clearAov(i);
    return;
  }
  if (!fb.aovDepth.empty()) fb.aovDepth[i] = float(glm::dot(s.position - eye, forward));
  if (!fb.aovNormal.empty()) {
    Vec3 n = s.normal;
    const double len = glm::length(n);
    n = len > 0 ? n / len : Vec3(0.0);
    if (glm::dot(n, eye - s.position) < 0) n = -n;  // the side the camera sees
    for (int k = 0; k < 3; ++k) fb.aovNormal[3 * i + k] = float(n[k]);
  }
  if (!fb.aovAlbedo.empty()) {
    const Vec3 a = scene.materials.empty()
                       ? Vec3(0.0)
                       : diffuseAt(scene.materials[std::min<size_t>(s.material, scene.materials.size() - 1)],
                                   s.position);
    for (int k = 0; k < 3; ++k) fb.aovAlbedo[3 * i + k] = float(a[k]);
  }
  if (!fb.objectId.empty()) fb.objectId[i] = s.object + 1;
  if (!fb.triangleId.empty()) fb.triangleId[i] = s.triangle == UINT32_MAX ? 0 : s.triangle + 1;
}

}  // namespace tegel

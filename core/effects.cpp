#include "effects.h"

namespace tegel {

const char* effectName(Effect e) {
  switch (e) {
    case kSpecular: return "specular";
    case kShadows: return "shadows";
    case kReflection: return "reflection";
    case kRefraction: return "refraction";
    case kChecker: return "checker";
    case kAntiAlias: return "antialias";
    default: return "?";
  }
}

std::vector<std::string> EffectSet::names() const {
  std::vector<std::string> out;
  for (const Entry& e : entries)
    if (e.on) out.push_back(effectName(e.effect));
  return out;
}

void EffectSet::drop(Effect e, const std::string& why) {
  if (!(mask & e)) return;
  mask &= ~uint32_t(e);
  dropped.emplace_back(e, why);
  for (Entry& en : entries)
    if (en.effect == e) {
      en.on = false;
      en.reason += "; not simulated: " + why;
    }
}

EffectSet analyzeEffects(const Scene& scene, int maxDepth, int spp, bool forceAll) {
  EffectSet set;
  set.forcedAll = forceAll;
  auto add = [&](Effect e, bool on, std::string reason) {
    if (forceAll && !on) {
      on = true;
      reason += " (forced on by --effects all)";
    }
    if (on) set.mask |= e;
    set.entries.push_back({e, on, std::move(reason)});
  };
  auto firstMaterial = [&](auto pred) -> const Material* {
    for (const Material& m : scene.materials)
      if (pred(m)) return &m;
    return nullptr;
  };

  // specular highlights
  const Material* spec = firstMaterial([](const Material& m) {
    return m.specular.x > 0 || m.specular.y > 0 || m.specular.z > 0;
  });
  add(kSpecular, spec != nullptr,
      spec ? "material '" + spec->name + "' has specular > 0" : "no material has specular > 0");

  // shadows: a light with shadows on, and geometry that can occlude. A single convex solid
  // cannot cast a shadow on itself (where n.l > 0 nothing lies between it and the light).
  const size_t objects = scene.meshes.size() + scene.spheres.size();
  bool nonConvex = false;
  for (const Mesh& m : scene.meshes) nonConvex |= !m.convex;
  const bool canOcclude = objects >= 2 || nonConvex;
  // Per light, the same decision with or without --effects all: forcing the shadow path
  // into the kernel must not cast shadows for a light marked "shadows": false (that would
  // change the image and the work the auto-vs-all comparison measures).
  set.lightShadows.assign(scene.lights.size(), false);
  int shadowLights = 0;
  for (size_t i = 0; i < scene.lights.size(); ++i) {
    set.lightShadows[i] = scene.lights[i].shadows && canOcclude;
    shadowLights += scene.lights[i].shadows ? 1 : 0;
  }
  std::string why;
  if (scene.lights.empty()) why = "no lights";
  else if (shadowLights == 0) why = "every light has \"shadows\": false";
  else if (!canOcclude) why = "a single convex object cannot shadow itself";
  else why = std::to_string(shadowLights) + " of " + std::to_string(scene.lights.size()) +
             " lights cast shadows and " + std::to_string(objects) + " objects can occlude";
  add(kShadows, shadowLights > 0 && canOcclude, why);

  const bool depth = maxDepth > 0;
  const Material* refl = firstMaterial([](const Material& m) { return m.reflect > 0; });
  add(kReflection, refl && depth,
      refl ? (depth ? "material '" + refl->name + "' has reflect > 0"
                    : "material '" + refl->name + "' reflects but max_depth is 0")
           : "no material has reflect > 0");
  const Material* refr = firstMaterial([](const Material& m) { return m.transmit > 0; });
  add(kRefraction, refr && depth,
      refr ? (depth ? "material '" + refr->name + "' has transmit > 0"
                    : "material '" + refr->name + "' transmits but max_depth is 0")
           : "no material has transmit > 0");
  const Material* chk = firstMaterial([](const Material& m) { return m.checker.has_value(); });
  add(kChecker, chk != nullptr,
      chk ? "material '" + chk->name + "' uses the checker pattern" : "no checker material");
  add(kAntiAlias, spp > 1, "spp = " + std::to_string(spp));
  return set;
}

}  // namespace tegel

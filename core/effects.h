// Effect analysis: from the scene alone, the set of effects a render must simulate, each
// with the reason it is on (or off). Kernels are instantiated per effect set, so an
// absent effect costs nothing; `--effects all` forces the general kernel.
#pragma once

#include "scene.h"

#include <string>
#include <vector>

namespace tegel {

enum Effect : uint32_t {
  kSpecular = 1u << 0,    // some material has specular > 0
  kShadows = 1u << 1,     // some light casts shadows and something can occlude it
  kReflection = 1u << 2,  // some material has reflect > 0 (and max_depth > 0)
  kRefraction = 1u << 3,  // some material has transmit > 0 (and max_depth > 0)
  kChecker = 1u << 4,     // some material uses the checker pattern
  kAntiAlias = 1u << 5,   // spp > 1
  kAllEffects = (1u << 6) - 1,
};

const char* effectName(Effect e);

struct EffectSet {
  uint32_t mask = 0;
  struct Entry {
    Effect effect;
    bool on;
    std::string reason;
  };
  std::vector<Entry> entries;         // one per effect, on or off, with the reason
  std::vector<bool> lightShadows;     // per light: shadow rays needed
  bool forcedAll = false;             // --effects all
  // Effects a backend could not simulate (e.g. shadows in the rasterizer), with why.
  std::vector<std::pair<Effect, std::string>> dropped;

  bool has(uint32_t e) const { return (mask & e) == e; }
  std::vector<std::string> names() const;
  // Marks an effect as not simulated by this backend (keeps it listed, with the reason).
  void drop(Effect e, const std::string& why);
};

// maxDepth/spp are the resolved render settings (scene values with command-line overrides).
// `forceAll` turns on every effect in the mask (the general kernel) while keeping the
// reasons; the per-light shadow decisions stay the scene's, so the image is the same.
EffectSet analyzeEffects(const Scene& scene, int maxDepth, int spp, bool forceAll = false);

}  // namespace tegel

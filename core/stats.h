// Render statistics: counters (flushed per tile from locals, merged in tile order),
// phase times, per-tile records, and backend-specific extras; serialised as the
// `--stats` JSON (README "Statistics").
#pragma once

#include "effects.h"
#include "scheduler.h"

#include <nlohmann/json.hpp>

#include <map>
#include <string>
#include <vector>

namespace tegel {

struct Counters {
  uint64_t raysPrimary = 0, raysShadow = 0, raysReflect = 0, raysRefract = 0;
  uint64_t nodesVisited = 0, triangleTests = 0, sphereTests = 0;
  uint64_t samplesShaded = 0;
  uint64_t trianglesIn = 0, trianglesCulledBackface = 0, trianglesCulledFrustum = 0,
           trianglesClipped = 0, trianglesDegenerate = 0, trianglesHizRejected = 0,
           blocksHizRejected = 0, blocksTested = 0, fragments = 0, pixelsShaded = 0;
  Counters& operator+=(const Counters& o);
  uint64_t rays() const { return raysPrimary + raysShadow + raysReflect + raysRefract; }
};

struct PhaseTimes {
  double load = 0, prepare = 0, render = 0, write = 0, total = 0;
};

struct RenderStats {
  std::string backend;
  std::string scene;
  int threads = 1, tile = 32, width = 0, height = 0, spp = 1, maxDepth = 0;
  std::string shading, specular, math = "exact";
  size_t triangles = 0, spheres = 0;
  EffectSet effects;
  PhaseTimes seconds;
  Counters counters;
  std::vector<TileRecord> tiles;                  // last frame's tiles
  nlohmann::json extra = nlohmann::json::object(); // backend specifics (BVH, binning, AA pattern)
  std::vector<std::string> warnings;

  nlohmann::json toJson() const;
};

}  // namespace tegel

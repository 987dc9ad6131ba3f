// Render statistics: counters (flushed per tile from locals, merged in tile order),
// phase times, per-tile records, and backend-specific extras; serialised as the
// `--stats` JSON (README "Statistics").
#pragma once

#include "effects.h"
#include "scheduler.h"

#include <nlohmann/json.hpp>

#include <array>
#include <functional>
#include <map>
#include <string>
#include <vector>

namespace tegel {

// Slots for one backend's own counters (the rasterizer's triangle and fragment counts): the
// backend names them in its CounterGroup; they are summed per tile like the others.
constexpr size_t kBackendCounterSlots = 16;

struct Counters {
  // the ray tracers' counters (both ray tracers count them; the rasterizer counts samples)
  uint64_t raysPrimary = 0, raysShadow = 0, raysReflect = 0, raysRefract = 0;
  uint64_t nodesVisited = 0, triangleTests = 0, sphereTests = 0;
  uint64_t samplesShaded = 0;
  std::array<uint64_t, kBackendCounterSlots> backend{};  // named by RenderStats::counterGroup
  Counters& operator+=(const Counters& o);
  uint64_t rays() const { return raysPrimary + raysShadow + raysReflect + raysRefract; }
};

// A backend's counter group: what its Counters::backend slots mean and how they appear in
// the --stats JSON (an object under `name`, plus whatever `derive` adds: ratios, sums and
// the flat dotted aliases such as "raster.triangles_in").
struct CounterGroup {
  std::string name;                // JSON key, e.g. "raster"
  std::vector<std::string> slots;  // slot i's key inside the group
  std::function<void(const Counters&, nlohmann::json& group, nlohmann::json& stats)> derive;
  bool has(const std::string& slot) const;
  // The value of the slot named `slot` (throws std::out_of_range for an unknown name).
  uint64_t value(const Counters& c, const std::string& slot) const;
  nlohmann::json toJson(const Counters& c, nlohmann::json& stats) const;
};

// Median of the values (mean of the middle two for an even count); 0 when empty.
double median(std::vector<double> v);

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
  const CounterGroup* counterGroup = nullptr;     // set by the backend that counts into Counters::backend
  std::vector<TileRecord> tiles;                  // last frame's tiles
  nlohmann::json extra = nlohmann::json::object(); // backend specifics (BVH, binning, AA pattern)
  std::vector<std::string> warnings;

  nlohmann::json toJson() const;
};

}  // namespace tegel

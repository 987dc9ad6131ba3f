#include "stats.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace tegel {

Counters& Counters::operator+=(const Counters& o) {
  raysPrimary += o.raysPrimary;
  raysShadow += o.raysShadow;
  raysReflect += o.raysReflect;
  raysRefract += o.raysRefract;
  nodesVisited += o.nodesVisited;
  triangleTests += o.triangleTests;
  sphereTests += o.sphereTests;
  samplesShaded += o.samplesShaded;
  for (size_t i = 0; i < backend.size(); ++i) backend[i] += o.backend[i];
  return *this;
}

bool CounterGroup::has(const std::string& slot) const {
  return std::find(slots.begin(), slots.end(), slot) != slots.end();
}

uint64_t CounterGroup::value(const Counters& c, const std::string& slot) const {
  for (size_t i = 0; i < slots.size(); ++i)
    if (slots[i] == slot) return c.backend.at(i);
  throw std::out_of_range("counter group " + name + " has no counter " + slot);
}

nlohmann::json CounterGroup::toJson(const Counters& c, nlohmann::json& stats) const {
  nlohmann::json g = nlohmann::json::object();
  for (size_t i = 0; i < slots.size(); ++i) g[slots[i]] = c.backend.at(i);
  if (derive) derive(c, g, stats);
  return g;
}

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

static double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t i = std::min(v.size() - 1, size_t(std::ceil(p * double(v.size())) - (p > 0 ? 1 : 0)));
  return v[i];
}

nlohmann::json RenderStats::toJson() const {
  using nlohmann::json;
  json j;
  j["backend"] = backend;
  j["scene"] = scene;
  j["threads"] = threads;
  j["tile"] = tile;
  j["width"] = width;
  j["height"] = height;
  j["spp"] = spp;
  j["max_depth"] = maxDepth;
  j["shading"] = shading;
  j["specular"] = specular;
  j["math"] = math;
  j["triangles"] = triangles;
  j["spheres"] = spheres;
  json eff = json::array();
  for (const auto& e : effects.entries)
    if (e.on) eff.push_back({{"effect", effectName(e.effect)}, {"reason", e.reason}});
  j["effects"] = eff;
  json off = json::array();
  for (const auto& e : effects.entries)
    if (!e.on) off.push_back({{"effect", effectName(e.effect)}, {"reason", e.reason}});
  j["effects_off"] = off;
  j["effects_forced_all"] = effects.forcedAll;
  j["seconds"] = {{"load", seconds.load}, {"prepare", seconds.prepare}, {"render", seconds.render},
                  {"write", seconds.write}, {"total", seconds.total}};
  const Counters& c = counters;
  j["rays"] = {{"primary", c.raysPrimary}, {"shadow", c.raysShadow}, {"reflect", c.raysReflect},
               {"refract", c.raysRefract}, {"total", c.rays()}};
  // flat dotted names (rays.primary, ...) as the README lists them, for tools that read keys literally
  j["rays.primary"] = c.raysPrimary;
  j["rays.shadow"] = c.raysShadow;
  j["rays.reflect"] = c.raysReflect;
  j["rays.refract"] = c.raysRefract;
  j["samples_shaded"] = c.samplesShaded;
  // the backend's own group ("raster": {...} and its dotted aliases), only where it counts one
  if (counterGroup) {
    nlohmann::json group = counterGroup->toJson(c, j);
    j[counterGroup->name] = std::move(group);
  }
  const double rays = double(c.rays());
  j["traversal"] = {{"nodes_visited", c.nodesVisited},
                    {"triangle_tests", c.triangleTests},
                    {"sphere_tests", c.sphereTests},
                    {"nodes_per_ray", rays > 0 ? c.nodesVisited / rays : 0.0},
                    {"triangle_tests_per_ray", rays > 0 ? c.triangleTests / rays : 0.0},
                    {"mrays_per_s", seconds.render > 0 ? rays / seconds.render * 1e-6 : 0.0}};
  // per-tile time distribution and load imbalance across threads
  std::vector<double> t;
  std::vector<double> perThread;
  for (const TileRecord& r : tiles) {
    t.push_back(r.seconds);
    if (r.thread >= int(perThread.size())) perThread.resize(r.thread + 1, 0.0);
    perThread[r.thread] += r.seconds;
  }
  double busiest = 0, sum = 0;
  int used = 0;
  for (double v : perThread) {
    busiest = std::max(busiest, v);
    sum += v;
    used += v > 0 ? 1 : 0;
  }
  const double mean = threads > 0 ? sum / threads : 0;
  j["tiles"] = {{"count", tiles.size()},
                {"seconds_min", t.empty() ? 0 : *std::min_element(t.begin(), t.end())},
                {"seconds_median", percentile(t, 0.5)},
                {"seconds_p99", percentile(t, 0.99)},
                {"seconds_max", t.empty() ? 0 : *std::max_element(t.begin(), t.end())},
                {"threads_used", used},
                {"thread_busy_seconds", perThread},
                // busiest thread over the mean over all threads: 1 = perfectly balanced
                {"load_imbalance", mean > 0 ? busiest / mean : 0.0}};
  j["extra"] = extra;
  j["warnings"] = warnings;
  return j;
}

}  // namespace tegel

#include "backends.h"

#include "raster/raster_backend.h"
#include "raytrace/ray_backend.h"
#include "raytrace/reference_backend.h"

#include <algorithm>
#include <stdexcept>

namespace tegel {
namespace {

BackendKnob intKnob(std::string name, std::string flag, std::string help, int min, int max, int def,
                    std::string defText, std::vector<std::string> axis) {
  return {std::move(name), std::move(flag), BackendKnob::Kind::Int, std::move(help), min, max, def,
          std::move(defText), std::move(axis)};
}
BackendKnob flagKnob(std::string name, std::string flag, BackendKnob::Kind kind, std::string help) {
  const int def = kind == BackendKnob::Kind::FlagOff ? 1 : 0;
  return {std::move(name), std::move(flag), kind, std::move(help), 0, 1, def, def ? "true" : "false", {}};
}

// A function, not a namespace-scope constant: the registry may be built during another
// file's static initialisation (a BackendRegistrar), before this file's constants exist.
BackendKnob terminatorFixKnob() {
  return flagKnob("terminator_fix", "--no-terminator-fix", BackendKnob::Kind::FlagOff,
                  "disable the shadow-terminator fix");
}

// The rasterizer tessellates every sphere (20 * 4^level triangles): 1000 spheres at level 8
// were 1.3 billion triangles (out of memory) in a scene the ray tracers render as is.
void checkRasterTriangles(const BackendEntry& e, const Scene& scene, const RenderOptions& o) {
  if (scene.spheres.empty()) return;
  const int tess = e.knobValue(o.knobs, "tessellation");
  uint64_t n = scene.triangleCount();
  for (const Sphere& s : scene.spheres) n += uint64_t(20) << (2 * std::clamp(tess >= 0 ? tess : s.tessellation, 0, 10));
  if (n > kMaxSceneTriangles)
    throw InputError(scene.file.string() + ": the raster backend would tessellate its " +
                     std::to_string(scene.spheres.size()) + " spheres to " + std::to_string(n) +
                     " triangles with the meshes, more than " + std::to_string(kMaxSceneTriangles) +
                     " (lower --tessellation or the spheres' tessellation)");
}

BackendEntry rasterEntry() {
  BackendEntry e;
  e.name = "raster";
  e.description = "hierarchical-z rasterizer (local lighting only)";
  e.prepareWhat = "static geometry";
  e.knobs = {intKnob("tessellation", "--tessellation", "sphere tessellation level for the rasterizer", 0, 8, -1,
                     "scene", {"0", "1", "2", "3", "4", "5"}),
             flagKnob("hiz", "--no-hiz", BackendKnob::Kind::FlagOff, "disable hierarchical-z culling (for testing)"),
             flagKnob("coverage_debug", "--coverage-debug", BackendKnob::Kind::FlagOn,
                      "count coverage per pixel (debug)")};
  e.ignores = {"max_depth", "min_weight"};
  e.counters = &rasterCounterGroup();
  e.create = [](const BackendKnobs& k) {
    const BackendEntry& self = *findBackend("raster");
    RasterConfig c;
    c.tessellation = self.knobValue(k, "tessellation");
    c.hiz = self.knobValue(k, "hiz") != 0;
    c.coverageDebug = self.knobValue(k, "coverage_debug") != 0;
    return createRasterBackend(c);
  };
  e.check = [](const Scene& scene, const RenderOptions& o) { checkRasterTriangles(*findBackend("raster"), scene, o); };
  return e;
}

BackendEntry rayEntry() {
  BackendEntry e;
  e.name = "ray";
  e.description = "packet ray tracer over a wide BVH (Whitted)";
  e.prepareWhat = "BVH build";
  e.knobs = {intKnob("sah_bins", "--sah-bins", "BVH build quality: SAH bins (default 16)", 2, 256, 16, "16",
                     {"2", "4", "8", "16", "32"}),
             terminatorFixKnob()};
  e.counters = &rayCounterGroup();
  e.create = [](const BackendKnobs& k) {
    const BackendEntry& self = *findBackend("ray");
    RayConfig c;
    c.sahBins = self.knobValue(k, "sah_bins");
    c.terminatorFix = self.knobValue(k, "terminator_fix") != 0;
    return createRayBackend(c);
  };
  return e;
}

BackendEntry referenceEntry() {
  BackendEntry e;
  e.name = "reference";
  e.description = "scalar double-precision ray tracer (the ground truth)";
  e.prepareWhat = "BVH build";
  e.knobs = {terminatorFixKnob()};
  e.ignores = {"math"};
  e.create = [](const BackendKnobs& k) {
    ReferenceConfig c;
    c.terminatorFix = findBackend("reference")->knobValue(k, "terminator_fix") != 0;
    return createReferenceBackend(c);
  };
  return e;
}

std::deque<BackendEntry>& registry() {
  static std::deque<BackendEntry> r = {rasterEntry(), rayEntry(), referenceEntry()};
  return r;
}

}  // namespace

const BackendKnob* BackendEntry::knob(const std::string& knobName) const {
  for (const BackendKnob& k : knobs)
    if (k.name == knobName) return &k;
  return nullptr;
}

int BackendEntry::knobValue(const BackendKnobs& values, const std::string& knobName) const {
  const BackendKnob* k = knob(knobName);
  if (!k) throw std::logic_error("backend " + name + " has no knob " + knobName);
  const auto it = values.find(knobName);
  return it == values.end() ? k->defaultValue : it->second;
}

const std::deque<BackendEntry>& backendRegistry() { return registry(); }

void registerBackend(BackendEntry entry) {
  if (findBackend(entry.name)) throw std::logic_error("backend " + entry.name + " registered twice");
  registry().push_back(std::move(entry));
}

const BackendEntry* findBackend(const std::string& name) {
  for (const BackendEntry& e : registry())
    if (e.name == name) return &e;
  return nullptr;
}

std::string backendNames(const std::string& sep) {
  std::string s;
  for (const BackendEntry& e : registry()) s += (s.empty() ? "" : sep) + e.name;
  return s;
}

std::string parseBackend(const std::string& name, const std::string& where) {
  if (!findBackend(name)) throw InputError(where + ": unknown backend '" + name + "' (" + backendNames() + ")");
  return name;
}

std::vector<KnobUse> allKnobs() {
  std::vector<KnobUse> out;
  for (const BackendEntry& e : registry())
    for (const BackendKnob& k : e.knobs) {
      auto it = std::find_if(out.begin(), out.end(), [&](const KnobUse& u) { return u.knob->name == k.name; });
      if (it == out.end()) out.push_back({&k, {e.name}});
      else it->backends.push_back(e.name);
    }
  return out;
}

std::unique_ptr<Backend> createBackend(const std::string& name, const BackendKnobs& knobs) {
  const BackendEntry* e = findBackend(name);
  if (!e) (void)parseBackend(name, "backend");
  for (const auto& [k, v] : knobs)
    if (!e->knob(k)) throw InputError("backend " + name + ": no setting '" + k + "'");
  return e->create(knobs);
}

}  // namespace tegel

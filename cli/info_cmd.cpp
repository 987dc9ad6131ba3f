// `tegel info SCENE... [--json] [--print-scene FILE|-]` + the shared render flags: what a scene
// file holds once loaded and resolved (any format, core/scene_import.h): object, triangle and
// light counts, bounds, the memory estimate of a render (cli/resources.h), the effect set
// with its reasons (core/effects.h), how the camera and lights were chosen, and per backend
// what it simulates and what it drops (each backend is prepared on the scene: the rasterizer's
// dropped effects, the ray tracers' BVH figures). Renders nothing. `--print-scene` writes the
// resolved scene as tegel JSON (the flags' overrides applied), to edit and render.
#include "backends.h"
#include "commands.h"
#include "options.h"
#include "resources.h"

#include "core/effects.h"
#include "core/files.h"
#include "core/render.h"
#include "core/scene_import.h"

#include <cstdio>
#include <iostream>
#include <sstream>

namespace tegel {
namespace {

using nlohmann::json;

struct InfoArgs {
  std::vector<std::string> scenes;
  bool json = false;
  std::string printScene;
  CliRenderFlags flags;
};

json vec(const Vec3& v) { return json::array({v.x, v.y, v.z}); }

std::string fmt3(const Vec3& v) {
  char b[128];
  std::snprintf(b, sizeof b, "(%.6g, %.6g, %.6g)", v.x, v.y, v.z);
  return b;
}

std::string mib(uint64_t bytes) {
  char b[64];
  std::snprintf(b, sizeof b, "%.1f MiB", double(bytes) / (1024.0 * 1024.0));
  return b;
}

json describe(const std::string& file, const Scene& scene, const RenderOptions& opt, const CliRenderFlags& flags) {
  json j;
  j["file"] = file;
  j["format"] = scene.imported.format;
  size_t vertices = 0, closed = 0;
  for (const Mesh& m : scene.meshes) vertices += m.positions.size(), closed += m.closed ? 1 : 0;
  j["objects"] = {{"meshes", scene.meshes.size()}, {"closed_meshes", closed}, {"spheres", scene.spheres.size()},
                  {"triangles", scene.triangleCount()}, {"vertices", vertices}, {"materials", scene.materials.size()}};
  if (scene.imported.format != "json")
    j["instancing"] = {{"source_meshes", scene.imported.sourceMeshes}, {"placements", scene.meshes.size()},
                       {"storage", "flat: each placement's triangles in world space, the conversion shared"}};
  size_t point = 0, directional = 0, shadowed = 0;
  for (const Light& l : scene.lights) {
    (l.type == Light::Type::Point ? point : directional) += 1;
    shadowed += l.shadows ? 1 : 0;
  }
  j["lights"] = {{"count", scene.lights.size()}, {"point", point}, {"directional", directional},
                 {"with_shadows", shadowed}, {"added_automatically", scene.imported.lightsAdded}};
  const auto [lo, hi] = scene.bounds();
  j["bounds"] = {{"min", vec(lo)}, {"max", vec(hi)}, {"size", vec(hi - lo)}};
  const ImportNotes& n = scene.imported;
  j["camera"] = {{"eye", vec(scene.camera.eye)}, {"target", vec(scene.camera.target)}, {"up", vec(scene.camera.up)},
                 {"fov_y", scene.camera.fovY}, {"in_file", n.cameras}, {"chosen", n.cameraName},
                 {"framed_automatically", n.cameraFramed}};
  if (n.cameraFramed) {
    j["camera"]["interior"] = n.interior;
    j["camera"]["enclosed"] = n.enclosed;
  }
  j["image"] = {{"width", opt.width}, {"height", opt.height}, {"spp", opt.spp}, {"max_depth", opt.maxDepth},
                {"backend", opt.backend}};
  const MemoryEstimate mem = estimateRenderMemory(scene, opt);
  j["memory_estimate_bytes"] = {{"total", mem.total()}, {"pixels", mem.pixels}, {"geometry", mem.geometry}, {"base", mem.base}};
  const EffectSet fx = analyzeEffects(scene, opt.maxDepth, opt.spp, opt.effectsAll);
  json effects = json::array();
  for (const EffectSet::Entry& e : fx.entries)
    effects.push_back({{"effect", effectName(e.effect)}, {"on", e.on}, {"reason", e.reason}});
  j["effects"] = effects;
  json backends = json::object();
  for (const BackendEntry& b : backendRegistry()) {
    CliRenderFlags fl = flags;
    fl.backend = b.name;
    json bj;
    try {
      const RenderOptions bo = fl.resolve(scene);
      Renderer r(scene, bo, createBackend(bo));  // prepares: effect drops, BVH figures
      const RenderStats& st = r.baseStats();
      json sim = json::array(), dropped = json::array();
      for (const std::string& name : st.effects.names()) sim.push_back(name);
      for (const auto& [e, why] : st.effects.dropped) dropped.push_back({{"effect", effectName(e)}, {"reason", why}});
      bj["simulates"] = sim;
      bj["drops"] = dropped;
      bj["prepare_seconds"] = st.seconds.prepare;
      if (!st.extra.empty()) bj["prepared"] = st.extra;
      bj["memory_estimate_bytes"] = estimateRenderMemory(scene, bo).total();
    } catch (const InputError& e) {
      bj["unavailable"] = e.what();
    }
    backends[b.name] = bj;
  }
  j["backends"] = backends;
  j["warnings"] = scene.warnings;
  return j;
}

void printText(const json& j) {
  std::ostringstream o;
  const json& ob = j["objects"];
  o << "scene: " << j["file"].get<std::string>() << " (" << j["format"].get<std::string>() << ")\n";
  o << "objects: " << ob["meshes"] << " meshes (" << ob["closed_meshes"] << " closed), " << ob["spheres"]
    << " spheres; " << ob["triangles"] << " triangles, " << ob["vertices"] << " vertices; " << ob["materials"]
    << " materials\n";
  if (j.contains("instancing"))
    o << "instancing: " << j["instancing"]["source_meshes"] << " meshes converted once, placed "
      << j["instancing"]["placements"] << " times (stored flat)\n";
  const json& l = j["lights"];
  o << "lights: " << l["count"] << " (" << l["point"] << " point, " << l["directional"] << " directional, "
    << l["with_shadows"] << " with shadows)" << (l["added_automatically"].get<bool>() ? ", added: the file has none" : "")
    << "\n";
  auto v = [](const json& a) { return fmt3({a[0].get<double>(), a[1].get<double>(), a[2].get<double>()}); };
  o << "bounds: min " << v(j["bounds"]["min"]) << " max " << v(j["bounds"]["max"]) << " size " << v(j["bounds"]["size"])
    << "\n";
  const json& c = j["camera"];
  o << "camera: " << c["chosen"].get<std::string>() << " (" << c["in_file"] << " in the file): eye " << v(c["eye"])
    << " target " << v(c["target"]) << " fov_y " << c["fov_y"].get<double>();
  if (c["framed_automatically"].get<bool>()) {
    char b[96];
    std::snprintf(b, sizeof b, "; %s: %.0f%% of the rays from the centre meet a surface facing it",
                  c["interior"].get<bool>() ? "interior" : "exterior", 100 * c["enclosed"].get<double>());
    o << b;
  }
  o << "\n";
  const json& im = j["image"];
  o << "image: " << im["width"] << "x" << im["height"] << ", spp " << im["spp"] << ", max_depth " << im["max_depth"]
    << ", backend " << im["backend"].get<std::string>() << "\n";
  const json& m = j["memory_estimate_bytes"];
  o << "memory estimate: " << mib(m["total"]) << " (pixels " << mib(m["pixels"]) << ", geometry " << mib(m["geometry"])
    << ", base " << mib(m["base"]) << ")\n";
  o << "effects:\n";
  for (const json& e : j["effects"])
    o << "  " << (e["on"].get<bool>() ? "on  " : "off ") << e["effect"].get<std::string>() << ": "
      << e["reason"].get<std::string>() << "\n";
  o << "backends:\n";
  for (const auto& [name, b] : j["backends"].items()) {
    o << "  " << name << ": ";
    if (b.contains("unavailable")) {
      o << "unavailable: " << b["unavailable"].get<std::string>() << "\n";
      continue;
    }
    std::string sim;
    for (const json& s : b["simulates"]) sim += (sim.empty() ? "" : ", ") + s.get<std::string>();
    o << "simulates " << (sim.empty() ? "local lighting only" : sim);
    for (const json& d : b["drops"]) o << "; drops " << d["effect"].get<std::string>() << " (" << d["reason"].get<std::string>() << ")";
    o << "; memory about " << mib(b["memory_estimate_bytes"]) << "\n";
  }
  for (const json& w : j["warnings"]) o << "warning: " << w.get<std::string>() << "\n";
  std::cout << o.str();
}

int runInfo(const InfoArgs& a) {
  if (!a.printScene.empty() && a.scenes.size() > 1) throw InputError("--print-scene: takes one scene, got " + std::to_string(a.scenes.size()));
  json all = json::array();
  for (const std::string& f : a.scenes) {
    const Scene scene = loadScene(f, a.flags.importOptions());
    const RenderOptions opt = a.flags.resolve(scene);
    if (!a.printScene.empty()) {
      const std::string text = resolvedSceneJson(scene, opt);
      if (a.printScene == "-") std::cout << text;
      else writeTextAtomic(a.printScene, text);
      continue;
    }
    const json j = describe(f, scene, opt, a.flags);
    if (a.json) all.push_back(j);
    else printText(j);
  }
  if (a.json && a.printScene.empty()) std::cout << (all.size() == 1 ? all[0] : all).dump(1) << "\n";
  return 0;
}

}  // namespace

std::string resolvedSceneJson(const Scene& scene, const RenderOptions& opt) {
  Scene s = scene;  // the flags' overrides, so that the file renders as this call would
  s.image.width = opt.width;
  s.image.height = opt.height;
  s.render.backend = opt.backend;
  s.render.spp = opt.spp;
  s.render.maxDepth = opt.maxDepth;
  s.render.shading = opt.shading;
  s.render.specular = opt.specular;
  s.render.cull = opt.cull;
  s.render.aaFixed = opt.aa == AaPattern::Fixed;
  if (opt.shadingForced)
    for (Material& m : s.materials) m.shading.reset();
  return sceneToJson(s);
}

void registerInfoCommand(CLI::App& app, int& exitCode) {
  auto args = std::make_shared<InfoArgs>();
  auto* cmd = app.add_subcommand("info", "describe scene files (any format): objects, triangles, lights, bounds, "
                                          "memory, effects and what each backend simulates; renders nothing");
  cmd->add_option("scene", args->scenes, "scene file(s): tegel JSON, .gltf .glb .obj .ply .fbx .nff")
      ->required()
      ->check(nonEmpty());
  cmd->add_flag("--json", args->json, "one JSON object (an array for several scenes) on stdout");
  cmd->add_option("--print-scene", args->printScene,
                  "write the resolved scene as tegel JSON to this file ('-': stdout) instead of describing it")
      ->check(nonEmpty());
  args->flags.add(*cmd);
  cmd->callback([args, &exitCode] { exitCode = runGuarded("info", [&] { return runInfo(*args); }); });
}

}  // namespace tegel

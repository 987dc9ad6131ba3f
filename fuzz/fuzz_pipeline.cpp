// The whole pipeline: a fuzzed scene, loaded, then rendered at 16x16 by every backend on one
// thread. The work is capped so that one input stays well under a second: at most 2,000
// triangles and 16 spheres, tessellation 2, spp <= 2, depth <= 3, 4 lights; larger scenes
// are skipped (the scene target covers their loading). Every pixel must come out finite
// (--validate: Renderer checks every buffer and throws on NaN/Inf).
#include "cli/backends.h"
#include "cli/options.h"
#include "core/render.h"
#include "core/scene.h"
#include "fuzz_util.h"

#include <algorithm>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const std::filesystem::path file = tegel::fuzz::scratchDir() / "fuzz.json";
  tegel::Scene scene;
  try {
    scene = tegel::loadSceneFromString(std::string(reinterpret_cast<const char*>(data), size), file);
  } catch (const tegel::InputError&) {
    return 0;
  }
  if (scene.triangleCount() > 2000 || scene.spheres.size() > 16 || scene.lights.size() > 4) return 0;
  tegel::CliRenderFlags flags;
  flags.width = 16;
  flags.height = 16;
  flags.threads = 1;
  flags.tessellation = 2;
  flags.validate = true;
  tegel::RenderOptions opt;
  try {
    opt = flags.resolve(scene);
  } catch (const tegel::InputError&) {
    return 0;
  }
  opt.spp = std::min(opt.spp, 2);
  opt.maxDepth = std::min(opt.maxDepth, 3);
  const tegel::Camera cam = scene.animation.frames > 0 ? scene.cameraAtFrame(scene.animation.frames / 2) : scene.camera;
  for (tegel::BackendKind k : {tegel::BackendKind::Raster, tegel::BackendKind::Ray, tegel::BackendKind::Reference}) {
    opt.backend = k;
    try {
      tegel::Renderer r(scene, opt, tegel::createBackend(k));
      tegel::Framebuffer fb;
      tegel::RenderStats stats;
      r.renderFrame(cam, fb, stats);
    } catch (const tegel::InputError&) {
    }
  }
  return 0;
}

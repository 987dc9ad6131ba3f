// `tegel render SCENE.json -o OUT.png [flags]`: loads, prepares, renders, writes the image
// (temporary file + rename) and the optional stats JSON. Exit 0 ok, 2 bad input, 1 internal.
#include "backends.h"
#include "commands.h"
#include "options.h"

#include "core/files.h"
#include "core/image_io.h"

#include <chrono>
#include <iostream>

namespace tegel {
namespace {

struct RenderArgs {
  std::vector<std::string> scenes;
  std::string output;
  std::string statsPath;
  bool quiet = false;
  CliRenderFlags flags;
};

int runRender(const RenderArgs& a) {
  using Clock = std::chrono::steady_clock;
  if (a.scenes.size() != 1) throw InputError("render: exactly one scene file expected");
  const auto t0 = Clock::now();
  checkOutputPath(a.output);
  Scene scene = loadScene(a.scenes[0]);
  for (const std::string& w : scene.warnings) std::cerr << "tegel render: warning: " << w << "\n";
  const RenderOptions opt = a.flags.resolve(scene);
  const double load = std::chrono::duration<double>(Clock::now() - t0).count();

  Renderer renderer(scene, opt, createBackend(opt.backend));
  for (const auto& d : renderer.baseStats().effects.dropped)
    std::cerr << "tegel render: warning: " << effectName(d.first) << " not simulated: " << d.second << "\n";
  Framebuffer fb;
  RenderStats stats;
  renderer.renderFrame(scene.camera, fb, stats);
  stats.seconds.load = load;

  const auto tw = Clock::now();
  writeImage(a.output, fb);
  stats.seconds.write = std::chrono::duration<double>(Clock::now() - tw).count();
  stats.seconds.total = std::chrono::duration<double>(Clock::now() - t0).count();
  if (!a.statsPath.empty()) writeTextAtomic(a.statsPath, stats.toJson().dump(2) + "\n");
  if (!a.quiet)
    std::cerr << "tegel render: " << a.output << " (" << opt.width << "x" << opt.height << ", "
              << stats.backend << ", " << stats.threads << " threads) in " << stats.seconds.total
              << " s\n";
  return 0;
}

}  // namespace

void registerRenderCommand(CLI::App& app, int& exitCode) {
  auto args = std::make_shared<RenderArgs>();
  auto* cmd = app.add_subcommand("render", "render a scene to an image");
  cmd->add_option("scene", args->scenes, "scene file(s) (JSON, DESIGN.md format)")->required();
  cmd->add_option("-o,--output", args->output, "output image (.png .jpg .ppm sRGB 8-bit; .exr .tif linear)")
      ->required();
  cmd->add_option("--stats", args->statsPath, "write render statistics as JSON");
  cmd->add_flag("-q,--quiet", args->quiet, "no progress or summary on stderr");
  args->flags.add(*cmd);
  cmd->callback([args, &exitCode] { exitCode = runGuarded("render", [&] { return runRender(*args); }); });
}

}  // namespace tegel

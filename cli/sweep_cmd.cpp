// `tegel sweep SCENE.json --out DIR [--axis NAME=V1,V2,...]... [--grid] [--reps N]
// [render flags]`: what accuracy costs in time (cli/sweep.h has the details). Exit 0 ok,
// 2 bad input (unknown axis or value, bad scene or flag), 1 internal error.
#include "commands.h"
#include "distributed.h"
#include "sweep.h"

#include <iostream>

namespace tegel {
namespace {

struct SweepArgs {
  std::vector<std::string> scenes;
  std::string out;
  std::vector<std::string> axes;
  bool grid = false, noPlot = false, noMaps = false, images = false, quiet = false;
  int reps = 3, truthSpp = 256, truthDepth = 16;
  double ppd = kFlipDefaultPpd;
  CliRenderFlags flags;
};

int runSweepCommand(const SweepArgs& a) {
  if (a.scenes.size() != 1) throw InputError("sweep: exactly one scene file expected");
  SweepConfig cfg;
  cfg.scene = a.scenes[0];
  cfg.out = a.out;
  cfg.base = a.flags;
  for (const std::string& spec : a.axes) cfg.axes.push_back(parseAxisSpec(spec));
  cfg.grid = a.grid;
  cfg.reps = a.reps;
  cfg.truthSpp = a.truthSpp;
  cfg.truthDepth = a.truthDepth;
  cfg.ppd = a.ppd;
  cfg.plot = !a.noPlot;
  cfg.maps = !a.noMaps;
  cfg.saveImages = a.images;
  cfg.quiet = a.quiet;
  runSweep(cfg);
  return 0;
}

}  // namespace

void registerSweepCommand(CLI::App& app, int& exitCode) {
  auto args = std::make_shared<SweepArgs>();
  auto* cmd = app.add_subcommand("sweep", "measure time against error (FLIP, PSNR, ...) for the renderer's knobs");
  cmd->add_option("scene", args->scenes, "scene file (JSON)")->required()->check(nonEmpty());
  cmd->add_option("--out", args->out, "output folder (results.csv/json/md, plot.png, maps/, cached truth)")
      ->required()
      ->check(nonEmpty());
  std::string axisNames;
  for (const std::string& n : sweepAxisNames()) axisNames += (axisNames.empty() ? "" : ", ") + n;
  cmd->add_option("--axis", args->axes,
                  "NAME=V1,V2,... (repeatable; NAME alone: default values). Axes: " + axisNames +
                      ". Default: all, one at a time")
      ->allow_extra_args(false);  // one NAME=VALUES per --axis: a scene file after it stays positional
  cmd->add_flag("--grid", args->grid, "cross product of the given axes instead of one axis at a time");
  cmd->add_option("--reps", args->reps, "renders per point; the median time is reported (default 3)");
  cmd->add_option("--truth-spp", args->truthSpp, "ground-truth samples per pixel (default 256)");
  cmd->add_option("--truth-depth", args->truthDepth, "ground-truth max_depth (default 16)");
  cmd->add_option("--ppd", args->ppd, "FLIP pixels per degree (default 67.0206)");
  cmd->add_flag("--no-plot", args->noPlot, "do not run scripts/plot_sweep.py");
  cmd->add_flag("--no-maps", args->noMaps, "do not write the FLIP map of every point");
  cmd->add_flag("--images", args->images, "also write every point's render to images/");
  cmd->add_flag("-q,--quiet", args->quiet, "no progress on stderr");
  args->flags.add(*cmd);
  cmd->callback([args, &exitCode] { exitCode = dist::runRanked("sweep", [&] { return runSweepCommand(*args); }); });
}

}  // namespace tegel

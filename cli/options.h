// Command-line render options shared by `render`, `bench` and `sweep`: flags that override
// the scene's render and image blocks (docs/scene-format.md "Command-line overrides"),
// plus knobs that exist only here.
#pragma once

#include "core/render.h"

#include <CLI/CLI.hpp>
#include <map>
#include <optional>
#include <string>

namespace tegel {

// For ->check() on a path or value flag: an empty value is an error, not "no file" (with
// `--stats "$STATS"` and STATS unset, no statistics were written and the run said nothing).
CLI::Validator nonEmpty();

struct CliRenderFlags {
  std::optional<std::string> backend, shading, specular, math, aa, effects, tileOrder;
  std::optional<int> threads, tile, spp, maxDepth, width, height;
  std::optional<double> minWeight;
  bool noCull = false;
  // The backends' knobs given (--sah-bins 8, --no-hiz), by knob name: the flags come from the
  // registry (cli/backends.h); a knob the chosen backend lacks is ignored.
  std::map<std::string, std::optional<int>> knobs;
  bool validate = false;
  std::optional<std::string> crop, pixel;  // "x,y,w,h" and "x,y"
  std::optional<std::string> camera;        // --camera: an imported file's camera (index or name)

  void add(CLI::App& cmd);  // registers the flags on a subcommand
  ImportOptions importOptions() const { return {camera.value_or("")}; }  // for loadScene
  // Scene defaults with these overrides applied and validated (InputError names the flag).
  RenderOptions resolve(const Scene& scene) const;
};

}  // namespace tegel

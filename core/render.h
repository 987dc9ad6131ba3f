// Frame driver shared by the CLI, benchmarks, the sweep and the tests: resolves options,
// analyses effects, prepares the backend and renders frames through the tile scheduler.
#pragma once

#include "backend.h"

#include <functional>

namespace tegel {

// Scene defaults (render and image blocks), without command-line overrides.
RenderOptions optionsFromScene(const Scene& scene);
// Validates options (sizes, spp, depth, tile, threads): throws InputError naming `where`.
void validateOptions(const RenderOptions& opt, const std::string& where);

struct FrameResult {
  Framebuffer fb;
  std::vector<Counters> tileCounters;  // per tile (grid index order)
};

// Thrown by Renderer::renderFrame with options.validate when a buffer holds NaN/Inf;
// the message names the first bad pixel so it can be re-rendered alone (--pixel x,y).
struct ValidationError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// A prepared render: backend prepared for the scene once; frames rendered on demand.
class Renderer {
 public:
  Renderer(const Scene& scene, const RenderOptions& opt, std::unique_ptr<Backend> backend);
  // Renders one frame with the given camera; fills stats (counters, tiles, render time).
  void renderFrame(const Camera& camera, Framebuffer& fb, RenderStats& stats,
                   const std::function<void()>& onTileDone = {});
  RenderStats& baseStats() { return base_; }
  const RenderOptions& options() const { return opt_; }
  Scheduler& scheduler() { return sched_; }
  Backend& backend() { return *backend_; }

 private:
  const Scene& scene_;
  RenderOptions opt_;
  std::unique_ptr<Backend> backend_;
  Scheduler sched_;
  RenderStats base_;  // prepare-time stats (effects, extras, prepare seconds)
  std::vector<Counters> perTile_;  // per-frame tile counters, kept: a 1080p frame's 300 KB
                                   // would otherwise be mapped and page-faulted every frame
};

}  // namespace tegel

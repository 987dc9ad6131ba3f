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

// Where the tiles of a distributed frame come from and go to (cli/distributed.h): the
// Renderer renders the batches next() hands out, in that order, reports each one, and lets
// finish() fill in what other processes rendered. Every tile is computed by the same code
// from the same inputs wherever it runs, so the assembled frame is bit-identical.
class TileSource {
 public:
  virtual ~TileSource() = default;
  // The frame's tiles (after the crop), before the first next().
  virtual void begin(const TileGrid& grid) = 0;
  // The next batch to render here: positions in grid.tiles; empty when there is none left.
  virtual std::vector<int> next() = 0;
  // A batch was rendered here: its pixels are in fb, its counters in perTile (grid index),
  // `records` its tile records (start relative to the frame's start).
  virtual void rendered(const std::vector<int>& batch, const TileGrid& grid, const Framebuffer& fb,
                        const std::vector<TileRecord>& records, const std::vector<Counters>& perTile) = 0;
  // After the last batch. The process that assembles the frame receives the other tiles
  // into fb, records (appended) and perTile; the others return at once.
  virtual void finish(const TileGrid& grid, Framebuffer& fb, std::vector<TileRecord>& records,
                      std::vector<Counters>& perTile) = 0;
  // Whether this process holds the whole frame after finish() (crop and validation run there).
  virtual bool assembles() const = 0;
};

// A prepared render: backend prepared for the scene once; frames rendered on demand.
class Renderer {
 public:
  Renderer(const Scene& scene, const RenderOptions& opt, std::unique_ptr<Backend> backend);
  // Renders one frame with the given camera; fills stats (counters, tiles, render time).
  // With `source`, only the tiles it hands out are rendered here (distributed rendering).
  void renderFrame(const Camera& camera, Framebuffer& fb, RenderStats& stats,
                   const std::function<void()>& onTileDone = {}, TileSource* source = nullptr);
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

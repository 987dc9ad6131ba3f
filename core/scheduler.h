// Tile scheduler: splits the frame into tiles (default 32x32) and renders them in parallel
// in a oneTBB task arena of `threads` workers (the only oneTBB user besides parallel
// builds). Records each tile's time and the worker that rendered it. Results never depend
// on which thread rendered a tile: each tile writes only its own pixels and counters are
// merged in tile order afterwards.
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include "scene.h"

namespace tegel {

struct Tile {
  int index = 0;  // row-major index in the grid
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;  // pixel rectangle [x0, x1) x [y0, y1)
};

struct TileRecord {
  int index, x0, y0, x1, y1;
  int thread;        // arena slot that rendered the tile
  double start;      // seconds since the frame started
  double seconds;    // time spent in the tile
  int rank = 0;      // the process that rendered it (distributed rendering; 0 otherwise)
};

struct TileGrid {
  int width = 0, height = 0, tileSize = 32;
  int cols = 0, rows = 0;
  std::vector<Tile> tiles;  // in scheduling order (row-major or Morton)
  static TileGrid make(int width, int height, int tileSize, TileOrder order = TileOrder::RowMajor);
};

// Number of hardware threads available to this process.
int hardwareThreads();

// Sets flush-to-zero and denormals-are-zero on the calling thread (see docs/hard-cases.md H16).
void setFlushToZero();

class Scheduler {
 public:
  explicit Scheduler(int threads);  // threads <= 0: all cores
  int threads() const { return threads_; }
  // Calls fn(tile, workerSlot) for every tile, in parallel. Returns one record per tile, in
  // grid index order. `onTileDone` (optional) is called after each tile (progress bars).
  std::vector<TileRecord> run(const TileGrid& grid, const std::function<void(const Tile&, int)>& fn,
                              const std::function<void()>& onTileDone = {});
  // Runs fn(i) for i in [0, n) in parallel inside the same arena (vertex stages, binning).
  void parallelFor(size_t n, size_t grain, const std::function<void(size_t, size_t)>& fn);

 private:
  int threads_;
  struct Impl;
  std::shared_ptr<Impl> impl_;
};

}  // namespace tegel

#include "scheduler.h"

#include "tsan.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <thread>
#if defined(__SSE__)
#include <xmmintrin.h>
#endif

namespace tegel {

static uint32_t mortonKey(uint32_t x, uint32_t y) {
  auto spread = [](uint32_t v) {
    v &= 0xffff;
    v = (v | (v << 8)) & 0x00ff00ff;
    v = (v | (v << 4)) & 0x0f0f0f0f;
    v = (v | (v << 2)) & 0x33333333;
    v = (v | (v << 1)) & 0x55555555;
    return v;
  };
  return spread(x) | (spread(y) << 1);
}

TileGrid TileGrid::make(int width, int height, int tileSize, TileOrder order) {
  TileGrid g;
  g.width = width;
  g.height = height;
  g.tileSize = std::max(1, tileSize);
  g.cols = (width + g.tileSize - 1) / g.tileSize;
  g.rows = (height + g.tileSize - 1) / g.tileSize;
  for (int ty = 0; ty < g.rows; ++ty)
    for (int tx = 0; tx < g.cols; ++tx) {
      Tile t;
      t.index = ty * g.cols + tx;
      t.x0 = tx * g.tileSize;
      t.y0 = ty * g.tileSize;
      t.x1 = std::min(width, t.x0 + g.tileSize);
      t.y1 = std::min(height, t.y0 + g.tileSize);
      g.tiles.push_back(t);
    }
  if (order == TileOrder::Morton) {
    std::stable_sort(g.tiles.begin(), g.tiles.end(), [&](const Tile& a, const Tile& b) {
      return mortonKey(a.x0 / g.tileSize, a.y0 / g.tileSize) <
             mortonKey(b.x0 / g.tileSize, b.y0 / g.tileSize);
    });
  }
  return g;
}

int hardwareThreads() { return std::max(1u, std::thread::hardware_concurrency()); }

void setFlushToZero() {
#if defined(__SSE__)
  _mm_setcsr(_mm_getcsr() | 0x8040);  // FTZ (bit 15) | DAZ (bit 6)
#endif
}

struct Scheduler::Impl {
  tbb::task_arena arena;
  char fork = 0, join = 0;  // TSan sync addresses (core/tsan.h): spawn and join of the tasks
  explicit Impl(int n) : arena(n) {}
};

Scheduler::Scheduler(int threads)
    : threads_(threads <= 0 ? hardwareThreads() : threads), impl_(std::make_shared<Impl>(threads_)) {}

std::vector<TileRecord> Scheduler::run(const TileGrid& grid,
                                       const std::function<void(const Tile&, int)>& fn,
                                       const std::function<void()>& onTileDone) {
  using Clock = std::chrono::steady_clock;
  // indexed by grid index; a filtered grid (crop) leaves gaps that are removed below
  std::vector<TileRecord> records(size_t(grid.cols) * grid.rows, TileRecord{-1, 0, 0, 0, 0, 0, 0, 0});
  const auto t0 = Clock::now();
  // Tasks of up to 16 tiles: at least 32 tasks per thread, so the work still balances, but
  // not one task per tile, whose spawn, steal and clock reads cost about as much as an empty
  // raster tile (they were a third of a depth-only frame with nothing on screen).
  const size_t grain =
      std::clamp<size_t>(grid.tiles.size() / (size_t(std::max(1, threads_)) * 32), 1, 16);
  TEGEL_TSAN_RELEASE(&impl_->fork);
  impl_->arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<size_t>(0, grid.tiles.size(), grain),
                      [&](const tbb::blocked_range<size_t>& r) {
                        TEGEL_TSAN_ACQUIRE(&impl_->fork);
                        setFlushToZero();
                        const int slot = std::max(0, tbb::this_task_arena::current_thread_index());
                        // one clock read per tile: a tile starts when the one before it ended
                        auto a = Clock::now();
                        for (size_t i = r.begin(); i != r.end(); ++i) {
                          const Tile& t = grid.tiles[i];
                          fn(t, slot);
                          const auto b = Clock::now();
                          TileRecord& rec = records[t.index];
                          rec = {t.index, t.x0, t.y0, t.x1, t.y1, slot,
                                 std::chrono::duration<double>(a - t0).count(),
                                 std::chrono::duration<double>(b - a).count()};
                          if (onTileDone) {
                            onTileDone();
                            a = Clock::now();
                          } else {
                            a = b;
                          }
                        }
                        TEGEL_TSAN_RELEASE(&impl_->join);
                      },
                      tbb::simple_partitioner());
  });
  TEGEL_TSAN_ACQUIRE(&impl_->join);
  std::erase_if(records, [](const TileRecord& r) { return r.index < 0; });
  return records;
}

void Scheduler::parallelFor(size_t n, size_t grain, const std::function<void(size_t, size_t)>& fn) {
  TEGEL_TSAN_RELEASE(&impl_->fork);
  impl_->arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<size_t>(0, n, std::max<size_t>(1, grain)),
                      [&](const tbb::blocked_range<size_t>& r) {
                        TEGEL_TSAN_ACQUIRE(&impl_->fork);
                        setFlushToZero();
                        fn(r.begin(), r.end());
                        TEGEL_TSAN_RELEASE(&impl_->join);
                      },
                      tbb::simple_partitioner());
  });
  TEGEL_TSAN_ACQUIRE(&impl_->join);
}

}  // namespace tegel

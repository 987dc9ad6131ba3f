// Huge-page allocation (see memory.h).
#include "core/memory.h"

#include <algorithm>
#include <cstdlib>
#include <mutex>
#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace tegel {

namespace {
// Blocks of 2 MiB and more that were freed, kept for the next build (up to kHugeCacheBytes
// in all): a rebuild (a new frame, a benchmark repetition) then finds its huge pages
// already faulted in instead of zeroing them again.
constexpr size_t kHuge = size_t(2) << 20;
constexpr size_t kHugeCacheBytes = size_t(512) << 20;
struct HugeBlocks {
  std::mutex mutex;
  std::vector<std::pair<void*, size_t>> live, cached;  // (pointer, size)
  size_t cachedBytes = 0;
};
HugeBlocks& hugeBlocks() {
  static HugeBlocks* b = new HugeBlocks;  // never destroyed: frees may run at exit
  return *b;
}
}  // namespace

void* hugePageAlloc(size_t bytes) {
  if (bytes < kHuge) {  // cache-line aligned (over-aligned records such as alignas(64) BVH nodes)
    void* p = std::aligned_alloc(64, (std::max<size_t>(bytes, 1) + 63) / 64 * 64);
    if (!p) throw std::bad_alloc();
    return p;
  }
  const size_t size = (bytes + kHuge - 1) / kHuge * kHuge;
  HugeBlocks& hb = hugeBlocks();
  {
    std::lock_guard<std::mutex> lock(hb.mutex);
    for (size_t i = 0; i < hb.cached.size(); ++i)
      if (hb.cached[i].second == size) {
        void* p = hb.cached[i].first;
        hb.cachedBytes -= size;
        hb.cached.erase(hb.cached.begin() + std::ptrdiff_t(i));
        hb.live.emplace_back(p, size);
        return p;
      }
  }
  void* p = std::aligned_alloc(kHuge, size);
  if (!p) throw std::bad_alloc();
#if defined(__linux__)
  madvise(p, size, MADV_HUGEPAGE);  // advice only: failure just means small pages
#endif
  std::lock_guard<std::mutex> lock(hb.mutex);
  hb.live.emplace_back(p, size);
  return p;
}

void hugePageFree(void* p) noexcept {
  if (!p) return;
  HugeBlocks& hb = hugeBlocks();
  {
    std::lock_guard<std::mutex> lock(hb.mutex);
    for (size_t i = 0; i < hb.live.size(); ++i)
      if (hb.live[i].first == p) {
        const size_t size = hb.live[i].second;
        hb.live.erase(hb.live.begin() + std::ptrdiff_t(i));
        if (hb.cachedBytes + size > kHugeCacheBytes) break;  // too much cached: give it back
        hb.cached.emplace_back(p, size);
        hb.cachedBytes += size;
        return;
      }
  }
  std::free(p);
}

}  // namespace tegel

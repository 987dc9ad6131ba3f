// Memory for big, short-lived-per-frame arrays (BVH arrays, raster bins, framebuffer
// planes): blocks of 2 MiB and more are 2 MiB aligned and advised for transparent huge
// pages (as Embree's os_malloc does). A build of a 1M-triangle scene then takes a few
// hundred page faults instead of tens of thousands (each one costly under
// virtualisation), and a 1080p depth plane spans 4 TLB entries instead of 2025: a tile
// writes 32 rows 7.5 KB apart, one 4 KiB page every other row, so with small pages the
// depth-only output of a frame costs about as many TLB misses as it has rows per tile.
// Smaller blocks are cache-line (64-byte) aligned.
#pragma once

#include <cstddef>
#include <new>
#include <utility>
#include <vector>

namespace tegel {

void* hugePageAlloc(size_t bytes);
void hugePageFree(void* p) noexcept;

// std::allocator on hugePageAlloc; elements are default-initialised (no zero fill of arrays
// that are overwritten anyway: construct() without arguments leaves trivial types as they are).
template <class T>
struct HugePageAllocator {
  using value_type = T;
  HugePageAllocator() = default;
  template <class U>
  HugePageAllocator(const HugePageAllocator<U>&) noexcept {}
  T* allocate(size_t n) { return static_cast<T*>(hugePageAlloc(n * sizeof(T))); }
  void deallocate(T* p, size_t) noexcept { hugePageFree(p); }
  template <class U, class... A>
  void construct(U* p, A&&... a) {
    if constexpr (sizeof...(A) == 0) ::new (static_cast<void*>(p)) U;
    else ::new (static_cast<void*>(p)) U(std::forward<A>(a)...);
  }
  template <class U>
  bool operator==(const HugePageAllocator<U>&) const noexcept { return true; }
};

template <class T>
using HugeVector = std::vector<T, HugePageAllocator<T>>;

}  // namespace tegel

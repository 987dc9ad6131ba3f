// tegel: tile-based multithreaded CPU renderer. Thin main: subcommands live in cli/*_cmd.cpp.
#include "commands.h"
#include "distributed.h"

#include <cstdlib>
#include <cstring>
#include <new>
#include <sstream>
#include <sys/mman.h>

// Transparent huge pages for large C++ allocations of this program. A render touches most
// of its memory exactly once (mesh arrays, the BVH, the vertex stage, bins, the
// framebuffer), so first-touch page faults are a large part of a single `tegel render`
// (on a virtual machine a 4 KiB fault costs microseconds, and a 1080p render of a
// 1.3M-triangle mesh takes about 10^5 of them). Allocations of 2 MiB and more are advised MADV_HUGEPAGE
// (the kernel's THP "madvise" mode, the Debian default) before their first touch, so they
// fault in 2 MiB pages. The memory still comes from malloc and goes back with free (the
// default operator delete), only the advice is added. TEGEL_HUGEPAGES=0 turns it off.
// (glibc's own tunable glibc.malloc.hugetlb=1 does the same for every allocation, but is
// read at process start only; re-executing with it set would pay the dynamic loading a
// second time.)
namespace {
const bool kHugePages = [] {
  const char* v = std::getenv("TEGEL_HUGEPAGES");
  return !(v && std::strcmp(v, "0") == 0);
}();
constexpr size_t kHugeFrom = size_t(2) << 20;
constexpr uintptr_t kHugePage = uintptr_t(2) << 20;

void* allocate(size_t n) {
  void* p = std::malloc(n ? n : 1);
  if (!p) throw std::bad_alloc();
  if (n >= kHugeFrom && kHugePages) {
    const uintptr_t lo = (reinterpret_cast<uintptr_t>(p) + kHugePage - 1) & ~(kHugePage - 1);
    const uintptr_t hi = (reinterpret_cast<uintptr_t>(p) + n) & ~(kHugePage - 1);
    if (hi > lo) madvise(reinterpret_cast<void*>(lo), hi - lo, MADV_HUGEPAGE);  // advice only
  }
  return p;
}
}  // namespace

// Not under AddressSanitizer: its own operator new and this operator delete met on the same
// block (alloc-dealloc-mismatch in every test that runs the binary); it needs its allocator.
#ifndef __SANITIZE_ADDRESS__
void* operator new(size_t n) { return allocate(n); }
void* operator new[](size_t n) { return allocate(n); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, size_t) noexcept { std::free(p); }
void operator delete[](void* p, size_t) noexcept { std::free(p); }
#endif

int main(int argc, char** argv) {
  tegel::dist::init(argc, argv);  // only under mpirun / srun (cli/distributed.h)
  CLI::App app{"tegel: tile-based multithreaded CPU renderer (raster, ray, reference backends)"};
  app.require_subcommand(1);
  int exitCode = 0;
  tegel::registerRenderCommand(app, exitCode);
  tegel::registerBenchCommand(app, exitCode);
  tegel::registerSweepCommand(app, exitCode);
  tegel::registerCompareCommand(app, exitCode);
  tegel::registerInfoCommand(app, exitCode);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // every rank parses the same command line: rank 0 alone says what is wrong (or --help)
    std::ostringstream none;
    const int rc = tegel::dist::rank() == 0 ? app.exit(e) : app.exit(e, none, none);
    tegel::dist::agreedExit();
    return tegel::dist::finish(rc == 0 ? 0 : 2);
  }
  return tegel::dist::finish(exitCode);
}

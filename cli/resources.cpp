#include "resources.h"

#include "backends.h"

#include "core/types.h"

#include <sys/resource.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

namespace tegel {
namespace {

// Measured peaks (GNU time %M), 2-vCPU VM, Release build:
//  - per pixel: 4096x4096 quick.json, --crop 0,0,32,32 (every buffer allocated, little
//    rendered), PNG: 1.04 GB for 16.8M pixels with any backend and spp 1 or 64, about 62 B a
//    pixel: the framebuffer (rgb, depth, cost: 20 B), its float copy for the writer (12 B),
//    the 8-bit image and OpenImageIO's own buffers. 64 B is used.
//  - per triangle: one terrain of size 1024 (2.1M triangles) at 64x64: raster 480 MB,
//    reference 580 MB, ray 670 MB, i.e. about 230, 275 and 320 B a triangle (the loader's
//    mesh with its normals plus the backend's copy: vertex stage or BVH).
constexpr uint64_t kBytesPerPixel = 64;
uint64_t bytesPerTriangle(const std::string& backend) {
  if (backend == "raster") return 240;
  if (backend == "reference") return 280;
  return 330;  // ray, and the most of the three for any other backend
}
constexpr uint64_t kBase = uint64_t(64) << 20;  // program, TBB, OpenImageIO, assimp

uint64_t parseBytes(const std::string& s) {
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (end == s.c_str() || !(v >= 0)) return 0;
  double m = 1;
  if (*end == 'k' || *end == 'K') m = 1024.0;
  else if (*end == 'm' || *end == 'M') m = 1024.0 * 1024;
  else if (*end == 'g' || *end == 'G') m = 1024.0 * 1024 * 1024;
  return uint64_t(v * m);
}

uint64_t readNumberFile(const char* path) {
  std::ifstream f(path);
  std::string s;
  if (!(f >> s) || s == "max") return 0;
  return std::strtoull(s.c_str(), nullptr, 10);
}

std::string gib(uint64_t b) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f GiB", double(b) / double(uint64_t(1) << 30));
  return buf;
}

}  // namespace

MemoryEstimate estimateRenderMemory(const Scene& scene, const RenderOptions& opt) {
  MemoryEstimate e;
  e.pixels = uint64_t(opt.width) * uint64_t(opt.height) * kBytesPerPixel;
  uint64_t triangles = scene.triangleCount();
  if (opt.backend == "raster") {  // spheres are tessellated: 20 * 4^level triangles
    const BackendEntry* raster = findBackend("raster");
    const int tess = raster ? raster->knobValue(opt.knobs, "tessellation") : -1;
    for (const Sphere& s : scene.spheres) {
      const int level = tess >= 0 ? tess : s.tessellation;
      triangles += uint64_t(20) << (2 * std::clamp(level, 0, 12));
    }
  }
  e.geometry = triangles * bytesPerTriangle(opt.backend);
  e.base = kBase;
  return e;
}

uint64_t availableMemory() {
  if (const char* v = std::getenv("TEGEL_MEMORY_LIMIT"); v && *v) return parseBytes(v);
  uint64_t avail = 0;
  {
    std::ifstream f("/proc/meminfo");
    std::string key;
    uint64_t kb = 0;
    std::string unit;
    while (f >> key >> kb >> unit)
      if (key == "MemAvailable:") {
        avail = kb * 1024;
        break;
      }
  }
  auto least = [&avail](uint64_t v) {
    if (v > 0 && (avail == 0 || v < avail)) avail = v;
  };
  if (const uint64_t max = readNumberFile("/sys/fs/cgroup/memory.max"); max > 0) {
    const uint64_t cur = readNumberFile("/sys/fs/cgroup/memory.current");
    least(max > cur ? max - cur : 1);
  }
  rlimit r{};
  if (::getrlimit(RLIMIT_AS, &r) == 0 && r.rlim_cur != RLIM_INFINITY) least(uint64_t(r.rlim_cur));
  return avail;
}

void checkRenderMemory(const Scene& scene, const RenderOptions& opt, const std::string& what) {
  const uint64_t avail = availableMemory();
  if (avail == 0) return;  // unknown: nothing to compare with
  const MemoryEstimate e = estimateRenderMemory(scene, opt);
  if (e.total() <= avail) return;
  throw InputError(what + ": the render would need about " + gib(e.total()) + " of memory (" + std::to_string(opt.width) +
                   "x" + std::to_string(opt.height) + " pixels: " + gib(e.pixels) + ", geometry: " + gib(e.geometry) +
                   "), more than the " + gib(avail) + " available; lower --width/--height or split the scene");
}

}  // namespace tegel

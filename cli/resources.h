// Memory a render will need, estimated before anything is allocated, against what the
// machine can give: a render that cannot fit is an InputError with the estimate (exit 2),
// not an OOM kill half way through a farm job (docs/reliability.md).
#pragma once

#include "core/backend.h"
#include "core/scene.h"

#include <cstdint>
#include <string>

namespace tegel {

struct MemoryEstimate {
  uint64_t pixels = 0, geometry = 0, base = 0;
  uint64_t total() const { return pixels + geometry + base; }
};

// Peak resident bytes of `tegel render` for this scene and options. The constants are
// measured peaks (see resources.cpp); the sample count changes time, not memory.
MemoryEstimate estimateRenderMemory(const Scene& scene, const RenderOptions& opt);

// Bytes this process can still get: the least of MemAvailable (/proc/meminfo), the cgroup
// v2 limit less its usage, and RLIMIT_AS; TEGEL_MEMORY_LIMIT (bytes, or with a K, M or G
// suffix) replaces them (a test can model a small machine). 0 when unknown.
uint64_t availableMemory();

// InputError "<what>: the render needs about X GiB (...), more than the Y GiB available"
// when the estimate exceeds availableMemory().
void checkRenderMemory(const Scene& scene, const RenderOptions& opt, const std::string& what);

}  // namespace tegel

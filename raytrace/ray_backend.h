// The packet ray tracer backend (`--backend ray`): wide SAH BVH, SIMD packets, Whitted.
#pragma once

#include "core/backend.h"

namespace tegel {
std::unique_ptr<Backend> createRayBackend();
}  // namespace tegel

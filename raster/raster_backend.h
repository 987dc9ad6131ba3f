// The hierarchical z-buffer rasterizer backend (`--backend raster`).
#pragma once

#include "core/backend.h"

namespace tegel {
std::unique_ptr<Backend> createRasterBackend();
}  // namespace tegel

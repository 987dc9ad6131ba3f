// Placeholder until the raster backend lands (its issue owns this file).
#include "raster/raster_backend.h"

namespace tegel {
std::unique_ptr<Backend> createRasterBackend() { throw InputError("backend 'raster' is not available yet"); }
}  // namespace tegel

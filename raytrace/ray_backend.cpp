// Placeholder until the ray backend lands (its issue owns this file).
#include "raytrace/ray_backend.h"

namespace tegel {
std::unique_ptr<Backend> createRayBackend() { throw InputError("backend 'ray' is not available yet"); }
}  // namespace tegel

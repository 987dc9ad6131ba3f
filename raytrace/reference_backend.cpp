// Placeholder until the reference backend lands (its issue owns this file).
#include "raytrace/reference_backend.h"

namespace tegel {
std::unique_ptr<Backend> createReferenceBackend() { throw InputError("backend 'reference' is not available yet"); }
}  // namespace tegel

#include "backends.h"

#include "raster/raster_backend.h"
#include "raytrace/ray_backend.h"
#include "raytrace/reference_backend.h"

namespace tegel {

std::unique_ptr<Backend> createBackend(BackendKind kind) {
  switch (kind) {
    case BackendKind::Raster: return createRasterBackend();
    case BackendKind::Ray: return createRayBackend();
    case BackendKind::Reference: return createReferenceBackend();
  }
  return createReferenceBackend();
}

}  // namespace tegel

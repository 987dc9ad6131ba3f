// The reference backend (`--backend reference`): a plain scalar double-precision recursive
// ray tracer implementing every effect of the scene format; the ground truth that the
// fast backends are measured against. Correctness beats speed here.
#pragma once

#include "core/backend.h"

namespace tegel {
std::unique_ptr<Backend> createReferenceBackend();
}  // namespace tegel

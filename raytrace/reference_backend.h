// The reference backend (`--backend reference`): a plain scalar double-precision recursive
// ray tracer implementing every effect of the scene format; the ground truth that the
// fast backends are measured against. Correctness beats speed here.
#pragma once

#include "core/backend.h"

namespace tegel {

// The reference tracer's own settings (command-line knobs, cli/backends.cpp).
struct ReferenceConfig {
  bool terminatorFix = true;  // shadow-terminator offset (Hanika 2021); --no-terminator-fix
};

std::unique_ptr<Backend> createReferenceBackend(const ReferenceConfig& config = {});
}  // namespace tegel

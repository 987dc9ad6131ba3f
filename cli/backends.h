// Backend factory: the one place that knows every backend (core knows none).
#pragma once

#include "core/backend.h"

#include <memory>

namespace tegel {
std::unique_ptr<Backend> createBackend(BackendKind kind);
}  // namespace tegel

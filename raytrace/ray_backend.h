// The packet ray tracer backend (`--backend ray`): wide SAH BVH, SIMD packets, Whitted.
#pragma once

#include "core/backend.h"

namespace tegel {

// The ray tracer's own settings (command-line knobs, cli/backends.cpp).
struct RayConfig {
  int sahBins = 16;           // --sah-bins: BVH build quality, 2..256
  bool terminatorFix = true;  // shadow-terminator offset (Hanika 2021); --no-terminator-fix
};

// The ray tracer's counters in Counters::backend (rayCounterGroup names them in --stats):
// per ray kind, the rays traced as packets and as single rays (traverse.h).
enum RayCounter : size_t {
  kPrimaryPacket, kPrimarySingle, kShadowPacket, kShadowSingle, kSecondaryPacket, kSecondarySingle,
  kRayCounterCount
};
static_assert(kRayCounterCount <= kBackendCounterSlots);
const CounterGroup& rayCounterGroup();

std::unique_ptr<Backend> createRayBackend(const RayConfig& config = {});
}  // namespace tegel

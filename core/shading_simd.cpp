// SIMD lighting kernel (temporary scalar stand-in until the Highway kernel lands).
#include "shading.h"

namespace tegel {

void shadeBatch(const ShadingSetup& setup, const SampleBatch& b, uint32_t effects) {
  for (size_t i = 0; i < b.count; ++i) {
    uint32_t mask = ((effects & kShadows) && b.lightMask) ? b.lightMask[i] : ~0u;
    Vec3 c = shadeReference(setup, Vec3(b.px[i], b.py[i], b.pz[i]), Vec3(b.nx[i], b.ny[i], b.nz[i]),
                            Vec3(b.ex[i], b.ey[i], b.ez[i]), b.material[i], mask);
    b.outR[i] = float(c.x);
    b.outG[i] = float(c.y);
    b.outB[i] = float(c.z);
  }
}

std::vector<std::string> simdTargets() { return {"SCALAR"}; }
bool forceSimdTarget(const std::string& name) { return name.empty() || name == "SCALAR"; }
std::string currentSimdTarget() { return "SCALAR"; }
int simdLanes() { return 1; }

}  // namespace tegel

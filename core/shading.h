// Lighting model of docs/scene-format.md (ambient, Lambert, Phong and Blinn-Phong specular, point and
// directional lights, checker diffuse), in two implementations:
//  - shadeReference: scalar, double precision, obviously correct (the ground truth);
//  - shadeBatch: the SIMD kernel (Google Highway, runtime dispatch AVX-512/AVX2/SSE4/scalar)
//    over a structure-of-arrays batch of surface samples, instantiated per effect set
//    (template flags, no per-sample branches on effects).
// Conventions shared by both: positions are in "shading space" = world minus `origin`
// (backends render camera-relative with origin = eye); n need not be unit and is flipped
// toward e (two-sided lighting); e points from the surface toward the eye and need not be
// unit; the specular term is zero where n.l <= 0; light l contributes only where bit l of
// the sample's light mask is set (the mask is read only when the kShadows effect is on).
#pragma once

#include "effects.h"
#include "scene.h"

#include <string>
#include <vector>

namespace tegel {

constexpr int kMaxLights = 32;     // light visibility travels as a 32-bit mask per sample
constexpr size_t kMaxLanes = 16;   // batch arrays are padded to a multiple of this

struct ShadingLight {
  bool point = true;
  Vec3 position{0, 0, 0};  // point: in shading space
  Vec3 toLight{0, 1, 0};   // directional: unit direction toward the light (= -direction)
  Vec3 color{1, 1, 1};     // cl = colour * intensity
};

// Per-frame lighting data: materials and lights, as doubles (reference) and float SoA
// (kernel). Build once per frame, read-only while tiles render.
struct ShadingSetup {
  SpecularModel specular = SpecularModel::Blinn;
  MathMode math = MathMode::Exact;
  Vec3 origin{0, 0, 0};  // world = shading space + origin (checker is defined in world x/z)
  std::vector<Material> materials;  // with `ambient` resolved (scene ambient if unset)
  std::vector<ShadingLight> lights;

  // float SoA copies for the SIMD kernel (one entry per material / light)
  std::vector<float> kdR, kdG, kdB, ksR, ksG, ksB, shininess, ambient;
  std::vector<float> chkAR, chkAG, chkAB, chkBR, chkBG, chkBB, chkInvScale, hasChecker;
  std::vector<float> lPX, lPY, lPZ, lDX, lDY, lDZ, lR, lG, lB, lIsPoint;
  // Checker in shading space without losing float precision to a large origin: per
  // material, origin/scale = integer + fraction; the kernel evaluates
  // floor(p.x*inv + chkOffX) + floor(p.z*inv + chkOffZ) + chkParity (the integer parts,
  // reduced mod 2), so only small numbers reach float.
  std::vector<float> chkOffX, chkOffZ;
  std::vector<int32_t> chkParity;

  // Per scene material: the first of its two checker cell colours as plain materials
  // (appended after the scene's materials: a, then b), or UINT32_MAX without a checker.
  std::vector<uint32_t> solidBase;
  // The material to shade a point of world position pWorld with when its checker cell is
  // decided in double precision by the caller (flat centroids and Gouraud vertices: the
  // cells of a large triangle's far vertices are below float resolution in shading space):
  // the plain variant of the cell's colour; `material` itself where it has no checker.
  uint32_t solidVariant(uint32_t material, const Vec3& pWorld) const;

  static ShadingSetup make(const Scene& scene, SpecularModel spec, MathMode math, const Vec3& origin);
};

// Checker cell parity at a world-space point (0: colour a, 1: colour b).
int checkerParity(const Checker& c, const Vec3& pWorld);
// Diffuse colour of a material at a world-space point (checker in world x/z).
Vec3 diffuseAt(const Material& m, const Vec3& pWorld);

// Double-precision reference for one sample. p in shading space; see conventions above.
Vec3 shadeReference(const ShadingSetup& s, const Vec3& p, const Vec3& n, const Vec3& e,
                    uint32_t material, uint32_t lightMask = ~0u);

// SoA batch; every array has at least round_up(count, kMaxLanes) entries.
struct SampleBatch {
  size_t count = 0;
  const float *px = nullptr, *py = nullptr, *pz = nullptr;
  const float *nx = nullptr, *ny = nullptr, *nz = nullptr;
  const float *ex = nullptr, *ey = nullptr, *ez = nullptr;
  const uint32_t* material = nullptr;
  const uint32_t* lightMask = nullptr;  // read only with kShadows; nullptr = all lights visible
  float *outR = nullptr, *outG = nullptr, *outB = nullptr;
};

// Shades a batch with the kernel instantiated for `effects` (only kSpecular, kChecker and
// kShadows matter here) and setup.specular / setup.math.
void shadeBatch(const ShadingSetup& setup, const SampleBatch& batch, uint32_t effects);

// Owning SoA storage for a batch (per-thread scratch; reuse it, do not allocate per pixel).
struct SampleBuffer {
  std::vector<float> px, py, pz, nx, ny, nz, ex, ey, ez, outR, outG, outB;
  std::vector<uint32_t> material, lightMask;
  size_t count = 0;
  void reserve(size_t n);  // rounds up to kMaxLanes; keeps contents
  void clear() { count = 0; }
  SampleBatch batch();
};

// SIMD targets Highway can run on this CPU (names such as "AVX3", "AVX2", "SSE4",
// "EMU128"/"SCALAR"), best first, and a switch that restricts dispatch to one of them
// (for tests and benchmarks of every width). Returns false if the name is unknown.
std::vector<std::string> simdTargets();
bool forceSimdTarget(const std::string& name);  // "" restores the best target
std::string currentSimdTarget();
int simdLanes();  // float lanes of the current target

}  // namespace tegel

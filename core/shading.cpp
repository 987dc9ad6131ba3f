// Lighting model of docs/scene-format.md: per-frame setup (materials, lights in shading space, float
// SoA copies for the SIMD kernel), the checker diffuse colour, the scalar double-precision
// reference and the SoA sample buffer. The SIMD kernel itself is in shading_simd.cpp.
#include "shading.h"

#include <algorithm>
#include <cmath>

namespace tegel {

namespace {

size_t roundUpLanes(size_t n) { return (n + kMaxLanes - 1) / kMaxLanes * kMaxLanes; }

// Parity (0 or 1) of an integer-valued double, correct for negative values.
int parityOf(double cell) { return static_cast<int>(cell - 2.0 * std::floor(cell * 0.5)); }

}  // namespace

ShadingSetup ShadingSetup::make(const Scene& scene, SpecularModel spec, MathMode math,
                                const Vec3& origin) {
  ShadingSetup s;
  s.specular = spec;
  s.math = math;
  s.origin = origin;

  // materials, ambient resolved
  s.materials = scene.materials;
  for (Material& m : s.materials)
    if (!m.ambient) m.ambient = scene.ambient;
  if (s.materials.empty()) {  // a scene without materials still shades (default grey)
    Material m;
    m.name = "default";
    m.ambient = scene.ambient;
    s.materials.push_back(m);
  }
  // each checker material's two cell colours as plain materials (solidVariant)
  const size_t nScene = s.materials.size();
  s.solidBase.assign(nScene, UINT32_MAX);
  for (size_t i = 0; i < nScene; ++i) {
    if (!s.materials[i].checker) continue;
    s.solidBase[i] = uint32_t(s.materials.size());
    for (int parity = 0; parity < 2; ++parity) {
      Material m = s.materials[i];
      m.diffuse = parity == 0 ? m.checker->a : m.checker->b;
      m.checker.reset();
      m.name += parity == 0 ? " (checker a)" : " (checker b)";
      s.materials.push_back(m);
    }
  }

  // lights in shading space (positions relative to origin)
  for (const Light& l : scene.lights) {
    ShadingLight sl;
    sl.point = l.type == Light::Type::Point;
    sl.position = l.position - origin;
    double len = glm::length(l.direction);
    sl.toLight = len > 0 ? -l.direction / len : Vec3(0, 1, 0);
    sl.color = l.color;
    s.lights.push_back(sl);
  }
  if (s.lights.size() > size_t(kMaxLights))
    throw InputError(scene.file.string() + ": lights: at most " + std::to_string(kMaxLights) +
                     " lights are supported (got " + std::to_string(s.lights.size()) + ")");

  // float SoA copies, padded to kMaxLanes so that no gather index can run off the end
  const size_t nm = s.materials.size();
  for (auto* v : {&s.kdR, &s.kdG, &s.kdB, &s.ksR, &s.ksG, &s.ksB, &s.shininess, &s.ambient,
                  &s.chkAR, &s.chkAG, &s.chkAB, &s.chkBR, &s.chkBG, &s.chkBB, &s.chkInvScale,
                  &s.hasChecker, &s.chkOffX, &s.chkOffZ})
    v->assign(roundUpLanes(nm), 0.0f);
  s.chkParity.assign(roundUpLanes(nm), 0);
  for (size_t i = 0; i < nm; ++i) {
    const Material& m = s.materials[i];
    s.kdR[i] = float(m.diffuse.x);
    s.kdG[i] = float(m.diffuse.y);
    s.kdB[i] = float(m.diffuse.z);
    s.ksR[i] = float(m.specular.x);
    s.ksG[i] = float(m.specular.y);
    s.ksB[i] = float(m.specular.z);
    s.shininess[i] = float(m.shininess);
    s.ambient[i] = float(*m.ambient);
    if (m.checker) {
      const Checker& c = *m.checker;
      s.chkAR[i] = float(c.a.x);
      s.chkAG[i] = float(c.a.y);
      s.chkAB[i] = float(c.a.z);
      s.chkBR[i] = float(c.b.x);
      s.chkBG[i] = float(c.b.y);
      s.chkBB[i] = float(c.b.z);
      s.chkInvScale[i] = float(1.0 / c.scale);
      s.hasChecker[i] = 1.0f;
      // origin/scale = integer + fraction in [0, 1)
      double ox = origin.x / c.scale, oz = origin.z / c.scale;
      double ix = std::floor(ox), iz = std::floor(oz);
      s.chkOffX[i] = float(ox - ix);
      s.chkOffZ[i] = float(oz - iz);
      // a fraction just below 1 rounds to 1.0f: that is the next integer (else every cell
      // of the material would take the other colour)
      if (s.chkOffX[i] >= 1.0f) s.chkOffX[i] = 0.0f, ix += 1;
      if (s.chkOffZ[i] >= 1.0f) s.chkOffZ[i] = 0.0f, iz += 1;
      s.chkParity[i] = (parityOf(ix) + parityOf(iz)) & 1;
    }
  }
  const size_t nl = s.lights.size();
  for (auto* v : {&s.lPX, &s.lPY, &s.lPZ, &s.lDX, &s.lDY, &s.lDZ, &s.lR, &s.lG, &s.lB,
                  &s.lIsPoint})
    v->assign(nl, 0.0f);
  for (size_t i = 0; i < nl; ++i) {
    const ShadingLight& l = s.lights[i];
    s.lPX[i] = float(l.position.x);
    s.lPY[i] = float(l.position.y);
    s.lPZ[i] = float(l.position.z);
    s.lDX[i] = float(l.toLight.x);
    s.lDY[i] = float(l.toLight.y);
    s.lDZ[i] = float(l.toLight.z);
    s.lR[i] = float(l.color.x);
    s.lG[i] = float(l.color.y);
    s.lB[i] = float(l.color.z);
    s.lIsPoint[i] = l.point ? 1.0f : 0.0f;
  }
  return s;
}

int checkerParity(const Checker& c, const Vec3& pWorld) {
  return parityOf(std::floor(pWorld.x / c.scale) + std::floor(pWorld.z / c.scale));
}

uint32_t ShadingSetup::solidVariant(uint32_t material, const Vec3& pWorld) const {
  if (material >= solidBase.size() || solidBase[material] == UINT32_MAX) return material;
  return solidBase[material] + uint32_t(checkerParity(*materials[material].checker, pWorld));
}

Vec3 diffuseAt(const Material& m, const Vec3& pWorld) {
  if (!m.checker) return m.diffuse;
  const Checker& c = *m.checker;
  double cell = std::floor(pWorld.x / c.scale) + std::floor(pWorld.z / c.scale);
  return parityOf(cell) == 0 ? c.a : c.b;
}

Vec3 shadeReference(const ShadingSetup& s, const Vec3& p, const Vec3& n, const Vec3& e,
                    uint32_t material, uint32_t lightMask) {
  const Material& m = s.materials[std::min<size_t>(material, s.materials.size() - 1)];
  const Vec3 cr = diffuseAt(m, p + s.origin);
  const double ca = m.ambient.value_or(0.0);
  const double shin = m.shininess;

  // unit eye direction; unit normal flipped toward the eye (two-sided lighting)
  const Vec3 ev = glm::normalize(e);
  Vec3 nv = glm::normalize(n);
  if (glm::dot(nv, ev) < 0) nv = -nv;

  Vec3 diffuseSum(ca);  // ca + sum_l cl * max(0, n.l)
  Vec3 specSum(0.0);    // sum_l cl * max(0, spec)^p  (times ks below)
  for (size_t li = 0; li < s.lights.size(); ++li) {
    if (!((lightMask >> li) & 1u)) continue;
    const ShadingLight& L = s.lights[li];
    const Vec3 l = L.point ? glm::normalize(L.position - p) : L.toLight;
    const double cosNL = glm::dot(nv, l);
    if (cosNL <= 0) continue;  // no diffuse, and the specular term is zero where n.l <= 0
    diffuseSum += L.color * cosNL;
    double spec;
    if (s.specular == SpecularModel::Phong) {
      const Vec3 r = 2.0 * cosNL * nv - l;
      spec = glm::dot(ev, r);
    } else {
      const Vec3 h = glm::normalize(ev + l);
      spec = glm::dot(nv, h);
    }
    specSum += L.color * std::pow(std::max(0.0, spec), shin);
  }
  return cr * diffuseSum + m.specular * specSum;
}

void SampleBuffer::reserve(size_t n) {
  const size_t cap = roundUpLanes(std::max<size_t>(n, 1));
  for (auto* v : {&px, &py, &pz, &nx, &ny, &nz, &ex, &ey, &ez, &outR, &outG, &outB})
    if (v->size() < cap) v->resize(cap, 0.0f);
  if (material.size() < cap) material.resize(cap, 0u);
  if (lightMask.size() < cap) lightMask.resize(cap, ~0u);
}

SampleBatch SampleBuffer::batch() {
  reserve(count);
  SampleBatch b;
  b.count = count;
  b.px = px.data();
  b.py = py.data();
  b.pz = pz.data();
  b.nx = nx.data();
  b.ny = ny.data();
  b.nz = nz.data();
  b.ex = ex.data();
  b.ey = ey.data();
  b.ez = ez.data();
  b.material = material.data();
  b.lightMask = lightMask.data();
  b.outR = outR.data();
  b.outG = outG.data();
  b.outB = outB.data();
  return b;
}

}  // namespace tegel

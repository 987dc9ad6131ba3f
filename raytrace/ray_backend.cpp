// The packet ray tracer (`--backend ray`): parallel binned SAH BVH8 (raytrace/bvh.h),
// packet and single-ray SIMD traversal (raytrace/traverse.h), watertight intersection
// (raytrace/intersect.h), and a Whitted integrator shading every hit with the core SIMD
// lighting kernel (shadeBatch over SoA sample batches).
//
// Conventions and decisions:
//  - Space: everything runs in "BVH space" = world minus the point of the scene's bounding
//    box nearest the first frame's eye (double subtraction, then float): fixed per render, so
//    the BVH is built once; camera-relative when the eye is inside the scene (H10) and
//    precise for scenes far from the origin (hard case H7: a scene at 1e5..1e7 keeps float
//    precision relative to its own size). The camera position is translated in double per
//    frame. Shading uses the same space (ShadingSetup origin = centre), so checker cells
//    and light positions are exact in world terms.
//  - Work per tile: groups of up to 4x4 blocks of 4x4 pixels (16x16 pixels); per block and
//    sample index one packet of 16 primary rays; the hits of a group's packets become one
//    wavefront: shadow packets per light (any hit, early exit), one shadeBatch call, then
//    the reflected/refracted rays as one batch, coherent buckets as packets and the rest as
//    single rays (intersectRaysCoherent), level by level until max_depth. Colour
//    accumulates per pixel in a fixed order (sample, level, then parent order, reflection
//    before refraction), so the image never depends on tile size or thread count, nor on
//    the group size.
//  - Definitions match the reference backend (raytrace/reference_backend.cpp): pixel centres
//    (x + 0.5, y + 0.5); spp > 1: stratified nx x ny grid, jitter hashed from (x, y, sample)
//    with the same hash, box filter; Phong = interpolated vertex normals (face normal where
//    they vanish), flat = lighting at the centroid with the face normal, Gouraud = lighting
//    at the vertices interpolated, both unshadowed and with the ray origin as the eye;
//    analytic spheres always exact-normal Phong; shadow rays from Hanika's shading position
//    on Phong triangles (RayConfig::terminatorFix); Whitted weights kr + kt F and kt (1 - F)
//    with the exact dielectric Fresnel (F = 1 under TIR), the geometric normal deciding
//    entering/leaving, directions about the shading normal turned into the incident
//    hemisphere; max_depth bounces; rays below options.minWeight are not traced; misses
//    return the background. cull_backfaces is ignored (both sides are visible to rays).
//  - Effects: the tile kernel is a template over (shadows, reflection, refraction): a scene
//    without reflect/transmit never generates secondary rays, without shadows no shadow
//    rays; specular and checker select the shadeBatch variant. `--effects all` instantiates
//    the general kernel.
//  - Outputs: fb.depth = view depth of the nearest primary hit over the pixel's samples,
//    fb.cost = rays traced for the pixel (primary + shadow + secondary).
#include "raytrace/ray_backend.h"
#include "raytrace/ray_surface.h"

#include "core/sampling.h"
#include "core/shading.h"
#include "raytrace/bvh.h"
#include "raytrace/ray_offset.h"
#include "raytrace/split_triangles.h"
#include "raytrace/traverse.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace tegel {

namespace {

constexpr int kBlock = 4;  // 4x4 pixel blocks = one primary packet
static_assert(kBlock * kBlock == kPacketSize, "a primary packet covers one pixel block");

inline float dot3(const float* a, const float* b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
inline void normalize3(float* v) {
  const float l = std::sqrt(dot3(v, v));
  if (l > 0) {
    v[0] /= l; v[1] /= l; v[2] /= l;
  }
}

// Wavefronts with fewer triangle hits than this compute their surfaces one by one.
constexpr size_t kMinSurfaceBatch = 4;

// A ray of the wavefront: where it came from and how much it counts.
struct PathRay {
  Ray1 ray;
  float weight;
  uint16_t lane;  // pixel of the wavefront's group of blocks (block * 16 + pixel of the block)
  uint8_t depth;  // bounces so far
};

// One shaded hit: position, normals, barycentrics, material (and for triangles the shadow
// rays' start point before the offset, the terminator fix), as ray_surface.h computes them.
struct Surface : TriangleSurface {
  uint32_t prim;
  ShadingModel model;
  bool triangle;
};

// Exact unpolarised Fresnel reflectance (average of the s and p Fresnel equations) for
// cosI in [0, 1] and eta = n_i / n_t; 1 under total internal reflection.
double fresnelDielectric(double cosI, double eta, double& cosT) {
  const double sin2T = eta * eta * (1.0 - cosI * cosI);
  if (sin2T >= 1.0) return 1.0;
  cosT = std::sqrt(1.0 - sin2T);
  const double rs = (eta * cosI - cosT) / (eta * cosI + cosT);
  const double rp = (cosI - eta * cosT) / (cosI + eta * cosT);
  return 0.5 * (rs * rs + rp * rp);
}

// The rays a traversal call added to tc's packet and single counts, into the backend slots
// of one ray kind (RayCounter: packet slot, then single slot).
struct PathTally {
  uint64_t packet, single;
  explicit PathTally(const TraversalCounters& tc) : packet(tc.packetRays), single(tc.singleRays) {}
  void add(const TraversalCounters& tc, Counters& c, size_t packetSlot) const {
    c.backend[packetSlot] += tc.packetRays - packet;
    c.backend[packetSlot + 1] += tc.singleRays - single;
  }
};

// Per-thread scratch, reused for every block (no allocation per pixel or ray).
struct Scratch {
  std::vector<PathRay> rays, next;
  std::vector<Hit1> hits;
  std::vector<Surface> surf;
  std::vector<uint32_t> lightMask;
  std::vector<uint32_t> sampleOf;  // first batch entry of each surface
  SampleBuffer samples;
  std::vector<Ray1> batch;           // a level's secondary rays, contiguous
  SurfaceBatch surfaces;             // the triangle hits' surfaces, in SIMD
  std::vector<uint32_t> surfaceOf;   // hit -> entry of `surfaces`
};

class RayBackend final : public Backend {
 public:
  explicit RayBackend(const RayConfig& cfg) : cfg_(cfg) {}
  const char* name() const override { return "ray"; }

  void prepare(const Scene& scene, const RenderOptions& opt, EffectSet& effects,
               RenderStats& stats) override;
  // renderTile writes colour, depth and cost at every pixel of the tile: nothing to clear
  uint32_t unclearedChannels() const override { return kChannelRgb | kChannelDepth | kChannelCost; }
  void beginFrame(const CameraFrame& cam, Scheduler&, RenderStats&) override {
    cam_ = cam;
    const Vec3 e = cam.eye - centre_;
    eye_[0] = float(e.x);
    eye_[1] = float(e.y);
    eye_[2] = float(e.z);
  }
  void renderTile(const Tile& tile, Framebuffer& fb, Counters& counters) override {
    (this->*kernel_)(tile, fb, counters);
  }

 private:
  template <bool kShadows, bool kReflect, bool kRefract>
  void renderTileT(const Tile& tile, Framebuffer& fb, Counters& counters);
  template <bool kShadows, bool kReflect, bool kRefract>
  void shadeWavefront(Scratch& sc, const std::vector<PathRay>& rays, const std::vector<Hit1>& hits,
                      float (*accum)[3], uint32_t* rayCount, float* depth, bool primary,
                      Counters& c, TraversalCounters& tc);
  // the stages of shadeWavefront
  size_t wavefrontSurfaces(Scratch& sc, const std::vector<PathRay>& rays, const std::vector<Hit1>& hits,
                           float (*accum)[3], float* depth, bool primary) const;
  void traceShadowRays(Scratch& sc, const std::vector<PathRay>& rays, const std::vector<Hit1>& hits,
                       uint32_t* rayCount, Counters& c, TraversalCounters& tc) const;
  void shadeLocal(Scratch& sc, const std::vector<PathRay>& rays, const std::vector<Hit1>& hits, size_t entries,
                  float (*accum)[3], Counters& c) const;
  template <bool kReflect, bool kRefract>
  void spawnSecondaryRays(Scratch& sc, const std::vector<PathRay>& rays, const std::vector<Hit1>& hits,
                          Counters& c) const;

  void surfaceAt(const Ray1& r, const Hit1& h, Surface& s) const;
  SurfaceGeometry geometry() const { return {pos_.data(), nrm_.data(), tris_.data(), triMaterial_.data()}; }
  // the rest of a triangle hit's Surface, once its TriangleSurface part is set
  // (d: the direction of the ray that found it)
  void finishTriangleSurface(Surface& s, const float* d) const {
    s.model = model_[s.material];
    s.triangle = true;
    if (const int32_t si = splitOf_[s.prim]; si >= 0) {
      if (split_[size_t(si)].lifts) splitShadingPosition(s, d);
      else for (int a = 0; a < 3; ++a) s.shadowFrom[a] = s.p[a];  // the lift is zero
    }
  }
  // The terminator fix of a triangle splitLargeTriangles made: Hanika's shading position on
  // the original triangle (the lift is not linear, so the refined triangles' interpolated
  // normals would lift differently), in double from the float BVH-space values (the
  // original's vertices may be far from the hit).
  void splitShadingPosition(Surface& s, const float* d) const {
    const SplitInfo& sp = split_[size_t(splitOf_[s.prim])];
    double b[3];
    for (int k = 0; k < 3; ++k) b[k] = double(s.b[0]) * sp.bary[0][k] + double(s.b[1]) * sp.bary[1][k] + double(s.b[2]) * sp.bary[2][k];
    const double side = double(d[0]) * s.ng[0] + double(d[1]) * s.ng[1] + double(d[2]) * s.ng[2] < 0 ? 1.0 : -1.0;
    double q[3] = {s.p[0], s.p[1], s.p[2]};
    for (int k = 0; k < 3; ++k) {
      const float* v = vertex(sp.orig[k]);
      const float* vn = &nrm_[3 * size_t(sp.orig[k])];
      const float* nk = dot3(vn, vn) > 1e-20f ? vn : s.ng;
      const double sk = (double(nk[0]) * s.ng[0] + double(nk[1]) * s.ng[1] + double(nk[2]) * s.ng[2]) * side >= 0 ? 1.0 : -1.0;
      double dot = 0;
      for (int a = 0; a < 3; ++a) dot += (double(s.p[a]) - v[a]) * (sk * nk[a]);
      const double below = std::min(0.0, dot);
      for (int a = 0; a < 3; ++a) q[a] -= b[k] * below * (sk * nk[a]);
    }
    for (int a = 0; a < 3; ++a) s.shadowFrom[a] = float(q[a]);
  }
  const float* vertex(uint32_t i) const { return &pos_[3 * size_t(i)]; }
  using Kernel = void (RayBackend::*)(const Tile&, Framebuffer&, Counters&);
  Kernel kernel_ = nullptr;

  const Scene* scene_ = nullptr;
  RayConfig cfg_;
  RenderOptions opt_;
  EffectSet effects_;
  ShadingSetup setup_;
  Vec3 centre_{0.0};
  float background_[3] = {0, 0, 0};
  Bvh8 bvh_;
  // geometry in BVH space, for shading
  std::vector<float> pos_, nrm_;       // 3 per vertex (normals zero where undefined)
  std::vector<uint32_t> tris_;         // 3 global vertex indices per triangle
  std::vector<uint32_t> triMaterial_;  // per triangle
  std::vector<float> sphere_;          // cx, cy, cz, r per sphere
  std::vector<uint32_t> sphereMaterial_;
  std::vector<float> primScale_;  // per primitive (triangles, then spheres): its magnitude, for ray offsets
  // triangles that splitLargeTriangles() made: the original triangle's vertices and the
  // original barycentrics of the corners (flat and Gouraud shading are defined on it)
  struct SplitInfo {
    uint32_t orig[3];
    float bary[3][3];  // bary[corner][original vertex]
    bool lifts;        // some vertex normal of the original differs from its face normal
  };
  std::vector<int32_t> splitOf_;  // per triangle: index into split_, or -1
  // ShadingSetup::solidVariant of each vertex (Gouraud) and of each triangle's original
  // centroid (flat): checker cells decided in double
  std::vector<uint32_t> vertMat_, flatMat_;
  std::vector<SplitInfo> split_;
  uint32_t nTri_ = 0;
  // per material
  std::vector<ShadingModel> model_;
  std::vector<float> kr_, kt_, ior_;
  // per light, BVH space
  struct LightF {
    bool shadows;
    ShadowLight light;  // point or directional, BVH space
  };
  std::vector<LightF> lights_;
  CameraFrame cam_;
  float eye_[3] = {0, 0, 0};
  int nx_ = 1, ny_ = 1;
  std::vector<std::pair<int32_t, int32_t>> fixed_;  // render.aa fixed: the pattern (core/sampling.h)
};

void RayBackend::prepare(const Scene& scene, const RenderOptions& opt, EffectSet& effects,
                         RenderStats& stats) {
  scene_ = &scene;
  opt_ = opt;
  effects_ = effects;
  strataFor(opt.spp, nx_, ny_);
  fixed_ = opt.aa == AaPattern::Fixed ? fixedPatternOffsets(opt.spp) : std::vector<std::pair<int32_t, int32_t>>{};

  // BVH-space origin: the point of the scene bounds nearest the (first frame's) eye. Camera-
  // relative where the eye is inside the scene (geometry near the eye keeps full float
  // precision however large the scene: hard case H10's 2e7-unit triangles beside a camera
  // at the origin), and on the scene's own box where the eye is outside (a small scene far
  // from the origin keeps precision relative to its size, H7). Offset scale from the extent.
  const auto [lo, hi] = scene.bounds();
  centre_ = lo.x <= hi.x ? glm::clamp(scene.camera.eye, lo, hi) : Vec3(0.0);
  const double extent = lo.x <= hi.x ? std::max({hi.x - lo.x, hi.y - lo.y, hi.z - lo.z}) : 1.0;

  setup_ = ShadingSetup::make(scene, opt.specular, opt.math, centre_);

  // geometry in BVH space; triangles large against their distance from the origin split
  // first (split_triangles.h), so that every hit's float error follows its own distance
  pos_.clear(); nrm_.clear(); tris_.clear(); triMaterial_.clear();
  sphere_.clear(); sphereMaterial_.clear(); primScale_.clear(); splitOf_.clear(); split_.clear();
  vertMat_.clear(); flatMat_.clear();
  const uint32_t nMat = uint32_t(std::max<size_t>(1, scene.materials.size()));
  auto matIndex = [&](uint32_t m) { return std::min(m, nMat - 1); };
  BvhInput in;
  in.triVerts.reserve(9 * scene.triangleCount());
  size_t splitOriginals = 0, splitTriangles = 0;
  std::vector<Vec3> P, N;
  for (const Mesh& m : scene.meshes) {
    const uint32_t base = uint32_t(pos_.size() / 3);
    const bool hasN = m.normals.size() == m.positions.size();
    P.resize(m.positions.size());
    N.resize(m.positions.size());
    for (size_t i = 0; i < m.positions.size(); ++i) {
      P[i] = m.positions[i] - centre_;
      N[i] = hasN ? m.normals[i] : Vec3(0.0);
    }
    const SplitResult sr = splitLargeTriangles(P, N, m.indices, extent * 0x1p-30);
    // the checker cell of each original vertex (Gouraud) and centroid (flat), in double
    // world coordinates as the reference decides it (ShadingSetup::solidVariant)
    const uint32_t mat = matIndex(m.material);
    const bool chk = mat < setup_.solidBase.size() && setup_.solidBase[mat] != UINT32_MAX;
    std::vector<uint32_t> origFlat(chk ? m.indices.size() : 0);
    for (size_t i = 0; i < origFlat.size(); ++i) {
      const auto& t = m.indices[i];
      origFlat[i] = setup_.solidVariant(mat, (m.positions[t[0]] + m.positions[t[1]] + m.positions[t[2]]) / 3.0);
    }
    for (size_t i = 0; i < P.size(); ++i)
      vertMat_.push_back(chk && i < m.positions.size() ? setup_.solidVariant(mat, m.positions[i]) : mat);
    for (size_t i = 0; i < P.size(); ++i) {
      pos_.insert(pos_.end(), {float(P[i].x), float(P[i].y), float(P[i].z)});
      nrm_.insert(nrm_.end(), {float(N[i].x), float(N[i].y), float(N[i].z)});
    }
    const bool refined = sr.splitOriginals > 0;
    splitOriginals += sr.splitOriginals;
    const auto& triList = refined ? sr.tris : m.indices;
    for (size_t ti = 0; ti < triList.size(); ++ti) {
      const auto& t = triList[ti];
      float mag = 0.0f;
      for (int k = 0; k < 3; ++k) {
        tris_.push_back(base + t[k]);
        const float* v = &pos_[3 * size_t(base + t[k])];
        in.triVerts.insert(in.triVerts.end(), {v[0], v[1], v[2]});
        mag = std::max({mag, std::fabs(v[0]), std::fabs(v[1]), std::fabs(v[2])});
      }
      primScale_.push_back(mag);
      triMaterial_.push_back(mat);
      flatMat_.push_back(chk ? origFlat[refined ? sr.parent[ti] : ti] : mat);
      if (refined &&
          !(sr.cornerBary[ti][0] == Vec3(1, 0, 0) && sr.cornerBary[ti][1] == Vec3(0, 1, 0) &&
            sr.cornerBary[ti][2] == Vec3(0, 0, 1))) {
        SplitInfo si;
        const auto& o = m.indices[sr.parent[ti]];
        const Vec3 fn = glm::normalize(glm::cross(m.positions[o[1]] - m.positions[o[0]], m.positions[o[2]] - m.positions[o[0]]));
        si.lifts = false;
        for (int k = 0; k < 3; ++k) {
          si.orig[k] = base + o[k];
          for (int j = 0; j < 3; ++j) si.bary[k][j] = float(sr.cornerBary[ti][k][j]);
          if (hasN && std::abs(glm::dot(m.normals[o[k]], fn)) < 1.0 - 1e-9 && glm::dot(m.normals[o[k]], m.normals[o[k]]) > 1e-20)
            si.lifts = true;
        }
        splitOf_.push_back(int32_t(split_.size()));
        split_.push_back(si);
        ++splitTriangles;
      } else {
        splitOf_.push_back(-1);
      }
    }
  }
  nTri_ = uint32_t(triMaterial_.size());
  for (const Sphere& s : scene.spheres) {
    const Vec3 c = s.center - centre_;
    const float cr[4] = {float(c.x), float(c.y), float(c.z), float(s.radius)};
    sphere_.insert(sphere_.end(), cr, cr + 4);
    in.sphereCR.insert(in.sphereCR.end(), cr, cr + 4);
    sphereMaterial_.push_back(matIndex(s.material));
    primScale_.push_back(std::max({std::fabs(cr[0]), std::fabs(cr[1]), std::fabs(cr[2])}) + cr[3]);
  }
  bvh_.build(in, cfg_.sahBins, opt.threads);

  const Vec3& bg = scene.image.background;
  background_[0] = float(bg.x);
  background_[1] = float(bg.y);
  background_[2] = float(bg.z);
  model_.clear(); kr_.clear(); kt_.clear(); ior_.clear();
  for (const Material& m : setup_.materials) {
    model_.push_back(opt.shadingForced ? opt.shading : m.shading.value_or(opt.shading));
    kr_.push_back(float(m.reflect));
    kt_.push_back(float(m.transmit));
    ior_.push_back(float(m.ior));
  }
  lights_.clear();
  for (size_t l = 0; l < setup_.lights.size(); ++l) {
    const ShadingLight& L = setup_.lights[l];
    LightF f;
    f.light.point = L.point;
    f.shadows = l < effects.lightShadows.size() && effects.lightShadows[l];
    for (int a = 0; a < 3; ++a) {
      f.light.pos[a] = float(L.position[a]);
      f.light.toLight[a] = float(L.toLight[a]);
    }
    lights_.push_back(f);
  }

  // the kernel for exactly the scene's effects
  const bool sh = effects.has(kShadows), rl = effects.has(kReflection), rf = effects.has(kRefraction);
  static constexpr Kernel kKernels[8] = {
      &RayBackend::renderTileT<false, false, false>, &RayBackend::renderTileT<true, false, false>,
      &RayBackend::renderTileT<false, true, false>,  &RayBackend::renderTileT<true, true, false>,
      &RayBackend::renderTileT<false, false, true>,  &RayBackend::renderTileT<true, false, true>,
      &RayBackend::renderTileT<false, true, true>,   &RayBackend::renderTileT<true, true, true>};
  kernel_ = kKernels[(sh ? 1 : 0) | (rl ? 2 : 0) | (rf ? 4 : 0)];
  std::string kernelName;
  for (const auto& [on, nm] : {std::pair{sh, "shadows"}, {rl, "reflection"}, {rf, "refraction"},
                               {effects.has(kSpecular), "specular"}, {effects.has(kChecker), "checker"}})
    if (on) kernelName += std::string(kernelName.empty() ? "" : "+") + nm;
  if (kernelName.empty()) kernelName = "local";

  const BvhBuildStats& bs = bvh_.stats();
  stats.extra["bvh"] = {
      {"build_seconds", bs.seconds},
      {"mtriangles_per_second", bs.seconds > 0 ? double(bs.primitives) / bs.seconds * 1e-6 : 0.0},
      {"primitives", bs.primitives},
      {"width", kBvhWidth},
      {"nodes", bs.nodes},
      {"leaves", bs.leaves},
      {"binary_nodes", bs.binaryNodes},
      {"avg_leaf_size", bs.avgLeafSize},
      {"max_depth", bs.maxDepth},
      {"sah_cost", bs.sahCost},
      {"sah_bins", cfg_.sahBins},
  };
  stats.counterGroup = &rayCounterGroup();
  stats.extra["ray"] = {
      {"kernel", std::string(effects.forcedAll ? "general (--effects all): " : "") + kernelName},
      {"packet_size", kPacketSize},
      {"simd_target", currentSimdTarget()},
      {"space", "world minus the scene-bounds point nearest the eye, float"},
      {"aa_pattern", opt.spp <= 1 ? "pixel centre"
                     : opt.aa == AaPattern::Fixed ? "fixed " + std::to_string(opt.spp) + "x, box filter"
                     : "stratified " + std::to_string(nx_) + "x" + std::to_string(ny_) + " jittered, box filter"},
      {"terminator_fix", cfg_.terminatorFix},
      // triangles large against their distance from the BVH-space origin, refined before
      // the build so that ray offsets follow each hit's own float error (split_triangles.h)
      {"split_triangles", {{"originals", splitOriginals}, {"refined_into", splitTriangles}}},
  };
}

void RayBackend::surfaceAt(const Ray1& r, const Hit1& h, Surface& s) const {
  s.prim = h.prim;
  if (h.prim < nTri_) {
    triangleSurface(geometry(), r, h.prim, s);
    finishTriangleSurface(s, r.d);
  } else {
    const uint32_t si = h.prim - nTri_;
    const float* c = &sphere_[4 * size_t(si)];
    float q[3];
    for (int a = 0; a < 3; ++a) q[a] = r.o[a] + h.t * r.d[a] - c[a];
    normalize3(q);
    for (int a = 0; a < 3; ++a) {
      s.ng[a] = s.ns[a] = q[a];
      s.p[a] = c[a] + c[3] * q[a];
      s.b[a] = 0;
    }
    s.material = sphereMaterial_[si];
    s.model = ShadingModel::Phong;
    s.triangle = false;
  }
}

// Shading of one wavefront (rays and their hits): the hits' surfaces, shadow rays, local
// lighting into accum, and the next level's secondary rays into sc.next.
template <bool kShadows, bool kReflect, bool kRefract>
void RayBackend::shadeWavefront(Scratch& sc, const std::vector<PathRay>& rays,
                                const std::vector<Hit1>& hits, float (*accum)[3],
                                uint32_t* rayCount, float* depth, bool primary, Counters& c,
                                TraversalCounters& tc) {
  const size_t entries = wavefrontSurfaces(sc, rays, hits, accum, depth, primary);
  if constexpr (kShadows) traceShadowRays(sc, rays, hits, rayCount, c, tc);
  shadeLocal(sc, rays, hits, entries, accum, c);
  if constexpr (kReflect || kRefract) spawnSecondaryRays<kReflect, kRefract>(sc, rays, hits, c);
}

// The surfaces of a wavefront's hits into sc.surf (and each one's first lighting batch entry
// into sc.sampleOf); misses add the background to accum at once, primary hits their view
// depth to depth. Returns the lighting batch entries the surfaces need.
size_t RayBackend::wavefrontSurfaces(Scratch& sc, const std::vector<PathRay>& rays, const std::vector<Hit1>& hits,
                                     float (*accum)[3], float* depth, bool primary) const {
  const size_t n = rays.size();
  sc.surf.resize(n);
  sc.lightMask.assign(n, ~0u);
  sc.sampleOf.resize(n);
  // surfaces of the hits (triangles as one SIMD batch); misses see the background
  // (a few triangle hits, as secondary wavefronts often have, go one by one: same bits)
  size_t nt = 0;
  for (size_t i = 0; i < n; ++i) nt += hits[i].prim < nTri_ ? 1 : 0;
  const bool batch = nt >= kMinSurfaceBatch;
  if (batch) {
    sc.surfaces.resize(nt);
    sc.surfaceOf.resize(n);
    nt = 0;
    for (size_t i = 0; i < n; ++i)
      if (hits[i].prim < nTri_) {
        sc.surfaceOf[i] = uint32_t(nt);
        sc.surfaces.set(nt++, rays[i].ray, hits[i].prim);
      }
    triangleSurfaces(geometry(), sc.surfaces);
  }
  size_t entries = 0;
  for (size_t i = 0; i < n; ++i) {
    const PathRay& pr = rays[i];
    if (hits[i].prim == kNoHit) {
      for (int a = 0; a < 3; ++a) accum[pr.lane][a] += pr.weight * background_[a];
      continue;
    }
    Surface& s = sc.surf[i];
    if (batch && hits[i].prim < nTri_) {
      sc.surfaces.get(sc.surfaceOf[i], s);
      s.prim = hits[i].prim;
      finishTriangleSurface(s, pr.ray.d);
    } else {
      surfaceAt(pr.ray, hits[i], s);
    }
    sc.sampleOf[i] = uint32_t(entries);
    entries += (s.model == ShadingModel::Gouraud && s.triangle) ? 3 : 1;
    if (primary) {
      const double dv = (double(s.p[0]) - eye_[0]) * cam_.forward.x +
                        (double(s.p[1]) - eye_[1]) * cam_.forward.y +
                        (double(s.p[2]) - eye_[2]) * cam_.forward.z;
      depth[pr.lane] = std::min(depth[pr.lane], float(dv));
    }
  }
  return entries;
}

// Shadow rays, one packet per light and 16 Phong-shaded hits (any hit, early exit), set up
// in SIMD (shadowRays(): direction, side, offset origin, distance): each occluded light's
// bit cleared in sc.lightMask.
void RayBackend::traceShadowRays(Scratch& sc, const std::vector<PathRay>& rays, const std::vector<Hit1>& hits,
                                 uint32_t* rayCount, Counters& c, TraversalCounters& tc) const {
  const size_t n = rays.size();
  RayPacket pk;  // every lane written by shadowRays()
  alignas(64) float from[3][kPacketSize], ng[3][kPacketSize], scale[kPacketSize];
  uint32_t idx[kPacketSize];
  for (size_t l = 0; l < lights_.size() && l < size_t(kMaxLights); ++l) {
    const LightF& L = lights_[l];
    if (!L.shadows) continue;
    int k = 0;
    uint32_t active = 0;
    auto flush = [&] {
      if (!active) return;
      for (int j = k; j < kPacketSize; ++j) {  // unused lanes: any finite values
        scale[j] = 1.0f;
        for (int a = 0; a < 3; ++a) from[a][j] = ng[a][j] = 0.0f;
      }
      shadowRays(L.light, scale, from, ng, pk.o, pk.d, pk.tmax, active);
      c.raysShadow += std::popcount(active);
      const PathTally tally(tc);
      const uint32_t occ = occludedPacket(bvh_, pk, active, tc);
      tally.add(tc, c, kShadowPacket);
      for (int j = 0; j < k; ++j) {
        if ((active >> j) & 1) rayCount[rays[idx[j]].lane]++;
        if ((occ >> j) & 1) sc.lightMask[idx[j]] &= ~(1u << l);
      }
      k = 0;
      active = 0;
    };
    for (size_t i = 0; i < n; ++i) {
      if (hits[i].prim == kNoHit || sc.surf[i].model != ShadingModel::Phong) continue;
      const Surface& s = sc.surf[i];
      const float* f = s.triangle && cfg_.terminatorFix ? s.shadowFrom : s.p;
      for (int a = 0; a < 3; ++a) {
        from[a][k] = f[a];
        ng[a][k] = s.ng[a];
      }
      scale[k] = primScale_[s.prim];
      idx[k] = uint32_t(i);
      active |= 1u << k;
      if (++k == kPacketSize) flush();
    }
    flush();
  }
}

// Local lighting: one batch entry per Phong/flat hit, three per Gouraud hit (entries in all),
// shaded in one SIMD batch and added to accum with each ray's weight.
void RayBackend::shadeLocal(Scratch& sc, const std::vector<PathRay>& rays, const std::vector<Hit1>& hits,
                            size_t entries, float (*accum)[3], Counters& c) const {
  const size_t n = rays.size();
  SampleBuffer& sb = sc.samples;
  sb.reserve(entries);
  sb.count = entries;
  for (size_t i = 0; i < n; ++i) {
    if (hits[i].prim == kNoHit) continue;
    const Surface& s = sc.surf[i];
    const Ray1& r = rays[i].ray;
    size_t j = sc.sampleOf[i];
    uint32_t mat = s.material;  // flat and Gouraud: the checker cell decided at prepare
    auto put = [&](const float* p, const float* nn, const float* e, uint32_t mask) {
      sb.px[j] = p[0]; sb.py[j] = p[1]; sb.pz[j] = p[2];
      sb.nx[j] = nn[0]; sb.ny[j] = nn[1]; sb.nz[j] = nn[2];
      sb.ex[j] = e[0]; sb.ey[j] = e[1]; sb.ez[j] = e[2];
      sb.material[j] = mat;
      sb.lightMask[j] = mask;
      ++j;
    };
    if (s.model == ShadingModel::Phong || !s.triangle) {
      const float e[3] = {-r.d[0], -r.d[1], -r.d[2]};
      put(s.p, s.ns, e, sc.lightMask[i]);
    } else if (s.model == ShadingModel::Flat) {
      // the original triangle's centroid (before splitLargeTriangles)
      const int32_t si = splitOf_[s.prim];
      const uint32_t* ix = si < 0 ? &tris_[3 * size_t(s.prim)] : split_[size_t(si)].orig;
      const float *v0 = vertex(ix[0]), *v1 = vertex(ix[1]), *v2 = vertex(ix[2]);
      float cen[3], e[3];
      for (int a = 0; a < 3; ++a) {
        cen[a] = (v0[a] + v1[a] + v2[a]) / 3.0f;
        e[a] = r.o[a] - cen[a];
      }
      mat = flatMat_[s.prim];
      put(cen, s.ng, e, ~0u);
    } else {
      // the original triangle's vertices (before splitLargeTriangles)
      const int32_t si = splitOf_[s.prim];
      const uint32_t* ix = si < 0 ? &tris_[3 * size_t(s.prim)] : split_[size_t(si)].orig;
      for (int k = 0; k < 3; ++k) {
        const float* v = vertex(ix[k]);
        const float e[3] = {r.o[0] - v[0], r.o[1] - v[1], r.o[2] - v[2]};
        const float* vn = &nrm_[3 * size_t(ix[k])];
        mat = vertMat_[ix[k]];
        put(v, dot3(vn, vn) > 1e-20f ? vn : s.ng, e, ~0u);
      }
    }
  }
  if (entries > 0) shadeBatch(setup_, sb.batch(), effects_.mask);
  c.samplesShaded += n - size_t(std::count_if(hits.begin(), hits.begin() + n,
                                              [](const Hit1& h) { return h.prim == kNoHit; }));
  for (size_t i = 0; i < n; ++i) {
    if (hits[i].prim == kNoHit) continue;
    const Surface& s = sc.surf[i];
    const size_t j = sc.sampleOf[i];
    float col[3];
    if (s.model == ShadingModel::Gouraud && s.triangle) {
      float b[3] = {s.b[0], s.b[1], s.b[2]};
      if (const int32_t si = splitOf_[s.prim]; si >= 0) {  // barycentrics on the original triangle
        const SplitInfo& sp = split_[size_t(si)];
        for (int k = 0; k < 3; ++k) b[k] = s.b[0] * sp.bary[0][k] + s.b[1] * sp.bary[1][k] + s.b[2] * sp.bary[2][k];
      }
      col[0] = b[0] * sb.outR[j] + b[1] * sb.outR[j + 1] + b[2] * sb.outR[j + 2];
      col[1] = b[0] * sb.outG[j] + b[1] * sb.outG[j + 1] + b[2] * sb.outG[j + 2];
      col[2] = b[0] * sb.outB[j] + b[1] * sb.outB[j + 1] + b[2] * sb.outB[j + 2];
    } else {
      col[0] = sb.outR[j];
      col[1] = sb.outG[j];
      col[2] = sb.outB[j];
    }
    const uint16_t lane = rays[i].lane;
    for (int a = 0; a < 3; ++a) accum[lane][a] += rays[i].weight * col[a];
  }
}

// The secondary rays of the next level (reflection, refraction with Fresnel weights) into
// sc.next, where a ray's weight stays above opt_.minWeight.
template <bool kReflect, bool kRefract>
void RayBackend::spawnSecondaryRays(Scratch& sc, const std::vector<PathRay>& rays, const std::vector<Hit1>& hits,
                                    Counters& c) const {
  const size_t n = rays.size();
  for (size_t i = 0; i < n; ++i) {
    const PathRay& pr = rays[i];
    if (hits[i].prim == kNoHit || pr.depth >= opt_.maxDepth) continue;
    const Surface& s = sc.surf[i];
    const float kr = kReflect ? kr_[s.material] : 0.0f;
    const float kt = kRefract ? kt_[s.material] : 0.0f;
    if (kr <= 0 && kt <= 0) continue;
    const float* d = pr.ray.d;
    // incident side: the geometric normal decides entering or leaving
    const bool entering = dot3(d, s.ng) < 0;
    float nf[3], nn[3];
    for (int a = 0; a < 3; ++a) {
      nf[a] = entering ? s.ng[a] : -s.ng[a];
      nn[a] = (s.model == ShadingModel::Flat && s.triangle) ? s.ng[a] : s.ns[a];
    }
    if (dot3(nn, nf) < 0)
      for (float& x : nn) x = -x;
    double F = 0, cosT = 0;
    double cosI = 0, eta = 1;
    if (kt > 0) {
      cosI = std::clamp(-double(dot3(d, nn)), 0.0, 1.0);
      eta = entering ? 1.0 / double(ior_[s.material]) : double(ior_[s.material]);
      F = fresnelDielectric(cosI, eta, cosT);
    }
    const bool tir = kt > 0 && F >= 1.0 && eta * eta * (1.0 - cosI * cosI) >= 1.0;
    const double wr = double(kr) + double(kt) * F;
    const double wt = double(kt) * (1.0 - F);
    auto spawn = [&](const float* dir, double w, bool reflect) {
      PathRay nr;
      const float side = dot3(dir, s.ng) >= 0 ? 1.0f : -1.0f;
      const float on[3] = {side * s.ng[0], side * s.ng[1], side * s.ng[2]};
      offsetRayOrigin(s.p, on, primScale_[s.prim], nr.ray.o);
      for (int a = 0; a < 3; ++a) nr.ray.d[a] = dir[a];
      nr.ray.tmax = kRayInf;
      nr.weight = float(double(pr.weight) * w);
      nr.lane = pr.lane;
      nr.depth = uint8_t(pr.depth + 1);
      sc.next.push_back(nr);
      if (reflect) c.raysReflect++;
      else c.raysRefract++;
    };
    if (wr > 0 && double(pr.weight) * wr >= opt_.minWeight) {
      const float k2 = 2.0f * dot3(d, nn);
      float dir[3] = {d[0] - k2 * nn[0], d[1] - k2 * nn[1], d[2] - k2 * nn[2]};
      normalize3(dir);
      spawn(dir, wr, true);
    }
    if (kt > 0 && !tir && wt > 0 && double(pr.weight) * wt >= opt_.minWeight) {
      double dir[3];
      for (int a = 0; a < 3; ++a) dir[a] = eta * d[a] + (eta * cosI - cosT) * nn[a];
      const double l = std::sqrt(dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]);
      const float df[3] = {float(dir[0] / l), float(dir[1] / l), float(dir[2] / l)};
      spawn(df, wt, false);
    }
  }
}

template <bool kShadows, bool kReflect, bool kRefract>
void RayBackend::renderTileT(const Tile& tile, Framebuffer& fb, Counters& counters) {
  static thread_local Scratch sc;
  Counters c;
  TraversalCounters tc;
  const int spp = opt_.spp;
  const float invSpp = 1.0f / float(spp);
  // wavefronts over groups of up to kGroup x kGroup blocks (16x16 pixels) of the tile, so
  // that shading batches, shadow packets and secondary-ray buckets are large; per pixel the
  // contributions keep their order (sample, level, parent order), so the image is that of
  // one wavefront per block, bit for bit
  constexpr int kGroup = 4;
  constexpr int kLanes = kGroup * kGroup * kPacketSize;
  float accum[kLanes][3];
  float depth[kLanes];
  uint32_t rayCount[kLanes];
  uint32_t activeOf[kGroup * kGroup];
  int blockX[kGroup * kGroup], blockY[kGroup * kGroup];  // the group's blocks, row-major
  for (int gy = tile.y0; gy < tile.y1; gy += kGroup * kBlock)
    for (int gx = tile.x0; gx < tile.x1; gx += kGroup * kBlock) {
      const int gy1 = std::min(tile.y1, gy + kGroup * kBlock), gx1 = std::min(tile.x1, gx + kGroup * kBlock);
      const int nbx = (gx1 - gx + kBlock - 1) / kBlock, nby = (gy1 - gy + kBlock - 1) / kBlock;
      const int nb = nbx * nby;
      for (int b = 0; b < nb; ++b) {
        const int bx = blockX[b] = gx + (b % nbx) * kBlock, by = blockY[b] = gy + (b / nbx) * kBlock;
        uint32_t active = 0;
        for (int i = 0; i < kPacketSize; ++i) {
          const int x = bx + i % kBlock, y = by + i / kBlock;
          if (x < tile.x1 && y < tile.y1) active |= 1u << i;
        }
        activeOf[b] = active;
      }
      const int lanes = nb * kPacketSize;
      std::fill(&accum[0][0], &accum[0][0] + 3 * lanes, 0.0f);
      std::fill(depth, depth + lanes, kRayInf);
      std::fill(rayCount, rayCount + lanes, 0u);
      for (int s = 0; s < spp; ++s) {
        sc.rays.clear();
        sc.hits.clear();
        for (int b = 0; b < nb; ++b) {
          // primary packet of block b
          const int bx = blockX[b], by = blockY[b];
          const uint32_t active = activeOf[b];
          RayPacket pk;
          double rx[kPacketSize], ry[kPacketSize];  // raster points of the rays
          for (int i = 0; i < kPacketSize; ++i) {
            const int x = bx + i % kBlock, y = by + i / kBlock;
            double sx = 0.5, sy = 0.5;
            if ((active >> i) & 1) samplePosition(fixed_, x, y, s, spp, nx_, ny_, sx, sy);
            rx[i] = x + sx;
            ry[i] = y + sy;
            for (int a = 0; a < 3; ++a) pk.o[a][i] = eye_[a];
            pk.tmax[i] = kRayInf;
          }
          primaryDirections(cam_, rx, ry, kPacketSize, pk.d[0], pk.d[1], pk.d[2]);
          HitPacket hp;
          const PathTally tally(tc);
          intersectPacket(bvh_, pk, active, hp, tc);
          tally.add(tc, c, kPrimaryPacket);
          c.raysPrimary += std::popcount(active);
          for (int i = 0; i < kPacketSize; ++i) {
            if (!((active >> i) & 1)) continue;
            PathRay pr;
            for (int a = 0; a < 3; ++a) {
              pr.ray.o[a] = pk.o[a][i];
              pr.ray.d[a] = pk.d[a][i];
            }
            pr.ray.tmax = kRayInf;
            pr.weight = 1.0f;
            pr.lane = uint16_t(b * kPacketSize + i);
            pr.depth = 0;
            sc.rays.push_back(pr);
            Hit1 h;
            h.t = hp.t[i];
            h.prim = hp.prim[i];
            sc.hits.push_back(h);
            rayCount[pr.lane]++;
          }
        }
        // wavefront: shade this level, trace the next
        bool primary = true;
        while (!sc.rays.empty()) {
          sc.next.clear();
          shadeWavefront<kShadows, kReflect, kRefract>(sc, sc.rays, sc.hits, accum, rayCount, depth,
                                                       primary, c, tc);
          primary = false;
          if (sc.next.empty()) break;
          std::swap(sc.rays, sc.next);
          // the level's rays as one batch (coherent buckets as packets, see intersectRaysCoherent)
          sc.hits.resize(sc.rays.size());
          sc.batch.resize(sc.rays.size());
          for (size_t i = 0; i < sc.rays.size(); ++i) {
            sc.batch[i] = sc.rays[i].ray;
            rayCount[sc.rays[i].lane]++;
          }
          const PathTally tally(tc);
          intersectRaysCoherent(bvh_, sc.batch.data(), sc.hits.data(), sc.batch.size(), tc);
          tally.add(tc, c, kSecondaryPacket);
        }
      }
      for (int b = 0; b < nb; ++b) {
        const int bx = blockX[b], by = blockY[b];
        for (int i = 0; i < kPacketSize; ++i) {
          if (!((activeOf[b] >> i) & 1)) continue;
          const int x = bx + i % kBlock, y = by + i / kBlock, l = b * kPacketSize + i;
          fb.set(x, y, Vec3f(accum[l][0] * invSpp, accum[l][1] * invSpp, accum[l][2] * invSpp));
          fb.depth[size_t(y) * fb.width + x] = depth[l];
          fb.cost[size_t(y) * fb.width + x] = rayCount[l];
        }
      }
    }
  c.nodesVisited = tc.nodes;
  c.triangleTests = tc.triangles;
  c.sphereTests = tc.spheres;
  counters += c;
}

}  // namespace

const CounterGroup& rayCounterGroup() {
  static const CounterGroup group{
      "ray",
      {"primary_packet", "primary_single", "shadow_packet", "shadow_single", "secondary_packet", "secondary_single"},
      [](const Counters& c, nlohmann::json& g, nlohmann::json&) {
        // the share of each ray kind traced by each path
        nlohmann::json share = nlohmann::json::object();
        for (const auto& [kind, slot] : {std::pair{"primary", kPrimaryPacket}, {"shadow", kShadowPacket},
                                         {"secondary", kSecondaryPacket}}) {
          const uint64_t p = c.backend[slot], s = c.backend[slot + 1];
          const double n = double(p + s);
          share[kind] = {{"packet", n > 0 ? double(p) / n : 0.0}, {"single", n > 0 ? double(s) / n : 0.0}};
        }
        g["path_share"] = std::move(share);
      }};
  return group;
}

std::unique_ptr<Backend> createRayBackend(const RayConfig& config) { return std::make_unique<RayBackend>(config); }

}  // namespace tegel

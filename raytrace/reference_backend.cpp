// The reference backend: a scalar, double-precision, recursive (Whitted) ray tracer over a
// median-split BVH (reference_bvh.h), implementing every effect of the scene format exactly
// as docs/scene-format.md states it. It is the ground truth the fast backends are compared against.
//
// Conventions and decisions (docs/scene-format.md "Lighting model", "Recursive ray tracing"):
//  - World space, double precision throughout; lighting through shadeReference with a
//    ShadingSetup whose origin is (0, 0, 0).
//  - Camera: CameraFrame; spp 1 traces the pixel centre (x + 0.5, y + 0.5); spp > 1 takes a
//    stratified nx x ny grid (nx * ny = spp, as square as the divisors allow, nx >= ny) with
//    one jittered sample per stratum, jitter from a hash of (x, y, sample index) only, and
//    averages with a box filter (in sample order, so any thread/tile split gives the same bits).
//  - Shading models on meshes: material "shading" key, else the render setting; --shading
//    (shadingForced) overrides both. Phong: barycentric vertex normals, renormalised (face
//    normal where they vanish). Flat: the lighting model once per triangle at its centroid
//    with the face normal. Gouraud: the lighting model at the three vertices with their
//    normals, interpolated with the hit's barycentrics. The "eye" of flat and Gouraud
//    lighting is the origin of the ray that found the triangle (the camera for primary rays).
//    Flat and Gouraud lighting is unshadowed: the vertex/centroid stage cannot know
//    occlusion inside the triangle (the rasterizer evaluates the same thing). Analytic
//    spheres always use their exact normal per sample.
//  - Shadows: for light l only when kShadows is on and effects.lightShadows[l]; a segment
//    to a point light, a ray towards a directional light; every object occludes (also
//    transparent ones). Secondary rays start at the hit point moved along the geometric
//    normal to the side the new ray leaves by, by 1e-14 * max(|p|, primitive size): about
//    90 ulps, far above the error of the double hit point (a few 1e-16 of its vertices'
//    magnitude, which max(|p|, size) bounds), and far below the size of an object of 1e-4
//    units at 3e6 from the origin (H18).
//    Shadow rays of Phong-shaded triangles start from Hanika's shading position (the point
//    lifted onto the surface the vertex normals imply), so coarse smooth meshes do not show
//    a jagged shadow terminator; ReferenceConfig::terminatorFix (--no-terminator-fix) turns it off.
//  - Whitted: c = c_local + (kr + kt F) c_reflected + kt (1 - F) c_refracted, F the exact
//    unpolarised dielectric Fresnel reflectance (F = 1 under total internal reflection; not
//    used when kt = 0). The geometric normal decides entering (eta = 1/ior) or leaving
//    (eta = ior); directions use the shading normal turned into the geometric normal's
//    hemisphere on the incident side. Mirror reflection (kr) needs kReflection, transmission
//    (kt, with its Fresnel-reflected share) needs kRefraction. max_depth counts bounces; a
//    ray below options.minWeight is not traced; a miss returns the background colour.
//  - cull_backfaces is ignored: it is an optimisation of the other backends that is exact
//    only for closed meshes, and the reference sees both sides (two-sided lighting).
//  - Outputs: fb.rgb linear colour, fb.depth the view depth of the nearest primary hit
//    among the pixel's samples (+inf if all miss), fb.cost the rays traced for the pixel.
#include "raytrace/reference_backend.h"

#include "core/sampling.h"
#include "core/shading.h"
#include "raytrace/reference_bvh.h"

#include <chrono>
#include <cmath>
#include <limits>

namespace tegel {

namespace {

using ref::RefRay;

constexpr double kInf = std::numeric_limits<double>::infinity();
// Secondary-ray offset relative to the hit point's magnitude and its primitive's size (see
// the file comment): double hit points carry ~1e-16 relative error, so 1e-14 clears
// self-hits by two orders of magnitude. The offset must also stay far below the smallest
// object: at 1e-12, a 1e-4-unit box 3e6 from the origin had its shadow rays start 3% of
// its size off the surface, missing contact shadows the ray backend drew.
constexpr double kOffsetScale = 1e-14;

struct Surface {
  Vec3 p;          // hit point (from barycentrics of the world vertices for triangles)
  Vec3 ng;         // unit geometric normal (triangle winding / sphere outward)
  Vec3 ns;         // unit shading normal (not yet oriented)
  double size = 0; // primitive size, for the ray offset
  uint32_t material = 0;
  const ref::RefTriangle* tri = nullptr;  // null for spheres
  double b0 = 0, b1 = 0, b2 = 0;
};

class ReferenceBackend final : public Backend {
 public:
  explicit ReferenceBackend(const ReferenceConfig& cfg) : cfg_(cfg) {}
  const char* name() const override { return "reference"; }

  void prepare(const Scene& scene, const RenderOptions& opt, EffectSet& effects,
               RenderStats& stats) override {
    using Clock = std::chrono::steady_clock;
    scene_ = &scene;
    opt_ = opt;
    effects_ = effects;
    setup_ = ShadingSetup::make(scene, opt.specular, MathMode::Exact, Vec3(0.0));
    background_ = scene.image.background;
    const auto t0 = Clock::now();
    bvh_.build(scene);
    const double buildSeconds = std::chrono::duration<double>(Clock::now() - t0).count();
    strataFor(opt.spp, nx_, ny_);
    fixed_ = opt.aa == AaPattern::Fixed ? fixedPatternOffsets(opt.spp) : std::vector<std::pair<int32_t, int32_t>>{};
    stats.extra["reference"] = {
        {"bvh_nodes", bvh_.nodeCount()},
        {"bvh_leaves", bvh_.leafCount()},
        {"bvh_depth", bvh_.depth()},
        {"bvh_max_leaf_size", ref::RefBvh::kMaxLeafSize},
        {"bvh_build_seconds", buildSeconds},
        {"primitives", bvh_.triangleCount() + scene.spheres.size()},
        {"precision", "double"},
        {"aa_pattern", opt.spp <= 1 ? "pixel centre"
                       : opt.aa == AaPattern::Fixed ? "fixed " + std::to_string(opt.spp) + "x, box filter"
                       : "stratified " + std::to_string(nx_) + "x" + std::to_string(ny_) + " jittered, box filter"},
    };
  }

  // renderTile writes colour, depth and cost at every pixel of the tile: nothing to clear
  uint32_t unclearedChannels() const override { return kChannelRgb | kChannelDepth | kChannelCost; }
  void beginFrame(const CameraFrame& cam, Scheduler&, RenderStats&) override { cam_ = cam; }

  void renderTile(const Tile& tile, Framebuffer& fb, Counters& counters) override {
    const int spp = opt_.spp;
    for (int y = tile.y0; y < tile.y1; ++y)
      for (int x = tile.x0; x < tile.x1; ++x) {
        Vec3 sum(0.0);
        uint32_t rays = 0;
        double depth = kInf;
        for (int s = 0; s < spp; ++s) {
          double sx = 0.5, sy = 0.5;
          samplePosition(fixed_, x, y, s, spp, nx_, ny_, sx, sy);
          const Vec3 d = glm::normalize(cam_.rayDirection(x + sx, y + sy));
          ++counters.raysPrimary;
          ++rays;
          double hitDepth = kInf;
          sum += trace(RefRay::make(cam_.eye, d), 0, 1.0, counters, rays, &hitDepth);
          depth = std::min(depth, hitDepth);
        }
        fb.set(x, y, Vec3f(sum / double(spp)));
        fb.depth[size_t(y) * fb.width + x] = float(depth);
        fb.cost[size_t(y) * fb.width + x] = rays;
      }
  }

 private:
  ShadingModel modelFor(uint32_t material) const {
    if (opt_.shadingForced) return opt_.shading;
    const Material& m = setup_.materials[std::min<size_t>(material, setup_.materials.size() - 1)];
    return m.shading.value_or(opt_.shading);
  }

  Surface surfaceAt(const RefRay& r, const ref::BvhHit& h) const {
    Surface s;
    if (h.prim < bvh_.triangleCount()) {
      const ref::RefTriangle& t = bvh_.triangle(h.prim);
      const Mesh& mesh = scene_->meshes[t.mesh];
      s.tri = &t;
      s.b0 = h.b0;
      s.b1 = h.b1;
      s.b2 = h.b2;
      s.p = h.b0 * t.v0 + h.b1 * t.v1 + h.b2 * t.v2;
      const Vec3 e1 = t.v1 - t.v0, e2 = t.v2 - t.v0;
      s.ng = glm::normalize(glm::cross(e1, e2));
      s.size = std::max({glm::length(e1), glm::length(e2), glm::length(t.v2 - t.v1)});
      s.material = mesh.material;
      s.ns = interpolatedNormal(t, h.b0, h.b1, h.b2, s.ng);
    } else {
      const Sphere& sp = bvh_.sphere(uint32_t(h.prim - bvh_.triangleCount()));
      s.p = r.o + h.t * r.d;
      s.ng = glm::normalize(s.p - sp.center);
      s.ns = s.ng;
      s.size = sp.radius;
      s.material = sp.material;
    }
    return s;
  }

  // Barycentric vertex normals, renormalised; the face normal where they vanish (H15).
  Vec3 interpolatedNormal(const ref::RefTriangle& t, double b0, double b1, double b2,
                          const Vec3& ng) const {
    const Mesh& mesh = scene_->meshes[t.mesh];
    if (mesh.normals.size() != mesh.positions.size()) return ng;
    const auto& ix = mesh.indices[t.face];
    const Vec3 n = b0 * mesh.normals[ix[0]] + b1 * mesh.normals[ix[1]] + b2 * mesh.normals[ix[2]];
    const double len2 = glm::dot(n, n);
    return len2 > 1e-20 ? n / std::sqrt(len2) : ng;
  }

  Vec3 vertexNormal(const ref::RefTriangle& t, int k, const Vec3& ng) const {
    const Mesh& mesh = scene_->meshes[t.mesh];
    if (mesh.normals.size() != mesh.positions.size()) return ng;
    const Vec3& n = mesh.normals[mesh.indices[t.face][k]];
    return glm::dot(n, n) > 1e-20 ? n : ng;
  }

  Vec3 offsetOrigin(const Surface& s, const Vec3& dir) const {
    const double eps = kOffsetScale * std::max(glm::length(s.p), s.size);
    return s.p + (glm::dot(dir, s.ng) >= 0 ? eps : -eps) * s.ng;
  }

  // Shadow-ray origin of a Phong-shaded triangle point: Hanika, "Hacking the Shadow
  // Terminator", Ray Tracing Gems II ch. 4 (2021). The hit point is lifted onto the curved
  // surface the vertex normals imply (the barycentric mix of its projections onto the
  // vertices' tangent planes, where it lies below them); a no-op where the vertex normals
  // equal the face normal, so flat regions keep their exact contact shadows.
  // Vertex normals are turned to the side the ray came from first (see ray_offset.h).
  Vec3 shadingPosition(const Surface& s, const Vec3& rayDir) const {
    const ref::RefTriangle& t = *s.tri;
    const Vec3 v[3] = {t.v0, t.v1, t.v2};
    const double b[3] = {s.b0, s.b1, s.b2};
    const double side = glm::dot(rayDir, s.ng) < 0 ? 1.0 : -1.0;
    Vec3 p = s.p;
    for (int k = 0; k < 3; ++k) {
      Vec3 n = vertexNormal(t, k, s.ng);
      if (glm::dot(n, s.ng) * side < 0) n = -n;
      const double below = std::min(0.0, glm::dot(s.p - v[k], n));
      p -= b[k] * below * n;
    }
    return p;
  }

  // Bit l set when light l reaches p (or is not tested for shadows).
  uint32_t lightMask(const Surface& s, const Vec3& rayDir, Counters& c, uint32_t& rays) const {
    uint32_t mask = ~0u;
    if (!effects_.has(kShadows)) return mask;
    const bool lift = s.tri && cfg_.terminatorFix;
    Surface from = s;
    if (lift) from.p = shadingPosition(s, rayDir);
    for (size_t l = 0; l < setup_.lights.size() && l < size_t(kMaxLights); ++l) {
      if (l >= effects_.lightShadows.size() || !effects_.lightShadows[l]) continue;
      const ShadingLight& L = setup_.lights[l];
      Vec3 dir = L.toLight;
      if (L.point) {
        const Vec3 toL = L.position - from.p;
        const double len = glm::length(toL);
        if (len == 0) continue;  // the light sits on the surface: nothing in between
        dir = toL / len;
      }
      const Vec3 o = offsetOrigin(from, dir);
      const double tMax = L.point ? glm::length(L.position - o) : kInf;
      ++c.raysShadow;
      ++rays;
      if (bvh_.occluded(RefRay::make(o, dir), tMax, c)) mask &= ~(1u << l);
    }
    return mask;
  }

  Vec3 localColour(const RefRay& r, const Surface& s, Counters& c, uint32_t& rays) const {
    const ShadingModel model = s.tri ? modelFor(s.material) : ShadingModel::Phong;
    if (model == ShadingModel::Phong)
      return shadeReference(setup_, s.p, s.ns, -r.d, s.material, lightMask(s, r.d, c, rays));
    const ref::RefTriangle& t = *s.tri;
    if (model == ShadingModel::Flat) {
      const Vec3 centroid = (t.v0 + t.v1 + t.v2) / 3.0;
      return shadeReference(setup_, centroid, s.ng, r.o - centroid, s.material, ~0u);
    }
    // Gouraud: the lighting model at the vertices, interpolated
    const Vec3 c0 = shadeReference(setup_, t.v0, vertexNormal(t, 0, s.ng), r.o - t.v0, s.material, ~0u);
    const Vec3 c1 = shadeReference(setup_, t.v1, vertexNormal(t, 1, s.ng), r.o - t.v1, s.material, ~0u);
    const Vec3 c2 = shadeReference(setup_, t.v2, vertexNormal(t, 2, s.ng), r.o - t.v2, s.material, ~0u);
    return s.b0 * c0 + s.b1 * c1 + s.b2 * c2;
  }

  // Radiance along r; `depth` bounces so far, `weight` the ray's share of the pixel.
  Vec3 trace(const RefRay& r, int depth, double weight, Counters& c, uint32_t& rays,
             double* primaryDepth) const {
    ref::BvhHit h;
    if (!bvh_.intersect(r, kInf, h, c)) return background_;
    const Surface s = surfaceAt(r, h);
    if (primaryDepth) *primaryDepth = glm::dot(s.p - cam_.eye, cam_.forward);
    ++c.samplesShaded;
    Vec3 col = localColour(r, s, c, rays);
    if (depth >= opt_.maxDepth) return col;

    const Material& m = setup_.materials[std::min<size_t>(s.material, setup_.materials.size() - 1)];
    const double kr = effects_.has(kReflection) ? m.reflect : 0.0;
    const double kt = effects_.has(kRefraction) ? m.transmit : 0.0;
    if (kr <= 0 && kt <= 0) return col;

    // incident side: the geometric normal decides entering or leaving
    const bool entering = glm::dot(r.d, s.ng) < 0;
    const Vec3 nFace = entering ? s.ng : -s.ng;
    const ShadingModel model = s.tri ? modelFor(s.material) : ShadingModel::Phong;
    Vec3 n = model == ShadingModel::Flat ? s.ng : s.ns;
    if (glm::dot(n, nFace) < 0) n = -n;

    double F = 0;
    ref::Refraction refr;
    if (kt > 0) {
      refr = ref::refract(r.d, n, entering ? 1.0 / m.ior : m.ior);
      F = refr.fresnel;  // 1 under total internal reflection
    }
    const double wr = kr + kt * F;
    const double wt = kt * (1.0 - F);
    if (wr > 0 && weight * wr >= opt_.minWeight) {
      const Vec3 dir = glm::normalize(ref::reflectDir(r.d, n));
      ++c.raysReflect;
      ++rays;
      col += wr * trace(RefRay::make(offsetOrigin(s, dir), dir), depth + 1, weight * wr, c, rays, nullptr);
    }
    if (kt > 0 && !refr.tir && wt > 0 && weight * wt >= opt_.minWeight) {
      ++c.raysRefract;
      ++rays;
      col += wt * trace(RefRay::make(offsetOrigin(s, refr.dir), refr.dir), depth + 1, weight * wt, c,
                        rays, nullptr);
    }
    return col;
  }

  const Scene* scene_ = nullptr;
  ReferenceConfig cfg_;
  RenderOptions opt_;
  EffectSet effects_;
  ShadingSetup setup_;
  Vec3 background_{0.0};
  ref::RefBvh bvh_;
  CameraFrame cam_;
  int nx_ = 1, ny_ = 1;
  std::vector<std::pair<int32_t, int32_t>> fixed_;  // render.aa fixed: the pattern (core/sampling.h)
};

}  // namespace

std::unique_ptr<Backend> createReferenceBackend(const ReferenceConfig& config) {
  return std::make_unique<ReferenceBackend>(config);
}

}  // namespace tegel

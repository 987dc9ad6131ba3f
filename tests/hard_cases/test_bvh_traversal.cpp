// H2 (docs/hard-cases.md): robust BVH traversal. The BVH8 closest
// hit (single rays and 16-ray packets) must equal the brute-force closest hit over all
// triangles (same primitive, t equal bit for bit) for random rays against Sponza and a
// random soup, and for the special rays that break slab tests: axis-aligned directions with
// +0/-0 components, origins exactly on node-box faces, edges and corners, and
// zero-thickness boxes (axis-aligned quads) hit at 0.01 to 90 degrees.
// Method under test: Ize 2013 far-distance widening and +-0-safe reciprocals
// (raytrace/intersect.h), every SIMD target, 1 and 2 threads.
#include "hard_case_util.h"
#include "raytrace/reference_tracer.h"

#include <set>

namespace tegel {
namespace {

struct Disagreement {
  size_t count = 0, packet = 0, hits = 0;
};

// HC_DEBUG: why the BVH missed the brute-force hit. Prints both primitives' t from the shared
// triangle routine and, for every node on the path from the root to the leaf holding the
// brute-force primitive, the float slab interval as the traversal computes it (Ize-widened
// far distance), against the brute-force t and the BVH's own hit t (the culling bound).
void explainDisagreement(const Bvh8& bvh, const Ray1& r, const Hit1& got, const Hit1& want) {
  const Shear sh = makeShear(r.d);
  auto triT = [&](uint32_t id) {
    for (const PrimRef& p : bvh.prims())
      if (p.id == id) return intersectTriangle(r.o, sh, p.v0, p.v1, p.v2);
    return kRayInf;
  };
  std::printf("  explain: bvh prim %u t %.10g (routine: %.10g), brute prim %u t %.10g (routine: %.10g); "
              "bvh t * widen = %.10g\n", got.prim, got.t, got.prim == kNoHit ? kRayInf : triT(got.prim), want.prim,
              want.t, want.prim == kNoHit ? kRayInf : triT(want.prim), got.t * kSlabWiden);
  if (want.prim == kNoHit) return;
  const Vec3 o(r.o[0], r.o[1], r.o[2]), dir(r.d[0], r.d[1], r.d[2]);
  for (const PrimRef& p : bvh.prims())
    if (p.id == want.prim || p.id == got.prim) {
      ref::TriangleHit h;
      const bool hit = ref::intersectTriangle(ref::RefRay::make(o, glm::normalize(dir)), Vec3(p.v0[0], p.v0[1], p.v0[2]),
                                              Vec3(p.v1[0], p.v1[1], p.v1[2]), Vec3(p.v2[0], p.v2[1], p.v2[2]), 1e300, h);
      std::printf("    prim %u: v0 (%.9g, %.9g, %.9g) v1 (%.9g, %.9g, %.9g) v2 (%.9g, %.9g, %.9g); double hit %d at t %.12g\n",
                  p.id, p.v0[0], p.v0[1], p.v0[2], p.v1[0], p.v1[1], p.v1[2], p.v2[0], p.v2[1], p.v2[2], hit,
                  hit ? h.t / glm::length(dir) : 0.0);
    }
  const auto& nodes = bvh.nodes();
  const auto& prims = bvh.prims();
  std::vector<std::pair<uint32_t, int>> parent(nodes.size(), {UINT32_MAX, -1});
  uint32_t leafNode = UINT32_MAX;
  int leafSlot = -1;
  for (uint32_t n = 0; n < nodes.size(); ++n)
    for (int c = 0; c < nodes[n].numChildren; ++c) {
      if (nodes[n].count[c] == 0) {
        parent[nodes[n].child[c]] = {n, c};
      } else {
        for (uint32_t k = 0; k < nodes[n].count[c]; ++k)
          if (prims[nodes[n].child[c] + k].id == want.prim) { leafNode = n; leafSlot = c; }
      }
    }
  std::vector<std::pair<uint32_t, int>> path;
  for (std::pair<uint32_t, int> at{leafNode, leafSlot}; at.first != UINT32_MAX; at = parent[at.first]) {
    path.push_back(at);
    if (at.first == 0) break;
  }
  for (auto it = path.rbegin(); it != path.rend(); ++it) {
    const Bvh8Node& nd = nodes[it->first];
    const int c = it->second;
    const float lo[3] = {nd.loX[c], nd.loY[c], nd.loZ[c]}, hi[3] = {nd.hiX[c], nd.hiY[c], nd.hiZ[c]};
    float tn = 0.0f, tf = kRayInf;
    for (int a = 0; a < 3; ++a) {
      float t0, t1;
      if (r.d[a] == 0.0f) {
        const bool in = lo[a] <= r.o[a] && r.o[a] <= hi[a];
        t0 = in ? -kRayInf : kRayInf;
        t1 = in ? kRayInf : -kRayInf;
      } else {
        const float inv = slabInv(r.d[a]);
        const float a0 = (lo[a] - r.o[a]) * inv, a1 = (hi[a] - r.o[a]) * inv;
        t0 = std::min(a0, a1);
        t1 = std::max(a0, a1);
      }
      tn = std::max(tn, t0);
      tf = std::min(tf, t1);
    }
    tf *= kSlabWiden;
    double tnExact = 0;  // exact entry in double (the inputs are floats)
    for (int a = 0; a < 3; ++a)
      if (r.d[a] != 0.0f) tnExact = std::max(tnExact, std::min((double(lo[a]) - r.o[a]) / r.d[a], (double(hi[a]) - r.o[a]) / r.d[a]));
    std::printf("    node %u slot %d (%s): box x [%.9g, %.9g] y [%.9g, %.9g] z [%.9g, %.9g]: tnear %.10g (double %.12g) tfar %.10g%s%s\n",
                it->first, c, nd.count[c] ? "leaf" : "inner", lo[0], hi[0], lo[1], hi[1], lo[2], hi[2], tn, tnExact, tf,
                tn <= tf ? "" : "  <- MISSED BY THE SLAB TEST", tn > got.t * kSlabWiden ? "  <- culled by the bvh hit" : "");
  }
}

// BVH (single + packet) against precomputed brute-force hits.
Disagreement compare(const Bvh8& bvh, const std::vector<Ray1>& rays, const std::vector<Hit1>& truth, int threads) {
  std::vector<Hit1> hits;
  Disagreement d;
  hc::traceBoth(bvh, rays, hits, d.packet, threads);
  for (size_t i = 0; i < rays.size(); ++i) {
    if (hits[i].prim != truth[i].prim || hits[i].t != truth[i].t) {
      if (d.count < 3)
        ADD_FAILURE() << "ray " << i << " o " << rays[i].o[0] << "," << rays[i].o[1] << "," << rays[i].o[2]
                      << " d " << rays[i].d[0] << "," << rays[i].d[1] << "," << rays[i].d[2] << ": bvh prim "
                      << hits[i].prim << " t " << hits[i].t << ", brute force prim " << truth[i].prim << " t "
                      << truth[i].t;
      if (d.count < 3 && std::getenv("HC_DEBUG")) explainDisagreement(bvh, rays[i], hits[i], truth[i]);
      ++d.count;
    }
    d.hits += truth[i].prim != kNoHit ? 1 : 0;
  }
  return d;
}

std::vector<Hit1> bruteAll(const BvhInput& in, const std::vector<Ray1>& rays) {
  std::vector<Hit1> out(rays.size());
  hc::parallelRange(rays.size(), 2, [&](size_t b, size_t e) {
    for (size_t i = b; i < e; ++i) out[i] = hc::bruteForce(in, rays[i]);
  });
  return out;
}

void check(const char* what, const BvhInput& in, const std::vector<Ray1>& rays) {
  Bvh8 bvh;
  bvh.build(in, 16, 2);
  const std::vector<Hit1> truth = bruteAll(in, rays);
  hc::forEachConfig([&](const hc::Config& c) {
    const Disagreement d = compare(bvh, rays, truth, c.threads);
    EXPECT_EQ(d.count, 0u) << what;
    EXPECT_EQ(d.packet, 0u) << what << ": packet != single ray";
    EXPECT_GT(d.hits, rays.size() / 10) << what << ": too few hits for the test to mean much";
    std::printf("[measured] H2 %s %s: %zu disagreements / %zu rays (%zu hits)\n", what, c.str().c_str(), d.count,
                rays.size(), d.hits);
  });
}

Mesh sponzaWithFlatQuads() {
  Mesh m = hc::loadObj("sponza.obj");
  // zero-thickness boxes: axis-aligned quads in the planes x = 0.5, y = 2, z = -1
  auto quad = [&](Vec3 a, Vec3 b, Vec3 c, Vec3 d) {
    const uint32_t base = uint32_t(m.positions.size());
    m.positions.insert(m.positions.end(), {a, b, c, d});
    m.indices.push_back({base, base + 1, base + 2});
    m.indices.push_back({base, base + 2, base + 3});
  };
  quad({0.5, 1, -3}, {0.5, 5, -3}, {0.5, 5, 3}, {0.5, 1, 3});
  quad({-6, 2, -3}, {6, 2, -3}, {6, 2, 3}, {-6, 2, 3});
  quad({-6, 1, -1}, {6, 1, -1}, {6, 6, -1}, {-6, 6, -1});
  return m;
}

TEST(H2BvhTraversal, RandomRaysMatchBruteForce) {
  const Mesh sponza = sponzaWithFlatQuads();
  const BvhInput in = hc::bvhInput(sponza);
  std::mt19937 rng(21);
  std::uniform_real_distribution<float> ux(-16, 16), uy(0, 14), uz(-7, 7);
  std::vector<Ray1> rays(hc::scaled(4096, 65536));
  for (Ray1& r : rays) {
    r.o[0] = ux(rng); r.o[1] = uy(rng); r.o[2] = uz(rng);
    hc::randomUnit(rng, r.d);
  }
  check("sponza random", in, rays);
  // a random soup, where brute force is cheap enough for the full count
  BvhInput soup;
  std::uniform_real_distribution<float> u(-1, 1), s(0.01f, 0.15f);
  for (int i = 0; i < 1500; ++i) {
    const float c[3] = {u(rng), u(rng), u(rng)};
    const float size = s(rng);
    for (int k = 0; k < 3; ++k)
      for (int a = 0; a < 3; ++a) soup.triVerts.push_back(c[a] + size * u(rng));
  }
  std::vector<Ray1> soupRays(hc::scaled(100000, 1000000));
  std::uniform_real_distribution<float> uo(-1.5f, 1.5f);
  for (Ray1& r : soupRays) {
    for (float& o : r.o) o = uo(rng);
    hc::randomUnit(rng, r.d);
  }
  check("soup random", soup, soupRays);
}

// Special rays. Set "onFacePlane" = origins exactly on a node-box face, edge or corner with
// the direction component(s) across that boundary exactly +0 or -0 (the ray runs inside the
// face plane); "other" = axis-aligned rays with +-0 components from origins inside boxes
// or on a face with the direction across it, plus rays at the flat quads (zero-thickness
// boxes) at 0.01 to 90 degrees.
void specialRays(const Bvh8& bvh, std::vector<Ray1>& onFacePlane, std::vector<Ray1>& other) {
  std::mt19937 rng(22);
  std::uniform_real_distribution<float> u01(0, 1);
  const auto& nodes = bvh.nodes();
  const size_t perKind = hc::scaled(1500, 20000);
  auto signedZero = [&] { return rng() % 2 ? 0.0f : -0.0f; };
  for (size_t i = 0; i < perKind; ++i) {
    const Bvh8Node& n = nodes[rng() % nodes.size()];
    const int c = int(rng() % n.numChildren);
    const float lo[3] = {n.loX[c], n.loY[c], n.loZ[c]}, hi[3] = {n.hiX[c], n.hiY[c], n.hiZ[c]};
    const int kind = int(i % 3);  // 0: face point, 1: edge point, 2: corner
    Ray1 r;
    for (int a = 0; a < 3; ++a) r.o[a] = lo[a] + (hi[a] - lo[a]) * u01(rng);
    // inside the box: axis-aligned with +-0 components
    for (int a = 0; a < 3; ++a) r.d[a] = signedZero();
    r.d[rng() % 3] = rng() % 2 ? 1.0f : -1.0f;
    other.push_back(r);
    const int fa = int(rng() % 3);
    bool onPlane[3] = {false, false, false};
    r.o[fa] = rng() % 2 ? lo[fa] : hi[fa];
    onPlane[fa] = true;
    if (kind >= 1) { const int ea = (fa + 1) % 3; r.o[ea] = rng() % 2 ? lo[ea] : hi[ea]; onPlane[ea] = true; }
    if (kind == 2) { const int ca = (fa + 2) % 3; r.o[ca] = rng() % 2 ? lo[ca] : hi[ca]; onPlane[ca] = true; }
    // across the face: d[fa] = +-1, the rest +-0
    if (kind == 0) {
      for (int a = 0; a < 3; ++a) r.d[a] = signedZero();
      r.d[fa] = rng() % 2 ? 1.0f : -1.0f;
      other.push_back(r);
    }
    // inside the face plane: the component across it +-0, the others random or +-1
    Ray1 q = r;
    hc::randomUnit(rng, q.d);
    for (int a = 0; a < 3; ++a) if (onPlane[a]) q.d[a] = signedZero();
    if (kind < 2) onFacePlane.push_back(q);
    Ray1 ax = r;
    for (int a = 0; a < 3; ++a) ax.d[a] = signedZero();
    int free = (fa + (kind == 0 ? 1 : 2)) % 3;
    ax.d[free] = rng() % 2 ? 1.0f : -1.0f;
    if (kind == 2) free = fa;  // a corner: every axis is on the boundary
    ax.d[free] = rng() % 2 ? 1.0f : -1.0f;
    onFacePlane.push_back(ax);
  }
  for (const double deg : {0.01, 0.1, 1.0, 10.0, 45.0, 90.0})
    for (size_t i = 0; i < perKind / 4; ++i) {
      const double a = deg * M_PI / 180, ph = 2 * M_PI * u01(rng);
      const Vec3 dir(std::cos(a) * std::cos(ph), -std::sin(a), std::cos(a) * std::sin(ph));  // toward y = 2
      const Vec3 target(-5 + 10 * u01(rng), 2, -2.5 + 5 * u01(rng));
      const Vec3 org = target - 0.5 * dir;
      Ray1 r;
      for (int k = 0; k < 3; ++k) { r.o[k] = float(org[k]); r.d[k] = float(dir[k]); }
      other.push_back(r);
    }
  // a ray in "other" whose origin happens to lie on some node's boundary plane in an axis
  // where its direction is +-0 (axis-aligned walls give many flat boxes) belongs to the
  // first set
  std::set<float> planes[3];
  for (const Bvh8Node& n : nodes)
    for (int c = 0; c < n.numChildren; ++c) {
      planes[0].insert({n.loX[c], n.hiX[c]});
      planes[1].insert({n.loY[c], n.hiY[c]});
      planes[2].insert({n.loZ[c], n.hiZ[c]});
    }
  std::vector<Ray1> kept;
  for (const Ray1& r : other) {
    bool inPlane = false;
    for (int a = 0; a < 3; ++a) inPlane = inPlane || (r.d[a] == 0.0f && planes[a].count(r.o[a]));
    (inPlane ? onFacePlane : kept).push_back(r);
  }
  other.swap(kept);
  for (auto* v : {&onFacePlane, &other})
    while (v->size() % kPacketSize) v->push_back((*v)[v->size() % 7]);
}

TEST(H2BvhTraversal, AxisAlignedSignedZeroRaysAndFlatBoxes) {
  const BvhInput in = hc::bvhInput(sponzaWithFlatQuads());
  Bvh8 bvh;
  bvh.build(in, 16, 2);
  std::vector<Ray1> onFacePlane, other;
  specialRays(bvh, onFacePlane, other);
  check("sponza special (axis-aligned +-0, across faces, flat boxes)", in, other);
}

// Rays inside node-box face planes: direction component(s) across the boundary exactly +-0,
// origin exactly on the box's lo/hi plane. This found a slab-test bug (slabInv(-0) = -1e30
// turned the in-plane slab into [-huge, -0], so the box was culled), fixed by the ray
// backend's owner in 6966f60 / 817ca1e. Open (long run: 4 of 35,248 rays; HC_DEBUG=1 prints
// the path): the brute-force hit's leaf box is entered (computed tnear) after that
// triangle's computed t and after the BVH's own hit t * kSlabWiden, so best-hit culling
// skips it. The watertight test's t carries an absolute error of a few ulps of the vertex
// coordinates relative to the origin (Woop et al. 2013 section 4), which the relative
// widening 1 + 2 gamma(3) does not cover where t is small against the geometry; the hit
// point lies on the box face (in-plane rays along walls). The tracer's culling, not the test.
TEST(H2BvhTraversal, RaysInsideNodeFacePlanes) {
  const BvhInput in = hc::bvhInput(sponzaWithFlatQuads());
  Bvh8 bvh;
  bvh.build(in, 16, 2);
  std::vector<Ray1> onFacePlane, other;
  specialRays(bvh, onFacePlane, other);
  check("sponza rays inside node-box face planes", in, onFacePlane);
}

}  // namespace
}  // namespace tegel

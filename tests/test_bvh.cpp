// BVH build and traversal of the ray backend: closest hit equals brute force on random
// rays (triangles and spheres), any-hit agrees with closest hit, packets equal single rays
// bit for bit at every SIMD target, and the wide nodes are well formed.
#include "core/geometry.h"
#include "core/shading.h"
#include "raytrace/bvh.h"
#include "raytrace/traverse.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>
#include <string>
#include <vector>

namespace tegel {
namespace {

// Random soup of triangles in [-1, 1]^3 plus a few spheres.
BvhInput randomSoup(uint32_t seed, int tris, int spheres) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f), s(0.02f, 0.2f);
  BvhInput in;
  for (int i = 0; i < tris; ++i) {
    float c[3] = {u(rng), u(rng), u(rng)};
    const float size = s(rng);
    for (int k = 0; k < 3; ++k)
      for (int a = 0; a < 3; ++a) in.triVerts.push_back(c[a] + size * u(rng));
  }
  for (int i = 0; i < spheres; ++i) {
    in.sphereCR.insert(in.sphereCR.end(), {u(rng), u(rng), u(rng), s(rng)});
  }
  return in;
}

Hit1 bruteForce(const BvhInput& in, const Ray1& r) {
  Hit1 best;
  const Shear sh = makeShear(r.d);
  const uint32_t nt = uint32_t(in.triangles());
  for (uint32_t i = 0; i < nt + in.spheres(); ++i) {
    float t;
    if (i < nt) {
      const float* v = &in.triVerts[9 * size_t(i)];
      t = intersectTriangle(r.o, sh, v, v + 3, v + 6);
    } else {
      const float* c = &in.sphereCR[4 * size_t(i - nt)];
      t = intersectSphere(r.o, r.d, c, c[3]);
    }
    if (t < r.tmax && (t < best.t || (t == best.t && i < best.prim))) {
      best.t = t;
      best.prim = i;
    }
  }
  return best;
}

// The active lanes of `rp` traced as a packet (closest hit and any hit) against brute force:
// the same primitive, bit-identical t, occluded exactly where there is a hit. ref receives
// the brute-force hits of the active lanes.
void expectPacketMatchesBruteForce(const BvhInput& in, const Bvh8& bvh, const RayPacket& rp, uint32_t active,
                                   const std::string& what, Hit1* ref) {
  HitPacket hp;
  TraversalCounters tc;
  intersectPacket(bvh, rp, active, hp, tc);
  const uint32_t occ = occludedPacket(bvh, rp, active, tc);
  for (int i = 0; i < kPacketSize; ++i) {
    if (!((active >> i) & 1)) continue;
    Ray1 r;
    for (int a = 0; a < 3; ++a) {
      r.o[a] = rp.o[a][i];
      r.d[a] = rp.d[a][i];
    }
    r.tmax = rp.tmax[i];
    ref[i] = bruteForce(in, r);
    ASSERT_EQ(hp.prim[i], ref[i].prim) << what << " lane " << i;
    ASSERT_EQ(hp.t[i], ref[i].t) << what << " lane " << i;
    ASSERT_EQ(((occ >> i) & 1) != 0, ref[i].prim != kNoHit) << what << " lane " << i;
  }
}

Ray1 randomRay(std::mt19937& rng) {
  std::uniform_real_distribution<float> u(-1.5f, 1.5f);
  Ray1 r;
  for (int a = 0; a < 3; ++a) r.o[a] = u(rng);
  float len = 0;
  do {
    for (int a = 0; a < 3; ++a) r.d[a] = u(rng);
    len = std::sqrt(r.d[0] * r.d[0] + r.d[1] * r.d[1] + r.d[2] * r.d[2]);
  } while (len < 0.1f);
  for (int a = 0; a < 3; ++a) r.d[a] /= len;
  return r;
}

TEST(Bvh, WideNodesWellFormed) {
  const BvhInput in = randomSoup(1, 5000, 20);
  Bvh8 bvh;
  bvh.build(in, 16, 2);
  ASSERT_FALSE(bvh.empty());
  // every primitive referenced by exactly one leaf slot and contained in its box
  std::vector<int> seen(bvh.prims().size(), 0);
  for (const Bvh8Node& n : bvh.nodes()) {
    ASSERT_GE(n.numChildren, 1);
    ASSERT_LE(n.numChildren, 8);
    for (int c = 0; c < n.numChildren; ++c) {
      if (n.count[c] == 0) {
        ASSERT_LT(n.child[c], bvh.nodes().size());
        continue;
      }
      ASSERT_LE(n.count[c], kMaxLeafPrims);
      for (uint32_t k = 0; k < n.count[c]; ++k) {
        const PrimRef& p = bvh.prims()[n.child[c] + k];
        seen[n.child[c] + k]++;
        // the leaf's SoA block holds the same primitive in column k (see Bvh8::leafBlock)
        const float* blk = bvh.leafBlock(n.child[c]);
        const uint32_t cnt = n.count[c];
        for (int a = 0; a < 3; ++a) {
          EXPECT_EQ(blk[a * cnt + k], p.v0[a]);
          EXPECT_EQ(blk[(3 + a) * cnt + k], p.v1[a]);
          EXPECT_EQ(blk[(6 + a) * cnt + k], p.v2[a]);
        }
        uint32_t blkId;
        std::memcpy(&blkId, &blk[9 * cnt + k], sizeof(blkId));
        EXPECT_EQ(blkId, p.id);
        if (p.id < bvh.triangleCount()) {
          for (const float* v : {p.v0, p.v1, p.v2}) {
            EXPECT_GE(v[0], n.loX[c]); EXPECT_LE(v[0], n.hiX[c]);
            EXPECT_GE(v[1], n.loY[c]); EXPECT_LE(v[1], n.hiY[c]);
            EXPECT_GE(v[2], n.loZ[c]); EXPECT_LE(v[2], n.hiZ[c]);
          }
        }
      }
    }
  }
  for (int s : seen) EXPECT_EQ(s, 1);
  EXPECT_GT(bvh.stats().sahCost, 0.0);
  EXPECT_GT(bvh.stats().leaves, 0u);
}

TEST(Bvh, BuildIsIndependentOfThreads) {
  const BvhInput in = randomSoup(7, 100000, 5);
  Bvh8 a, b;
  a.build(in, 16, 1);
  b.build(in, 16, 2);
  ASSERT_EQ(a.nodes().size(), b.nodes().size());
  ASSERT_EQ(a.prims().size(), b.prims().size());
  for (size_t i = 0; i < a.prims().size(); ++i) ASSERT_EQ(a.prims()[i].id, b.prims()[i].id);
  EXPECT_EQ(a.stats().sahCost, b.stats().sahCost);
}

TEST(Bvh, ClosestHitMatchesBruteForce) {
  for (int bins : {2, 16, 64}) {
    const BvhInput in = randomSoup(2 + bins, 3000, 30);
    Bvh8 bvh;
    bvh.build(in, bins, 2);
    std::mt19937 rng(99);
    TraversalCounters tc;
    int hits = 0;
    for (int i = 0; i < 3000; ++i) {
      Ray1 r = randomRay(rng);
      if (i % 3 == 0) r.tmax = 1.0f;
      const Hit1 ref = bruteForce(in, r);
      Hit1 h;
      intersectRays(bvh, &r, &h, 1, tc);
      ASSERT_EQ(h.prim, ref.prim) << "ray " << i << " bins " << bins;
      ASSERT_EQ(h.t, ref.t);
      uint8_t occ = 0;
      occludedRays(bvh, &r, &occ, 1, tc);
      ASSERT_EQ(occ != 0, ref.prim != kNoHit) << "ray " << i;
      hits += ref.prim != kNoHit;
    }
    EXPECT_GT(hits, 500);
    EXPECT_GT(tc.nodes, 0u);
  }
}

// Single rays in batches (intersectRays / occludedRays with n > 1: rays taken two at a time,
// interleaved; any hit tests the leaf that occluded a lane's previous ray first) against
// brute force (closest hit: the same primitive and bit-identical t), at every SIMD target: shadow-like runs of neighbouring rays toward one point (many occluded, and
// occluded by the same leaf), mixed with random rays of every dominant axis, rays with a
// zero direction component (the single-ray fallback), spheres, and odd batch lengths.
TEST(Bvh, BatchedSingleRaysMatchBruteForceAtEveryTarget) {
  const BvhInput in = randomSoup(11, 4000, 20);
  Bvh8 bvh;
  bvh.build(in, 16, 2);
  std::mt19937 rng(21);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  std::vector<Ray1> rays;
  std::vector<uint8_t> expect;
  std::vector<Hit1> expectHit;
  const float light[3] = {0.3f, 2.5f, -0.4f};
  for (int i = 0; i < 4000; ++i) {
    Ray1 r;
    if (i % 5 == 4) {
      r = randomRay(rng);
      if (i % 15 == 4) r.d[i % 3] = 0.0f;
      if (i % 10 == 9) r.tmax = 0.7f;
    } else {  // from a jittered grid point toward the light, ending at it
      const float o[3] = {float(i % 40) / 20.0f - 1.0f + 0.01f * u(rng), -1.2f, float(i / 40 % 40) / 20.0f - 1.0f};
      float len = 0;
      for (int a = 0; a < 3; ++a) {
        r.o[a] = o[a];
        r.d[a] = light[a] - o[a];
        len += r.d[a] * r.d[a];
      }
      len = std::sqrt(len);
      for (int a = 0; a < 3; ++a) r.d[a] /= len;
      r.tmax = len;
    }
    rays.push_back(r);
    expectHit.push_back(bruteForce(in, r));
    expect.push_back(expectHit.back().prim != kNoHit ? 1 : 0);
  }
  int occludedCount = 0;
  for (uint8_t e : expect) occludedCount += e;
  ASSERT_GT(occludedCount, 500);
  ASSERT_LT(occludedCount, 3500);
  for (const std::string& target : simdTargets())
  for (const RayPairing pairing : {RayPairing::Always, RayPairing::Never, RayPairing::Auto}) {
    ASSERT_TRUE(forceSimdTarget(target));
    setRayPairing(pairing);
    for (size_t batch : {size_t(1), size_t(2), size_t(7), size_t(64)}) {
      std::vector<uint8_t> occ(rays.size(), 2);
      TraversalCounters tc, tc2;
      for (size_t i = 0; i < rays.size(); i += batch)
        occludedRays(bvh, &rays[i], &occ[i], std::min(batch, rays.size() - i), tc);
      for (size_t i = 0; i < rays.size(); ++i)
        ASSERT_EQ(occ[i], expect[i]) << target << " pairing " << int(pairing) << " batch " << batch << " ray " << i;
      // the counters are a function of the batches alone
      std::vector<uint8_t> occ2(rays.size(), 2);
      for (size_t i = 0; i < rays.size(); i += batch)
        occludedRays(bvh, &rays[i], &occ2[i], std::min(batch, rays.size() - i), tc2);
      EXPECT_EQ(tc.nodes, tc2.nodes);
      EXPECT_EQ(tc.triangles, tc2.triangles);
      EXPECT_GT(tc.nodes, 0u);
      std::vector<Hit1> hits(rays.size());
      for (size_t i = 0; i < rays.size(); i += batch)
        intersectRays(bvh, &rays[i], &hits[i], std::min(batch, rays.size() - i), tc);
      for (size_t i = 0; i < rays.size(); ++i) {
        ASSERT_EQ(hits[i].prim, expectHit[i].prim) << target << " pairing " << int(pairing) << " batch " << batch << " ray " << i;
        ASSERT_EQ(hits[i].t, expectHit[i].t) << target << " batch " << batch << " ray " << i;
      }
    }
  }
  setRayPairing(RayPairing::Auto);
  forceSimdTarget("");
}

// Packets against single rays: same hit and bit-identical t, at every SIMD target, for
// coherent packets (pinhole bundles) and incoherent ones (mixed dominant axes), with NaN/Inf
// lanes, zero direction components and nearly empty packets among them.
TEST(Bvh, PacketsEqualSingleRaysAtEveryTarget) {
  const BvhInput in = randomSoup(3, 4000, 10);
  Bvh8 bvh;
  bvh.build(in, 16, 2);
  for (const std::string& target : simdTargets()) {
    ASSERT_TRUE(forceSimdTarget(target));
    std::mt19937 rng(5);
    for (int p = 0; p < 300; ++p) {
      RayPacket rp;
      const bool coherent = p % 2 == 0;
      const Ray1 base = randomRay(rng);
      std::uniform_real_distribution<float> jit(-0.05f, 0.05f);
      for (int i = 0; i < kPacketSize; ++i) {
        Ray1 r = coherent ? base : randomRay(rng);
        if (coherent)
          for (int a = 0; a < 3; ++a) r.d[a] += jit(rng);
        for (int a = 0; a < 3; ++a) {
          rp.o[a][i] = r.o[a];
          rp.d[a][i] = r.d[a];
        }
        rp.tmax[i] = (p % 5 == 0) ? 0.7f : kRayInf;
      }
      // lanes the packet kernel must drop or hand to single rays (see PacketLanesImpl):
      // NaN/Inf origins and directions, NaN tmax, direction components of +-0, and packets
      // with fewer than 4 live lanes
      if (p % 3 == 1) {
        const float specials[] = {NAN, INFINITY, -INFINITY};
        // every kind in coherent (p % 6 == 4) and incoherent packets, every special value
        const int lane = p % kPacketSize, kind = (p / 6) % 5, axis = (p / 2) % 3;
        const float special = specials[(p / 30) % 3];
        if (kind == 0) rp.o[axis][lane] = special;
        else if (kind == 1) rp.d[axis][lane] = special;
        else if (kind == 2) rp.tmax[lane] = NAN;
        else rp.d[axis][lane] = kind == 3 ? 0.0f : -0.0f;
      }
      const uint32_t active = (p % 7 == 0) ? 0x5a5au : (p % 11 == 0) ? 0x0421u : 0xffffu;
      HitPacket hp;
      TraversalCounters tc;
      intersectPacket(bvh, rp, active, hp, tc);
      const uint32_t occ = occludedPacket(bvh, rp, active, tc);
      for (int i = 0; i < kPacketSize; ++i) {
        if (!((active >> i) & 1)) {
          EXPECT_EQ(hp.prim[i], kNoHit);
          EXPECT_EQ((occ >> i) & 1, 0u);
          continue;
        }
        Ray1 r;
        for (int a = 0; a < 3; ++a) {
          r.o[a] = rp.o[a][i];
          r.d[a] = rp.d[a][i];
        }
        r.tmax = rp.tmax[i];
        Hit1 h;
        intersectRays(bvh, &r, &h, 1, tc);
        ASSERT_EQ(hp.prim[i], h.prim) << target << " packet " << p << " lane " << i;
        ASSERT_EQ(hp.t[i], h.t) << target << " packet " << p << " lane " << i;
        ASSERT_EQ(((occ >> i) & 1) != 0, h.prim != kNoHit) << target << " packet " << p;
      }
    }
  }
  forceSimdTarget("");
}

// Many identical primitives (coincident centroids) and a deep, unbalanced distribution.
// Packets whose rays share direction signs but not origins (shadow rays of a tile toward a
// light, rays converging on a point) take the frustum traversal, whose bounds come from the
// lanes' extreme origins and reciprocal directions: every lane must still get its
// brute-force closest hit and its any-hit answer, at every SIMD target.
TEST(Bvh, FrustumPacketsWithSpreadOriginsMatchBruteForce) {
  const BvhInput in = randomSoup(11, 4000, 10);
  Bvh8 bvh;
  bvh.build(in, 16, 2);
  for (const std::string& target : simdTargets()) {
    ASSERT_TRUE(forceSimdTarget(target));
    std::mt19937 rng(17);
    std::uniform_real_distribution<float> u(-1.5f, 1.5f), spread(-0.3f, 0.3f);
    int hits = 0, occluded = 0;
    for (int p = 0; p < 200; ++p) {
      const float base[3] = {u(rng), u(rng), u(rng)};
      const float target3[3] = {u(rng), u(rng), u(rng)};
      const bool shadow = p % 2 == 0;  // tmax at the target point, like a point light
      RayPacket rp;
      for (int i = 0; i < kPacketSize; ++i) {
        float d[3], len = 0;
        for (int a = 0; a < 3; ++a) {
          rp.o[a][i] = base[a] + spread(rng);
          d[a] = target3[a] - rp.o[a][i];
          len += d[a] * d[a];
        }
        len = std::sqrt(len);
        for (int a = 0; a < 3; ++a) rp.d[a][i] = d[a] / len;
        rp.tmax[i] = shadow ? len : kRayInf;
      }
      const uint32_t active = (p % 5 == 0) ? 0x0ff0u : 0xffffu;
      Hit1 ref[kPacketSize];
      ASSERT_NO_FATAL_FAILURE(expectPacketMatchesBruteForce(
          in, bvh, rp, active, target + " packet " + std::to_string(p), ref));
      for (int i = 0; i < kPacketSize; ++i) {
        if (!((active >> i) & 1)) continue;
        hits += ref[i].prim != kNoHit;
        occluded += ref[i].prim != kNoHit;
      }
    }
    EXPECT_GT(hits, 300) << target;
    EXPECT_GT(occluded, 100) << target;
  }
  forceSimdTarget("");
}

// Spheres in packets (their test runs in double SIMD lanes, see PacketTraverser::sphere):
// every lane's t equals intersectSphere()'s bit for bit, at every SIMD target, for coherent
// packets from outside and from inside spheres (the far root), toward a point light (tmax)
// and with lanes aimed at sphere silhouettes, where the discriminant is about zero.
TEST(Bvh, PacketSpheresEqualScalarTestAtEveryTarget) {
  std::mt19937 rng(41);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f), rad(0.02f, 0.3f);
  BvhInput in;
  for (int i = 0; i < 300; ++i) in.sphereCR.insert(in.sphereCR.end(), {u(rng), u(rng), u(rng), rad(rng)});
  in.sphereCR.insert(in.sphereCR.end(), {0.05f, -0.02f, 0.01f, 3.0f});  // around every origin below
  in.triVerts = {-2.5f, -1.2f, -2.5f, 2.5f, -1.2f, -2.5f, 0.0f, -1.2f, 2.5f};
  Bvh8 bvh;
  bvh.build(in, 16, 2);
  const uint32_t nt = uint32_t(in.triangles());
  for (const std::string& target : simdTargets()) {
    ASSERT_TRUE(forceSimdTarget(target));
    std::mt19937 r2(7);
    int sphereHits = 0, grazing = 0;
    for (int p = 0; p < 400; ++p) {
      RayPacket rp;
      const float o[3] = {1.4f * u(r2), 1.4f * u(r2), 1.4f * u(r2)};
      const int aim = int(r2() % 300);  // a sphere the packet looks at
      const float* c = &in.sphereCR[4 * size_t(aim)];
      for (int i = 0; i < kPacketSize; ++i) {
        float d[3], len = 0;
        for (int a = 0; a < 3; ++a) d[a] = c[a] - o[a] + 0.2f * c[3] * u(r2);
        if (i % 4 == 3) {  // toward the silhouette: offset by r perpendicular to the view line
          float v[3] = {c[0] - o[0], c[1] - o[1], c[2] - o[2]};
          const float w[3] = {v[1] - v[2], v[2] - v[0], v[0] - v[1]};  // perpendicular to v
          const float wl = std::sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
          for (int a = 0; a < 3; ++a) d[a] = v[a] + c[3] * w[a] / wl * (1.0f + 1e-6f * u(r2));
        }
        for (float x : d) len += x * x;
        len = std::sqrt(len);
        for (int a = 0; a < 3; ++a) {
          rp.o[a][i] = o[a];
          rp.d[a][i] = d[a] / len;
        }
        rp.tmax[i] = p % 3 == 0 ? 0.5f + 2.0f * std::abs(u(r2)) : kRayInf;
      }
      const uint32_t active = p % 7 == 0 ? 0x7ff7u : 0xffffu;
      Hit1 ref[kPacketSize];
      ASSERT_NO_FATAL_FAILURE(expectPacketMatchesBruteForce(
          in, bvh, rp, active, target + " packet " + std::to_string(p), ref));
      for (int i = 0; i < kPacketSize; ++i) {
        if (!((active >> i) & 1)) continue;
        sphereHits += ref[i].prim != kNoHit && ref[i].prim >= nt;
        grazing += i % 4 == 3 && ref[i].prim == nt + uint32_t(aim);
      }
    }
    EXPECT_GT(sphereHits, 4000) << target;
    EXPECT_GT(grazing, 30) << target;  // silhouette lanes that hit their sphere (51 here)
  }
  // roots beyond float range (tiny directions): a miss on every path and target (Highway's
  // double-to-float demotion saturates to FLT_MAX on the scalar target; found in review)
  BvhInput one;
  one.sphereCR = {0.0f, 0.0f, 0.0f, 1.0f};
  Bvh8 ob;
  ob.build(one, 16, 1);
  for (const std::string& target : simdTargets()) {
    ASSERT_TRUE(forceSimdTarget(target));
    for (const float dx : {1e-39f, 3e-39f, 1e-38f, 1e-30f}) {
      RayPacket rp;
      std::vector<Ray1> batch(kPacketSize);
      for (int i = 0; i < kPacketSize; ++i) {
        const float o[3] = {-1.5f, 1e-5f * float(i), 1e-5f}, d[3] = {dx, 1e-45f, 1e-45f};
        for (int a = 0; a < 3; ++a) {
          rp.o[a][i] = batch[i].o[a] = o[a];
          rp.d[a][i] = batch[i].d[a] = d[a];
        }
        rp.tmax[i] = batch[i].tmax = kRayInf;
      }
      HitPacket hp;
      TraversalCounters tc;
      intersectPacket(ob, rp, 0xffffu, hp, tc);
      std::vector<Hit1> single(kPacketSize), coherent(kPacketSize);
      intersectRays(ob, batch.data(), single.data(), batch.size(), tc);
      intersectRaysCoherent(ob, batch.data(), coherent.data(), batch.size(), tc);
      for (int i = 0; i < kPacketSize; ++i) {
        const float ref = intersectSphere(batch[i].o, batch[i].d, one.sphereCR.data(), 1.0f);
        if (dx < 2e-39f) {
          EXPECT_EQ(ref, kRayInf) << "root beyond float range is a miss";
        }
        ASSERT_EQ(single[i].t, ref) << target << " dx " << dx << " lane " << i;
        ASSERT_EQ(hp.t[i], ref) << target << " dx " << dx << " lane " << i;
        ASSERT_EQ(coherent[i].t, ref) << target << " dx " << dx << " lane " << i;
      }
    }
  }
  forceSimdTarget("");
}

// intersectRaysCoherent (a wavefront's secondary rays: buckets of the same octant and
// dominant axis as packets, the rest as single rays) gives intersectRays()'s hits bit for bit,
// at every SIMD target, for batches of bundles and random rays of every length, including
// buckets just under and over the packet threshold and zero direction components.
TEST(Bvh, CoherentBatchesEqualSingleRaysAtEveryTarget) {
  const BvhInput in = randomSoup(23, 3000, 30);
  Bvh8 bvh;
  bvh.build(in, 16, 2);
  std::mt19937 rng(9);
  std::uniform_real_distribution<float> jit(-0.08f, 0.08f);
  std::vector<Ray1> rays;
  while (rays.size() < 1500) {
    const Ray1 base = randomRay(rng);
    const int bundle = int(rng() % 40);  // 0..39 rays around one direction
    for (int i = 0; i < bundle; ++i) {
      Ray1 r = base;
      for (int a = 0; a < 3; ++a) {
        r.o[a] += jit(rng);
        r.d[a] += jit(rng);
      }
      if (i == 5) r.d[1] = 0.0f;
      if (i % 9 == 8) r.tmax = 0.6f;
      rays.push_back(r);
    }
    rays.push_back(randomRay(rng));
  }
  std::vector<Hit1> expect(rays.size());
  TraversalCounters tc;
  intersectRays(bvh, rays.data(), expect.data(), rays.size(), tc);
  int hits = 0;
  for (const Hit1& h : expect) hits += h.prim != kNoHit;
  ASSERT_GT(hits, 300);
  for (const std::string& target : simdTargets()) {
    ASSERT_TRUE(forceSimdTarget(target));
    for (size_t batch : {size_t(3), size_t(7), size_t(8), size_t(33), size_t(200), rays.size()}) {
      std::vector<Hit1> got(rays.size());
      TraversalCounters c1, c2;
      for (size_t i = 0; i < rays.size(); i += batch)
        intersectRaysCoherent(bvh, &rays[i], &got[i], std::min(batch, rays.size() - i), c1);
      for (size_t i = 0; i < rays.size(); ++i) {
        ASSERT_EQ(got[i].prim, expect[i].prim) << target << " batch " << batch << " ray " << i;
        ASSERT_EQ(got[i].t, expect[i].t) << target << " batch " << batch << " ray " << i;
      }
      for (size_t i = 0; i < rays.size(); i += batch)  // the counters are a function of the batches
        intersectRaysCoherent(bvh, &rays[i], &got[i], std::min(batch, rays.size() - i), c2);
      EXPECT_EQ(c1.nodes, c2.nodes);
      EXPECT_EQ(c1.triangles, c2.triangles);
    }
  }
  forceSimdTarget("");
}

// occludedRaysCoherent (a batch of shadow rays bucketed like intersectRaysCoherent) gives
// occludedRays()'s answers, at every SIMD target and batch length; its work counters are a
// function of the batches, and the path counters add up to the rays.
TEST(Bvh, CoherentShadowBatchesEqualSingleRaysAtEveryTarget) {
  const BvhInput in = randomSoup(29, 3000, 30);
  Bvh8 bvh;
  bvh.build(in, 16, 2);
  std::mt19937 rng(13);
  std::uniform_real_distribution<float> jit(-0.08f, 0.08f), len(0.05f, 2.0f);
  std::vector<Ray1> rays;
  while (rays.size() < 1500) {
    const Ray1 base = randomRay(rng);
    const int bundle = int(rng() % 40);
    for (int i = 0; i < bundle; ++i) {
      Ray1 r = base;
      for (int a = 0; a < 3; ++a) {
        r.o[a] += jit(rng);
        r.d[a] += jit(rng);
      }
      if (i == 5) r.d[2] = 0.0f;
      r.tmax = i % 3 == 0 ? kRayInf : len(rng);
      rays.push_back(r);
    }
    rays.push_back(randomRay(rng));
  }
  std::vector<uint8_t> expect(rays.size());
  TraversalCounters tc;
  for (size_t i = 0; i < rays.size(); ++i) occludedRays(bvh, &rays[i], &expect[i], 1, tc);
  size_t occluded = 0;
  for (uint8_t o : expect) occluded += o;
  ASSERT_GT(occluded, 200u);
  ASSERT_LT(occluded, rays.size() - 200);
  for (const std::string& target : simdTargets()) {
    ASSERT_TRUE(forceSimdTarget(target));
    for (size_t batch : {size_t(3), size_t(8), size_t(33), size_t(64), rays.size()}) {
      std::vector<uint8_t> got(rays.size(), 2);
      TraversalCounters c1, c2;
      for (size_t i = 0; i < rays.size(); i += batch)
        occludedRaysCoherent(bvh, &rays[i], &got[i], std::min(batch, rays.size() - i), c1);
      for (size_t i = 0; i < rays.size(); ++i)
        ASSERT_EQ(got[i], expect[i]) << target << " batch " << batch << " ray " << i;
      EXPECT_EQ(c1.packetRays + c1.singleRays, rays.size());
      if (batch >= 33) EXPECT_GT(c1.packetRays, rays.size() / 4) << target << " batch " << batch;
      for (size_t i = 0; i < rays.size(); i += batch)
        occludedRaysCoherent(bvh, &rays[i], &got[i], std::min(batch, rays.size() - i), c2);
      EXPECT_EQ(c1.nodes, c2.nodes);
      EXPECT_EQ(c1.triangles, c2.triangles);
    }
  }
  forceSimdTarget("");
}

TEST(Bvh, DegenerateInputs) {
  BvhInput in;
  for (int i = 0; i < 200; ++i)
    in.triVerts.insert(in.triVerts.end(), {0, 0, 0, 1, 0, 0, 0, 1, 0});
  for (int i = 0; i < 200; ++i) {  // geometric series of sizes
    const float s = std::ldexp(1.0f, -i / 4);
    in.triVerts.insert(in.triVerts.end(), {s, s, 1, s + s, s, 1, s, s + s, 1});
  }
  Bvh8 bvh;
  bvh.build(in, 16, 2);
  Ray1 r;
  r.o[0] = 0.25f; r.o[1] = 0.25f; r.o[2] = -1;
  r.d[0] = 0; r.d[1] = 0; r.d[2] = 1;
  Hit1 h;
  TraversalCounters tc;
  intersectRays(bvh, &r, &h, 1, tc);
  EXPECT_EQ(h.prim, 0u);  // ties go to the lowest id
  EXPECT_EQ(h.t, 1.0f);
}

TEST(Bvh, EmptyScene) {
  BvhInput in;
  Bvh8 bvh;
  bvh.build(in, 16, 1);
  Ray1 r;
  r.o[0] = r.o[1] = r.o[2] = 0;
  r.d[0] = 1; r.d[1] = 0; r.d[2] = 0;
  Hit1 h;
  TraversalCounters tc;
  intersectRays(bvh, &r, &h, 1, tc);
  EXPECT_EQ(h.prim, kNoHit);
}

}  // namespace
}  // namespace tegel

namespace tegel {
namespace {

// Bug fix (hard case H2, rays inside node face planes): a direction component of exactly
// +-0 with the origin exactly on a node box's face plane lost the box ((lo - o) * inv = 0
// became the exit distance), and ties at the best distance could skip a lower id.
TEST(Bvh, ZeroDirectionRayInNodeFacePlaneHits) {
  BvhInput in;
  // a column of unit quads in z = 1..8, all with a face at x = 0 and y = 0
  for (int k = 0; k < 8; ++k) {
    const float z = 1.0f + float(k);
    in.triVerts.insert(in.triVerts.end(), {0, 0, z, 1, 0, z, 1, 1, z});
    in.triVerts.insert(in.triVerts.end(), {0, 0, z, 1, 1, z, 0, 1, z});
  }
  Bvh8 bvh;
  bvh.build(in, 16, 1);
  TraversalCounters tc;
  for (float sx : {0.0f, -0.0f})
    for (float x : {0.0f, 1.0f}) {
      Ray1 r;
      r.o[0] = x; r.o[1] = 0.5f; r.o[2] = 0.0f;
      r.d[0] = sx; r.d[1] = -0.0f; r.d[2] = 1.0f;
      const Hit1 ref = bruteForce(in, r);
      Hit1 h;
      intersectRays(bvh, &r, &h, 1, tc);
      ASSERT_NE(ref.prim, kNoHit);
      EXPECT_EQ(h.prim, ref.prim) << "x " << x << " dx " << sx;
      EXPECT_EQ(h.t, ref.t);
      uint8_t occ = 0;
      occludedRays(bvh, &r, &occ, 1, tc);
      EXPECT_EQ(occ, 1);
    }
}

}  // namespace
}  // namespace tegel

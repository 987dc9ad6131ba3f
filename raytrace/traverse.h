// Wide-BVH traversal: closest hit (`intersect…`) and any hit (`occluded…`), for packets of
// kPacketSize coherent rays (primary rays of a 4x4 pixel block, shadow rays of 16 hits
// toward one light) and for single incoherent rays; a wavefront's reflection and refraction
// rays go by coherence (intersectRaysCoherent: buckets of one octant and dominant axis as
// packets, the rest as single rays).
// Kernels are compiled by Google Highway for every x86 target (AVX-512, AVX2, SSE4,
// scalar) and dispatched at run time, as the lighting kernels are.
//
// Packets: the 16 rays run across SIMD lanes (one AVX-512 vector, two AVX2 or four SSE4
// vectors). When the live rays agree on the direction sign of every axis (nearly every
// coherent packet), traversal is by frustum: one 8-lane interval test per wide node bounds
// the slab distances of all rays at once, conservatively in float (see makeFrustum() in
// packet_traverse-inl.h), children near to far by that bound; a leaf the frustum admits is
// tested ray by ray against its box before its triangles (Reshetov, Soupikov and Hurley
// 2005; Embree's intersectCoherent). Otherwise each wide node tests all children against
// all live rays and visits a child if any ray hits its box, near to far by the packet's
// smallest entry distance (Wald, Slusallek, Benthin and Wagner 2001, "Interactive Rendering
// with Coherent Ray Tracing"). Dead lanes carry tmax = -1, so no box or triangle test
// accepts them. Both ways every ray tests every triangle its own slab test would reach, so
// the hits are the same.
// The watertight test needs one shear axis per packet: a packet whose rays disagree on the
// dominant axis (rare: a line across the image) is traced ray by ray, which gives the same
// result bit for bit.
// Single rays: one 8-lane slab test per node over the SoA child boxes (near and far planes
// picked by the direction signs, see SingleNodeTest in single_traverse-inl.h), the nearest hit child
// next without a stack round trip, the others pushed far to near (and prefetched). A batch
// (intersectRays(), occludedRays()) is traced two rays of the same dominant axis at a time,
// their traversals interleaved node by node so that their cache misses overlap; any-hit rays
// start with the leaf that occluded the previous ray of their lane.
// Results never depend on the path: distances are computed by the same operations
// (raytrace/intersect.h), ties go to the lower primitive id, and node culling is
// conservative (tnear <= tbest * kSlabWiden + cullSlack(), not <: the slack covers the
// absolute error of a triangle's computed t, see intersect.h).
#pragma once

#include "raytrace/bvh.h"
#include "raytrace/intersect.h"

#include <cstddef>
#include <cstdint>

namespace tegel {

constexpr int kPacketSize = 16;  // K: rays per packet (4x4 pixels)

// Work counters per ray: a packet's node visit counts once for every live ray in it, as do
// its triangle and sphere tests, so the figures compare with single-ray traversal.
// packetRays / singleRays: the rays each call traced as packets (the frustum or per-lane
// packet walk) and as single rays (incoherent, or the fallback of a packet whose rays
// disagree on the shear axis, have a zero direction component, or are too few).
struct TraversalCounters {
  uint64_t nodes = 0, triangles = 0, spheres = 0;
  uint64_t packetRays = 0, singleRays = 0;
};

// SoA packet in BVH space; o[axis][lane], d[axis][lane]. Only lanes set in the active mask
// are traced; hits are accepted for t in (0, tmax).
struct alignas(64) RayPacket {
  float o[3][kPacketSize];
  float d[3][kPacketSize];
  float tmax[kPacketSize];
};

struct alignas(64) HitPacket {
  float t[kPacketSize];
  uint32_t prim[kPacketSize];  // kNoHit on a miss
};

// Whether intersectRays() / occludedRays() trace two rays at a time (see traverse_simd.cpp):
// Auto pairs on BVHs larger than the cache (16 MB of nodes and leaves), where traversal
// waits on memory. Always / Never are for tests and measurements; results are the same.
enum class RayPairing { Auto, Always, Never };
void setRayPairing(RayPairing mode);

// Closest hits of n single rays.
void intersectRays(const Bvh8& bvh, const Ray1* rays, Hit1* hits, size_t n, TraversalCounters& tc);
// Closest hits of n rays of unknown coherence (a wavefront's reflection and refraction
// rays): rays whose directions share octant and dominant axis, at least kMinCoherentRays
// of them, are traced as packets of up to kPacketSize in batch order, the others as single
// rays. The hits are those of intersectRays() bit for bit (packets equal single rays); the
// work counters depend only on the batch.
constexpr int kMinCoherentRays = 8;
void intersectRaysCoherent(const Bvh8& bvh, const Ray1* rays, Hit1* hits, size_t n, TraversalCounters& tc);
// Any hit of n rays of unknown coherence, bucketed as intersectRaysCoherent() does (a batch of
// shadow rays: coherent buckets as packets, the rest as single rays through occludedRays()):
// the answers are occludedRays()'s; the work counters depend only on the batch.
void occludedRaysCoherent(const Bvh8& bvh, const Ray1* rays, uint8_t* occluded, size_t n, TraversalCounters& tc);
// Any hit in (0, tmax) of n single rays: occluded[i] = 1 or 0. Each ray first tests the
// leaf that occluded the previous ray of the batch (coherent shadow rays of neighbouring
// pixels often end in the same leaf), then, on a miss, traverses from the root; the work
// counters depend on the batch's order, the answers do not.
void occludedRays(const Bvh8& bvh, const Ray1* rays, uint8_t* occluded, size_t n,
                  TraversalCounters& tc);
// Closest hits of the active lanes of a packet (inactive lanes: t = inf, prim = kNoHit).
void intersectPacket(const Bvh8& bvh, const RayPacket& rays, uint32_t active, HitPacket& hits,
                     TraversalCounters& tc);
// Bit i set: lane i (active) is occluded.
uint32_t occludedPacket(const Bvh8& bvh, const RayPacket& rays, uint32_t active,
                        TraversalCounters& tc);

}  // namespace tegel

// Refinement of triangles that are large against their distance from the BVH-space origin,
// before the ray backend builds its BVH.
//
// The ray backend works in float, in a space whose origin is near the eye. A triangle's
// float hit point, and the distance the watertight test computes for it, are off by a few
// units of 2^-24 times the magnitude of its vertices, not of the hit point. A 2e4-unit floor
// seen from 1.6 units above it gives hit points next to the eye with the error of
// coordinates of 1e4: secondary rays must then start far off the surface (displaced
// shadows, wrong refraction), or they hit the floor again. Splitting such triangles until
// no triangle's longest edge exceeds kSplitRatio times its distance from the origin keeps
// the error of every hit within a small factor of its own distance (hard case H18).
//
// The refinement is conforming: a triangle is split into 2, 3 or 4 by the midpoints of
// those of its edges that any triangle marked (all three edges of every triangle the rule
// selects), so neighbours share the new vertices and the mesh stays watertight; the rule is
// applied again to the new triangles until none is selected. Midpoints are computed in
// double from the double endpoints, in a symmetric way, so both sides of an edge agree.
// Edges shorter than minEdge are never split (it bounds the work where the origin lies on a
// surface). Each output triangle records its original triangle and the original
// barycentrics of its corners, for flat and Gouraud shading and the rasterizer-compatible
// texture rules that are defined per original triangle.
#pragma once

#include "core/types.h"

#include <array>
#include <cstdint>
#include <vector>

namespace tegel {

constexpr double kSplitRatio = 8.0;

struct SplitResult {
  // the refined triangles (indices into the positions, which gained the new vertices)
  std::vector<std::array<uint32_t, 3>> tris;
  std::vector<uint32_t> parent;                 // original triangle of each output triangle
  std::vector<std::array<Vec3, 3>> cornerBary;  // original barycentrics of its corners
  size_t splitOriginals = 0;                    // original triangles that were refined
};

// positions/normals: one entry per vertex, BVH space (origin at (0, 0, 0)); new vertices are
// appended (normals: the mean of the edge's endpoint normals). Returns an empty result
// (splitOriginals = 0, tris empty) when no triangle needs refining.
SplitResult splitLargeTriangles(std::vector<Vec3>& positions, std::vector<Vec3>& normals,
                                const std::vector<std::array<uint32_t, 3>>& tris, double minEdge);

// Distance from the origin to triangle (a, b, c) (closest point, Ericson's "Real-Time
// Collision Detection" 5.1.5).
double originDistance(const Vec3& a, const Vec3& b, const Vec3& c);

}  // namespace tegel

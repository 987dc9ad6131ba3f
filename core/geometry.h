// Procedural geometry generators and mesh utilities shared by the loader and the backends.
// All generators produce counter-clockwise triangles seen from outside (outward normals).
#pragma once

#include "scene.h"

namespace tegel {

// Unit icosphere (radius 1, centred at the origin) with `subdivisions` levels of 4:1 splits;
// 20 * 4^subdivisions triangles, vertices shared (closed, watertight by index).
Mesh makeIcosphere(int subdivisions);
// Axis-aligned box; 12 triangles, 8 shared vertices (normals are per-vertex averages;
// flat shading uses face normals anyway).
Mesh makeBox(const Vec3& lo, const Vec3& hi);
// A quad from four corners (two triangles, 0-1-2 and 0-2-3).
Mesh makeQuad(const std::array<Vec3, 4>& corners);
// Fractal (diamond-square style, deterministic from seed) terrain grid of size x size cells
// over [-extent, extent]^2 in x/z: 2 * size^2 triangles.
Mesh makeTerrain(int size, double extent, double height, uint32_t seed);
// Sphere tessellated as an icosphere at `level`, vertices on the sphere, exact normals.
Mesh tessellateSphere(const Sphere& s, int level);

// Area-weighted per-vertex normals (zero vector where undefined).
void computeVertexNormals(Mesh& m);

// Whether m is closed and wound outward (Mesh::closed): vertices welded by exact position,
// every directed edge used exactly once and its reverse exactly once, and the signed volume
// positive. Open surfaces, meshes wound inconsistently or inward, and non-manifold edges
// give false.
bool isClosedOutward(const Mesh& m);
// Removes triangles of zero area or with non-finite vertices; returns {degenerate, invalid}.
// When any were invalid, unused vertices are removed too (no non-finite position remains).
std::pair<size_t, size_t> dropBadTriangles(Mesh& m);
// Applies scale, then rotation about X, then Y, then Z (degrees), then translation.
Mat4 makeTransform(const Vec3& translate, const Vec3& rotateDeg, const Vec3& scale);
void transformMesh(Mesh& m, const Mat4& xf);

}  // namespace tegel

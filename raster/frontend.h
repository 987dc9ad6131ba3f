// The raster backend's front end: the SIMD vertex stage (world positions to snapped raster
// positions, one pass) and the SIMD triangle filter of the binning stage (culling of whole
// groups of triangles before any per-triangle work). Conventions (raster space, fixed point,
// flags, orientation) as in raster_internal.h.
//
// Precision contract of the vertex stage: the camera-relative position is formed in double
// (p - eye, exact for any scene the loader accepts up to rounding of the result) and only
// then rounded to float, so huge world coordinates far from the origin keep their precision
// near the eye (hard case H10); the projection runs in float with separate multiplies and
// adds (no FMA contraction), so every SIMD target computes bit for bit what the scalar
// reference computes.
#pragma once

#include "raster/raster_internal.h"

#include <cstddef>
#include <cstdint>

namespace tegel::raster {

// One range of vertices through the vertex stage: reads the world positions once (double),
// writes the VertexOut records and, when attr is set, the camera-relative float position
// into the first three floats of each resolve record (kAttrStride floats per vertex; for a
// kInvalid vertex, whose triangles are all dropped, unspecified).
// VertexOut::x of a vertex with any flag set (valid coordinates stay within +-2^23): the
// binning filter tests clip flags with the position it gathers anyway.
constexpr int32_t kFlaggedX = INT32_MIN;

struct VertexJob {
  const double *wx = nullptr, *wy = nullptr, *wz = nullptr;  // world positions
  double eye[3] = {0, 0, 0};
  size_t begin = 0, end = 0;
  float right[3], up[3], forward[3];
  float halfW = 0, halfH = 0, kx = 0, ky = 0;  // x = halfW + kx * vx / w; y = halfH - ky * vy / w
  float nearW = 0;
  VertexOut* out = nullptr;
  float* attr = nullptr;  // optional
};
void vertexStageWorld(const VertexJob& job);

// Camera-relative float position of one vertex, exactly as the vertex stage forms it
// (double subtraction, then rounding to float): the Gouraud vertex shading uses it, so it
// sees the same position as the projection. (The clipper cuts edges in double: clipAndEmit.)
inline float cameraRelative(double p, double eye) { return float(p - eye); }

// The SIMD triangle filter of the binning stage. For scene triangles [begin, end) it decides
// what the scalar binner sees: a triangle whose three vertices are inside every clip plane
// (flags 0) is kept iff its doubled signed area is non-zero (else: degenerate), it is not a
// culled back face, its bounding box touches the screen (else: frustum) and some sample
// position of the screen may lie in the box (else: missed), the tests and order of the
// scalar binner, so the counters are the same; a triangle with a flagged vertex is passed
// on as kClip (the binner counts the kInvalid ones as degenerate and clips the others).
// Kept triangles are written in scene order (compressed) with their clamped pixel
// rectangle; counters add the culled ones.
struct TriFilterJob {
  // inputs
  const uint32_t* indices = nullptr;  // 3 per triangle
  const VertexOut* verts = nullptr;
  size_t begin = 0, end = 0;
  // per scene triangle, 1: its back face is culled (render.cull_backfaces); nullptr: none
  // (read in whole SIMD groups: kMaxFilterLanes bytes of padding past the last triangle)
  const uint8_t* cull = nullptr;
  int32_t width = 0, height = 0;             // pixels
  int32_t sMinX = 0, sMaxX = 0, sMinY = 0, sMaxY = 0;  // sample offsets, fixed units
  // outputs (capacity end - begin + kMaxFilterLanes each)
  uint32_t* tri = nullptr;   // scene triangle
  uint32_t* kind = nullptr;  // kKeepSwap, kKeepStraight or kClip
  uint32_t* rectX = nullptr; // px0 | px1 << 16 (kept triangles)
  uint32_t* rectY = nullptr; // py0 | py1 << 16
  size_t count = 0;
  uint64_t degenerate = 0, backface = 0, frustum = 0, missed = 0;
};
// kKeepSwap: doubled area < 0 (a front face in y-down raster space), stored with its second
// and third vertex swapped so the inside is positive; kKeepStraight: area > 0 (back face,
// culling off); kClip: to the clipper.
enum TriKind : uint32_t { kKeepStraight = 0, kKeepSwap = 1, kClip = 2 };
constexpr size_t kMaxFilterLanes = 16;
void filterTriangles(TriFilterJob& job);
// The same one triangle at a time: the reference filterTriangles is tested against.
void filterTrianglesScalar(TriFilterJob& job);

}  // namespace tegel::raster

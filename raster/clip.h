// Homogeneous clipping of one triangle against the near plane (w >= near) and the four
// guard-band planes (|x|, |y| <= kGuardBand pixels), Sutherland-Hodgman in clip space
// (I. Sutherland, G. Hodgman, "Reentrant polygon clipping", CACM 17(1), 1974; clipping
// before the divide, J. Blinn, M. Newell, "Clipping using homogeneous coordinates",
// SIGGRAPH 1978). Clip space here: X = halfW * w + kx * vx, Y = halfH * w - ky * vy, W = w,
// so raster x = X / W, y = Y / W (raster_internal.h).
//
// Watertightness across the cut: an intersection point is always computed from the edge's
// inside endpoint towards its outside endpoint, so the two triangles that share a crossing
// edge produce the same point bit for bit; original vertices keep the snapped position and
// the per-plane classification of the vertex stage, so a clipped triangle meets its
// unclipped neighbours exactly.
#pragma once

#include "raster/raster_internal.h"

namespace tegel::raster {

struct ClipVertex {
  double x, y, w;    // clip space
  int original;      // 0..2: a vertex of the input triangle; -1: made by the clipper
};

// Clips the triangle (v[0..2] with their vertex-stage flags) and writes the convex polygon
// (at most 8 vertices) to out; returns its vertex count (0 when nothing remains).
int clipTriangle(const ClipVertex v[3], const uint32_t flags[3], double nearW, ClipVertex out[9]);

}  // namespace tegel::raster

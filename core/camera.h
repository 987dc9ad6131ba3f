// Perspective pinhole camera shared by every backend, so images align pixel for pixel.
// Raster space: x right, y down, pixel (i, j) covers [i, i+1) x [j, j+1), its centre is
// (i + 0.5, j + 0.5). Camera space: right-handed, looking down -z ("forward" = target-eye).
#pragma once

#include "scene.h"

namespace tegel {

struct CameraFrame {
  Vec3 eye, forward, right, up;  // orthonormal basis; forward points at the target
  double tanHalfY = 0, aspect = 1;
  int width = 1, height = 1;

  static CameraFrame make(const Camera& c, int width, int height);
  // Unnormalised direction through raster point (x, y) (pixel centres at +0.5).
  Vec3 rayDirection(double x, double y) const {
    const double sx = (2.0 * x / width - 1.0) * tanHalfY * aspect;
    const double sy = (1.0 - 2.0 * y / height) * tanHalfY;
    return forward + sx * right + sy * up;
  }
  // World point -> raster (x, y) and view depth (distance along forward). Returns false
  // for points at or behind the eye plane.
  bool project(const Vec3& p, double& x, double& y, double& depth) const;
  // World -> camera matrix (camera looks down -z) and the OpenGL-style projection.
  Mat4 viewMatrix() const;
};

}  // namespace tegel

#include "camera.h"

#include <cmath>

namespace tegel {

CameraFrame CameraFrame::make(const Camera& c, int width, int height) {
  CameraFrame f;
  f.eye = c.eye;
  f.forward = glm::normalize(c.target - c.eye);
  Vec3 upHint = c.up;
  if (glm::length(glm::cross(f.forward, upHint)) < 1e-12)  // up parallel to view: pick another
    upHint = std::abs(f.forward.y) < 0.9 ? Vec3(0, 1, 0) : Vec3(1, 0, 0);
  f.right = glm::normalize(glm::cross(f.forward, upHint));
  f.up = glm::cross(f.right, f.forward);
  f.tanHalfY = std::tan(c.fovY * 0.5 * M_PI / 180.0);
  f.width = width;
  f.height = height;
  f.aspect = double(width) / double(height);
  return f;
}

bool CameraFrame::project(const Vec3& p, double& x, double& y, double& depth) const {
  const Vec3 d = p - eye;
  depth = glm::dot(d, forward);
  if (depth <= 0) return false;
  const double sx = glm::dot(d, right) / depth;
  const double sy = glm::dot(d, up) / depth;
  x = (sx / (tanHalfY * aspect) + 1.0) * 0.5 * width;
  y = (1.0 - sy / tanHalfY) * 0.5 * height;
  return true;
}

Mat4 CameraFrame::viewMatrix() const {
  Mat4 m(1.0);
  // rows: right, up, -forward
  m[0][0] = right.x; m[1][0] = right.y; m[2][0] = right.z;
  m[0][1] = up.x;    m[1][1] = up.y;    m[2][1] = up.z;
  m[0][2] = -forward.x; m[1][2] = -forward.y; m[2][2] = -forward.z;
  m[3][0] = -glm::dot(right, eye);
  m[3][1] = -glm::dot(up, eye);
  m[3][2] = glm::dot(forward, eye);
  return m;
}

}  // namespace tegel

// Camera (core/camera.cpp): the pinhole every backend shares. Known points project to the
// expected pixels, the ray through a pixel centre hits the point that projects there, pixel
// centres sit at +0.5, the aspect ratio widens x only, and an up vector parallel to the view
// direction still gives an orthonormal frame.
#include "core/camera.h"

#include <gtest/gtest.h>

#include <cmath>

namespace tegel {
namespace {

Camera lookAt(Vec3 eye, Vec3 target, Vec3 up, double fovY) {
  Camera c;
  c.eye = eye;
  c.target = target;
  c.up = up;
  c.fovY = fovY;
  return c;
}

void expectOrthonormal(const CameraFrame& f) {
  EXPECT_NEAR(glm::length(f.forward), 1.0, 1e-12);
  EXPECT_NEAR(glm::length(f.right), 1.0, 1e-12);
  EXPECT_NEAR(glm::length(f.up), 1.0, 1e-12);
  EXPECT_NEAR(glm::dot(f.forward, f.right), 0.0, 1e-12);
  EXPECT_NEAR(glm::dot(f.forward, f.up), 0.0, 1e-12);
  EXPECT_NEAR(glm::dot(f.right, f.up), 0.0, 1e-12);
  // right-handed: right x up = -forward (the camera looks down -z of its own frame)
  const Vec3 c = glm::cross(f.right, f.up);
  EXPECT_NEAR(glm::length(c + f.forward), 0.0, 1e-12);
}

TEST(Camera, TargetProjectsToTheImageCentre) {
  const CameraFrame f = CameraFrame::make(lookAt({1, 2, 3}, {-2, 0.5, -4}, {0, 1, 0}, 45), 64, 36);
  expectOrthonormal(f);
  double x, y, depth;
  ASSERT_TRUE(f.project(Vec3(-2, 0.5, -4), x, y, depth));
  EXPECT_NEAR(x, 32.0, 1e-9);
  EXPECT_NEAR(y, 18.0, 1e-9);
  EXPECT_NEAR(depth, glm::length(Vec3(-3, -1.5, -7)), 1e-9);
}

TEST(Camera, KnownPointProjectsToTheExpectedPixel) {
  // eye at the origin looking down -z, fov_y 90: tan(45) = 1, so at depth 1 the image spans
  // y in [-1, 1] and x in [-aspect, aspect]
  const CameraFrame f = CameraFrame::make(lookAt({0, 0, 0}, {0, 0, -1}, {0, 1, 0}, 90), 200, 100);
  EXPECT_NEAR(f.tanHalfY, 1.0, 1e-12);
  EXPECT_NEAR(f.aspect, 2.0, 1e-12);
  double x, y, depth;
  // (0.5, 0.25, -1): sx = 0.5 / (1 * 2) -> x = (0.25 + 1) / 2 * 200 = 125; sy = 0.25 -> y = 37.5
  ASSERT_TRUE(f.project(Vec3(0.5, 0.25, -1), x, y, depth));
  EXPECT_NEAR(x, 125.0, 1e-9);
  EXPECT_NEAR(y, 37.5, 1e-9);
  EXPECT_NEAR(depth, 1.0, 1e-12);
  // the same direction twice as far: same pixel, twice the depth
  ASSERT_TRUE(f.project(Vec3(1.0, 0.5, -2), x, y, depth));
  EXPECT_NEAR(x, 125.0, 1e-9);
  EXPECT_NEAR(y, 37.5, 1e-9);
  EXPECT_NEAR(depth, 2.0, 1e-12);
  // image corners: top-left (0, 0) is up-left of the axis, bottom-right is (w, h)
  ASSERT_TRUE(f.project(Vec3(-2, 1, -1), x, y, depth));
  EXPECT_NEAR(x, 0.0, 1e-9);
  EXPECT_NEAR(y, 0.0, 1e-9);
  ASSERT_TRUE(f.project(Vec3(2, -1, -1), x, y, depth));
  EXPECT_NEAR(x, 200.0, 1e-9);
  EXPECT_NEAR(y, 100.0, 1e-9);
  // behind the eye or on its plane: no projection
  EXPECT_FALSE(f.project(Vec3(0, 0, 1), x, y, depth));
  EXPECT_FALSE(f.project(Vec3(1, 0, 0), x, y, depth));
}

TEST(Camera, RayThroughPixelCentreHitsTheProjectedPoint) {
  const CameraFrame f = CameraFrame::make(lookAt({3, 1, 7}, {0, 0.5, 0}, {0, 1, 0}, 38), 97, 53);
  for (int py : {0, 13, 26, 52})
    for (int px : {0, 31, 48, 96}) {
      // the ray through the pixel centre, followed to depth 5, lands on a point that
      // projects back to the same centre
      const Vec3 d = f.rayDirection(px + 0.5, py + 0.5);
      EXPECT_NEAR(glm::dot(d, f.forward), 1.0, 1e-12);  // unnormalised: unit forward component
      const Vec3 p = f.eye + 5.0 * d;
      double x, y, depth;
      ASSERT_TRUE(f.project(p, x, y, depth));
      EXPECT_NEAR(x, px + 0.5, 1e-9);
      EXPECT_NEAR(y, py + 0.5, 1e-9);
      EXPECT_NEAR(depth, 5.0, 1e-9);
      // and the point lies on the ray from the eye
      const Vec3 u = glm::normalize(p - f.eye);
      EXPECT_NEAR(glm::length(u - glm::normalize(d)), 0.0, 1e-12);
    }
}

TEST(Camera, PixelCentresAreAtPlusHalf) {
  // an odd-sized image has a pixel whose centre is on the optical axis
  const CameraFrame f = CameraFrame::make(lookAt({0, 0, 0}, {0, 0, -1}, {0, 1, 0}, 60), 65, 37);
  const Vec3 d = glm::normalize(f.rayDirection(32 + 0.5, 18 + 0.5));
  EXPECT_NEAR(d.x, 0.0, 1e-15);
  EXPECT_NEAR(d.y, 0.0, 1e-15);
  EXPECT_NEAR(d.z, -1.0, 1e-15);
  // pixel (0, 0)'s centre is half a pixel in from the top-left corner of the image
  const Vec3 corner = f.rayDirection(0, 0), centre = f.rayDirection(0.5, 0.5);
  const double pixel = 2.0 * f.tanHalfY / 37;  // pixel size at depth 1 (square pixels)
  EXPECT_NEAR(glm::dot(centre - corner, f.right), 0.5 * pixel, 1e-12);
  EXPECT_NEAR(glm::dot(centre - corner, f.up), -0.5 * pixel, 1e-12);
}

TEST(Camera, AspectWidensTheHorizontalFieldOnly) {
  const Camera c = lookAt({0, 0, 0}, {0, 0, -1}, {0, 1, 0}, 50);
  const CameraFrame square = CameraFrame::make(c, 100, 100);
  const CameraFrame wide = CameraFrame::make(c, 300, 100);
  // fov_y is vertical: the top edge has the same slope in both
  EXPECT_NEAR(square.rayDirection(50, 0).y, wide.rayDirection(150, 0).y, 1e-15);
  EXPECT_NEAR(square.rayDirection(50, 0).y, std::tan(25 * M_PI / 180), 1e-15);
  // the right edge reaches aspect * tan(fov_y / 2)
  EXPECT_NEAR(wide.rayDirection(300, 50).x, 3.0 * std::tan(25 * M_PI / 180), 1e-14);
  EXPECT_NEAR(square.rayDirection(100, 50).x, std::tan(25 * M_PI / 180), 1e-14);
  // square pixels: one pixel step is the same angle horizontally and vertically at the centre
  const Vec3 o = wide.rayDirection(150, 50);
  EXPECT_NEAR(wide.rayDirection(151, 50).x - o.x, o.y - wide.rayDirection(150, 51).y, 1e-15);
}

TEST(Camera, UpParallelToViewDirectionStillGivesAFrame) {
  for (const Vec3 up : {Vec3(0, 1, 0), Vec3(0, -3, 0)}) {
    const CameraFrame f = CameraFrame::make(lookAt({0, 10, 0}, {0, 0, 0}, up, 45), 64, 36);
    expectOrthonormal(f);
    EXPECT_NEAR(glm::length(f.forward - Vec3(0, -1, 0)), 0.0, 1e-12);
    double x, y, depth;
    ASSERT_TRUE(f.project(Vec3(0, 0, 0), x, y, depth));
    EXPECT_NEAR(x, 32.0, 1e-9);
    EXPECT_NEAR(y, 18.0, 1e-9);
    EXPECT_TRUE(std::isfinite(f.rayDirection(3.5, 7.5).x));
  }
  // looking along x with up = x as well
  const CameraFrame g = CameraFrame::make(lookAt({0, 0, 0}, {5, 0, 0}, {1, 0, 0}, 45), 64, 36);
  expectOrthonormal(g);
}

TEST(Camera, ViewMatrixMapsTheEyeToTheOriginLookingDownMinusZ) {
  const CameraFrame f = CameraFrame::make(lookAt({1, 2, 3}, {4, 2, -1}, {0, 1, 0}, 45), 64, 36);
  const Mat4 v = f.viewMatrix();
  const glm::dvec4 eye = v * glm::dvec4(f.eye, 1.0);
  EXPECT_NEAR(glm::length(Vec3(eye)), 0.0, 1e-12);
  const glm::dvec4 tgt = v * glm::dvec4(Vec3(4, 2, -1), 1.0);
  EXPECT_NEAR(tgt.x, 0.0, 1e-12);
  EXPECT_NEAR(tgt.y, 0.0, 1e-12);
  EXPECT_NEAR(tgt.z, -5.0, 1e-12);  // |target - eye| = 5, in front = -z
}

}  // namespace
}  // namespace tegel

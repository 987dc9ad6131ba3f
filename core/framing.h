// Automatic framing for scene files without a camera or lights (docs/scene-format.md
// "Automatic camera and lights").
#pragma once

#include "scene.h"

namespace tegel {

struct Framing {
  Camera camera;
  bool interior = false;
  double enclosed = 0;  // enclosedFraction
};

// The interior rule's measure: of kEnclosureRays rays from the centre of the bounds (evenly
// spread over the sphere of directions), the fraction whose first hit is a surface facing the
// centre (its normal, the mean of its vertex normals or else its winding's, points back along
// the ray). Inside a room nearly every ray meets a wall, floor or ceiling from the front; from
// the middle of an object on a floor half the rays escape upwards, and from inside a closed
// object they meet its back faces. Scenes of more than kMaxEnclosureTriangles triangles
// (the rays test every triangle) count as exteriors.
constexpr int kEnclosureRays = 48;
constexpr size_t kMaxEnclosureTriangles = size_t(4) << 20;
double enclosedFraction(const Scene& scene);

// A camera for `scene` (y up) at image aspect width/height:
//  - exterior (enclosedFraction < kInteriorEnclosed): looks at the centre of the bounds from
//    the direction (0.45, 0.35, 1) (front, right, above), fov_y 40, far enough that the
//    bounding sphere (the box's diagonal) fits the narrower image side;
//  - interior: stands a fifth of the way up from the floor (the bounds' lowest y), 3/4 of the
//    way from the centre to the end of the longer horizontal axis (x or z), looking along that
//    axis at a point 1/4 past the centre, fov_y 60.
constexpr double kInteriorEnclosed = 0.7;
Framing frameScene(const Scene& scene, double aspect);

// A headlight (a point light at the eye, 0.4, no shadows) and a key light (directional, 0.7,
// with shadows, travelling down, to the right and away from the camera: it comes from above,
// the left and behind the viewer).
void addDefaultLights(Scene& scene);

}  // namespace tegel

// Common math types and small helpers for tegel.
// Conventions: right-handed world space, y up by convention; double precision in the
// scene description (so huge coordinates survive loading), float in the fast backends,
// which work camera-relative (world position minus the eye) to keep float precision.
#pragma once

#include <glm/glm.hpp>

#include <array>
#include <cstdint>
#include <stdexcept>
#include <string>

namespace tegel {

using Vec3 = glm::dvec3;
using Vec3f = glm::vec3;
using Mat4 = glm::dmat4;

// Bad user input (scene file, command line): the CLI prints it and exits 2.
// The message names the file and JSON path, e.g. "scene.json: objects[3].radius: must be > 0".
struct InputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

inline double luminance(const Vec3& c) { return 0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z; }

}  // namespace tegel

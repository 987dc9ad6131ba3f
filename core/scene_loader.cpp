// Placeholder: the JSON scene loader lands with the foundation issue.
#include "scene.h"

namespace tegel {
Scene loadSceneFromString(const std::string&, const std::filesystem::path& file) {
  throw InputError(file.string() + ": scene loading is not available yet");
}
Scene loadScene(const std::filesystem::path& file) { return loadSceneFromString("", file); }
}  // namespace tegel

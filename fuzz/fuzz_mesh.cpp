// Mesh import: the first byte picks the format (OBJ, PLY, glTF, GLB), the rest is the file.
// PLY is tegel's own reader (core/mesh_reader.cpp), OBJ and glTF assimp's with tegel's checks
// of the raw import: a crash inside assimp on a file tegel accepted is tegel's crash.
#include "core/mesh_reader.h"
#include "fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  static const char* const ext[] = {".obj", ".ply", ".gltf", ".glb"};
  const auto p = tegel::fuzz::writeInput(std::string("mesh") + ext[data[0] % 4], data + 1, size - 1);
  try {
    const tegel::MeshFile m = tegel::readMeshFile(p, 1u << 16);
    for (const auto& t : m.mesh.indices)  // every index the reader returns must be in range
      for (uint32_t v : t)
        if (v >= m.mesh.positions.size()) __builtin_trap();
    if (!m.mesh.normals.empty() && m.mesh.normals.size() != m.mesh.positions.size()) __builtin_trap();
  } catch (const tegel::InputError&) {
  }
  return 0;
}

// Mesh files (OBJ, PLY, glTF) to a Mesh, for untrusted files: every problem is an
// InputError, never a hang or an abort (docs/reliability.md). PLY has a reader of its own
// (bounded, with every count checked against the bytes left); OBJ and glTF go through assimp,
// whose raw import is checked before its post-processing steps run.
#pragma once

#include "scene.h"

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace Assimp {
class Importer;
}
struct aiScene;

namespace tegel {

struct MeshFile {
  Mesh mesh;                        // positions, normals (unit or 0), triangles
  std::vector<std::string> opened;  // every file read for it, the mesh file first
  uint64_t droppedFaces = 0;        // faces of fewer than 3 vertices (points, lines), skipped
};

// Reads a PLY file held in memory (ASCII, binary little or big endian; the vertex element's
// x y z and optional nx ny nz, any scalar type; the face element's vertex_indices or
// vertex_index list, polygons fan-triangulated; other elements skipped). At most
// `maxTriangles` triangles. Throws InputError "<what>" (no file name: the caller adds it).
MeshFile readPly(std::string_view data, uint64_t maxTriangles);

// Reads the PLY file `p` (any extension) with readPly; InputError "<what>" (no file name).
MeshFile readPlyFile(const std::filesystem::path& p, uint64_t maxTriangles);

// Imports `p` with assimp (OBJ, glTF, FBX) into `importer`: every file assimp opens is added
// to `opened` (the file first), the raw import is checked (face indices, primitive types,
// node references, 2^20 nodes at most) before triangulation, vertex welding and the removal
// of points and lines. Throws InputError "<what>" (no file name). The scene lives as long as
// `importer`.
const aiScene* readAssimpScene(Assimp::Importer& importer, const std::filesystem::path& p,
                               std::vector<std::string>& opened);

// Reads a mesh file by its extension (.obj .ply .gltf .glb .fbx .nff, any case): all of the
// file's parts in one mesh (scene_import.h's order; NFF spheres tessellated at level 3). Throws InputError
// "cannot read mesh <file>: <what>". Also used by the fuzz targets (fuzz/).
MeshFile readMeshFile(const std::filesystem::path& file, uint64_t maxTriangles);

}  // namespace tegel

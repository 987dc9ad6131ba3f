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

// Reads a mesh file by its extension (.obj .ply .gltf .glb, any case). Throws InputError
// "cannot read mesh <file>: <what>". Also used by the fuzz targets (fuzz/).
MeshFile readMeshFile(const std::filesystem::path& file, uint64_t maxTriangles);

}  // namespace tegel

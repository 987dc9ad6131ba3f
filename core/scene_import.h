// Scene files other than tegel JSON (docs/scene-format.md "Importing other formats"): glTF 2.0
// (.gltf .glb), Wavefront OBJ with its MTL, FBX (all three through assimp, checked with
// mesh_reader.h's raw checks before post-processing), PLY (mesh_reader.h's own bounded reader)
// and Eric Haines' NFF (a bounded reader of its own, nff_reader.cpp). The file's cameras,
// lights and materials map to tegel's by the rules in the doc; what has no counterpart
// (textures, skins, morph targets, emissive, animations) gives one warning per kind.
// A file without a camera is framed automatically (framing.h); one without lights gets a
// headlight and a key light.
#pragma once

#include "scene.h"

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace tegel {

enum class SceneFormat { Json, Gltf, Obj, Ply, Fbx, Nff };

// By extension (any case); an unknown extension is sniffed from the first bytes: '{' JSON,
// "glTF" binary glTF, "ply" PLY; otherwise JSON (whose parser then names the problem).
SceneFormat sceneFormatOf(const std::filesystem::path& file);
const char* toString(SceneFormat);

struct NamedCamera {
  std::string name;
  Camera camera;
  double aspect = 0;  // width / height from the file; 0: not given
};

// One file's contents mapped to tegel's scene model. Parts are placements: one per (node, mesh)
// pair in a depth-first walk of the node hierarchy (children in order), in world space. A mesh
// placed by several nodes is converted once (positions, welded vertices, normals) and each
// placement gets that data under its node's transform (sourceMeshes < parts.size()).
struct ImportedFile {
  SceneFormat format = SceneFormat::Obj;
  std::vector<Mesh> parts;        // Mesh::material indexes materials
  std::vector<Sphere> spheres;    // NFF spheres (analytic)
  std::vector<Material> materials;  // names unique in the file
  std::vector<Light> lights;
  std::vector<NamedCamera> cameras;
  std::optional<Vec3> background;               // NFF "b"
  std::optional<std::pair<int, int>> resolution;  // NFF "resolution"
  std::vector<std::string> opened;  // every file read, the scene file first
  std::vector<std::string> warnings;
  uint64_t droppedFaces = 0;  // points and lines
  size_t sourceMeshes = 0;    // distinct meshes converted (instancing: parts share them)
};

// Reads `file` (any format but JSON). At most `maxTriangles` triangles (parts and, for NFF, its
// cones and polygons). Throws InputError "<file>: <what>" (NFF: "<file>:<line>: <what>").
ImportedFile importFile(const std::filesystem::path& file, uint64_t maxTriangles);

// Reads NFF text (nff_reader.cpp): bounded by the text's size, every number checked; `name`
// prefixes the messages ("<name>:<line>: <what>").
ImportedFile readNff(std::string_view text, const std::string& name, uint64_t maxTriangles);

// An imported file resolved into a full Scene (loadScene calls it for every format but JSON):
// camera chosen by `opt`, framed automatically when the file has none (framing.h), a headlight
// and key light when it has no lights. Throws InputError naming the file.
Scene importScene(const std::filesystem::path& file, const ImportOptions& opt);

// The resolved scene as tegel JSON (version 1): camera, image, render, ambient, lights,
// materials, objects. Imported geometry is written as `mesh` objects naming the file with a
// "part" index (and `sphere` objects for analytic spheres), so the file loads back to the
// same scene; a JSON scene's geometry as `triangles` objects.
std::string sceneToJson(const Scene& scene);

}  // namespace tegel

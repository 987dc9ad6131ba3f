// Scene description (docs/scene-format.md): camera, image, render settings, lights,
// materials and geometry, all in world space and double precision after loading.
// Meshes are triangle lists with per-vertex normals (from the file or computed,
// area-weighted); analytic spheres stay analytic (the rasterizer tessellates them).
#pragma once

#include "types.h"

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace tegel {

enum class ShadingModel : uint8_t { Flat, Gouraud, Phong };
enum class SpecularModel : uint8_t { Phong, Blinn };
enum class MathMode : uint8_t { Exact, Fast };
enum class TileOrder : uint8_t { RowMajor, Morton };
// render.cull_backfaces: Auto culls only what cannot be seen (closed, consistently and
// outward wound meshes while the eye is outside their bounds); On culls every back face;
// Off none. Only the rasterizer culls; the ray tracers always see both sides.
enum class CullMode : uint8_t { Auto, On, Off };

const char* toString(ShadingModel);
const char* toString(SpecularModel);
const char* toString(MathMode);
const char* toString(CullMode);
// Parse helpers: throw InputError naming `where` on unknown names.
ShadingModel parseShading(const std::string& s, const std::string& where);
SpecularModel parseSpecular(const std::string& s, const std::string& where);
MathMode parseMath(const std::string& s, const std::string& where);

struct Camera {
  Vec3 eye{0, 1, 5};
  Vec3 target{0, 1, 0};
  Vec3 up{0, 1, 0};
  double fovY = 45.0;  // degrees, vertical, in (0, 180)
};

struct Checker {
  Vec3 a{0.9, 0.9, 0.9};
  Vec3 b{0.1, 0.1, 0.1};
  double scale = 1.0;  // cell = floor(x/scale) + floor(z/scale); even -> a, odd -> b
};

struct Material {
  std::string name;
  Vec3 diffuse{0.8, 0.8, 0.8};
  std::optional<Checker> checker;  // replaces diffuse when set
  Vec3 specular{0, 0, 0};
  double shininess = 1.0;
  double reflect = 0.0;
  double transmit = 0.0;
  double ior = 1.5;
  std::optional<double> ambient;         // replaces the scene ambient for this material
  std::optional<ShadingModel> shading;   // per-material shading model override
};

struct Light {
  enum class Type : uint8_t { Point, Directional };
  Type type = Type::Point;
  Vec3 position{0, 0, 0};   // point lights
  Vec3 direction{0, -1, 0}; // directional lights: unit direction the light travels
  Vec3 color{1, 1, 1};      // colour * intensity = cl
  bool shadows = true;
};

// A triangle mesh in world space. normals has one entry per position (unit length, or
// zero where the vertex normal is undefined; consumers fall back to the face normal).
struct Mesh {
  std::string name;  // e.g. "objects[2] (mesh meshes/bunny.obj)"
  std::vector<Vec3> positions;
  std::vector<Vec3> normals;
  std::vector<std::array<uint32_t, 3>> indices;
  uint32_t material = 0;
  uint32_t object = 0;  // index in the scene file's "objects" array (AOV object_id - 1)
  bool convex = false;  // generated convex solids (box, icosphere, quad): cannot shadow themselves
  // closed (every edge, between welded positions, used once in each direction) and wound
  // outward (positive signed volume): back faces cannot be seen from outside it
  bool closed = false;
};

struct Sphere {
  std::string name;
  Vec3 center{0, 0, 0};
  double radius = 1.0;
  uint32_t material = 0;
  uint32_t object = 0;  // index in the scene file's "objects" array (AOV object_id - 1)
  int tessellation = 4;  // icosphere subdivision level used by the rasterizer
};

struct RenderSettings {
  // render.backend: a backend's name. Core knows no backend: the command line checks the
  // name against its registry (cli/backends.h) when it resolves the options.
  std::string backend = "ray";
  ShadingModel shading = ShadingModel::Phong;
  SpecularModel specular = SpecularModel::Blinn;
  int maxDepth = 5;
  int spp = 1;
  CullMode cull = CullMode::Auto;
  bool aaFixed = false;  // render.aa "fixed" (core/sampling.h); default "stratified"
};

struct ImageSettings {
  int width = 640;
  int height = 360;
  Vec3 background{0.05, 0.05, 0.08};
};

// Camera keyframes for batch rendering; eye/target interpolated linearly between keys.
struct CameraKey {
  double frame = 0;  // frame index the key applies at
  Vec3 eye;
  Vec3 target;
};
struct Animation {
  int frames = 0;  // 0: a still image
  std::vector<CameraKey> keys;
};

// A file the loader read besides the scene file: a mesh, or a file assimp opened with it (an
// OBJ's .mtl, a glTF's .bin buffers). The command line refuses to write over any of them.
struct SceneInput {
  std::filesystem::path path;
  std::string what;  // the JSON path naming it: "objects[2].file", or "objects[2].file, read with meshes/a.obj"
};

// Where an imported scene's automatic choices came from (core/scene_import.h), for `tegel info`
// and --print-scene; format "json" and the rest empty for a tegel JSON scene.
struct ImportNotes {
  std::string format = "json";
  bool cameraFramed = false;  // the file has no camera: core/framing.h chose one
  bool interior = false;      // framed from inside (the interior rule)
  double enclosed = 0;        // the interior rule's measure (core/framing.h enclosedFraction)
  bool lightsAdded = false;   // the file has no lights: a headlight and a key light
  size_t cameras = 0;         // cameras in the file
  std::string cameraName;     // the one chosen
  size_t sourceMeshes = 0;    // meshes converted once each; meshes.size() placements share them
  // per Scene::meshes entry: the file and part it came from (empty for a JSON scene)
  std::vector<std::pair<std::string, int>> meshSource;
};

struct Scene {
  std::filesystem::path file;  // where it was loaded from (for messages)
  Camera camera;
  ImageSettings image;
  RenderSettings render;
  double ambient = 0.1;
  std::vector<Light> lights;
  std::vector<Material> materials;
  std::vector<Mesh> meshes;
  std::vector<Sphere> spheres;
  Animation animation;
  size_t degenerateDropped = 0;  // zero-area triangles removed at load time
  size_t invalidDropped = 0;     // triangles with NaN/Inf vertices removed at load time
  std::vector<std::string> warnings;
  std::vector<SceneInput> inputs;  // each file once, in the order first read
  ImportNotes imported;

  size_t triangleCount() const;
  // Axis-aligned bounds of all geometry (mesh vertices, spheres); lo > hi when empty.
  std::pair<Vec3, Vec3> bounds() const;
  uint32_t materialIndex(const std::string& name) const;  // UINT32_MAX when absent
  Camera cameraAtFrame(int frame) const;                  // the animated camera
};

// Most triangles a scene may have (the loader's meshes; the rasterizer's tessellated spheres
// are checked against it too, in the command line's options): 2^26 = 67M.
#ifndef TEGEL_FUZZING
constexpr uint64_t kMaxSceneTriangles = uint64_t(1) << 26;
#else  // the fuzz build (fuzz/): a legitimately large scene is not a finding, 2^26 triangles
       // take 4 GB, past libFuzzer's memory limit
constexpr uint64_t kMaxSceneTriangles = uint64_t(1) << 16;
#endif

// Loads a scene file (docs/scene-format.md, version 1). Throws InputError naming file and JSON
// path (an unknown key too). Warnings (dropped degenerate triangles) go to scene.warnings.
// Other formats (glTF, OBJ, PLY, FBX, NFF; chosen by extension, core/scene_import.h) are
// imported, their camera chosen by `opt`.
struct ImportOptions {
  std::string camera;  // --camera: "" the file's first; a number N (0-based) or a camera's name
};
Scene loadScene(const std::filesystem::path& file, const ImportOptions& opt = {});
// Same, from JSON text; `file` names the source in messages and anchors relative paths.
Scene loadSceneFromString(const std::string& json, const std::filesystem::path& file);

}  // namespace tegel

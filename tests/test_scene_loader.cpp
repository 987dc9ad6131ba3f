// Tests for the JSON scene loader (core/scene_loader.cpp): every input error names the file
// and the JSON path (an unknown key too); warnings for dropped triangles; each object type, its
// triangle count and transform; mesh files through assimp; the bundled scenes; and the
// `tegel render` exit code 2 with no image written for bad scenes.
#include "cli/backends.h"
#include "cli/options.h"
#include "core/geometry.h"
#include "core/scene.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <sys/wait.h>

#include <algorithm>
#include <cstdlib>
#include <map>
#include <fstream>
#include <sstream>
#include <tuple>

namespace tegel {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;

// A minimal valid scene; tests modify it.
Json baseScene() {
  return Json::parse(R"({
    "version": 1,
    "camera": { "eye": [0, 0, 5], "target": [0, 0, 0] },
    "materials": { "m": { "diffuse": [0.5, 0.5, 0.5] } },
    "lights": [ { "type": "point", "position": [0, 5, 0] } ],
    "objects": [ { "type": "sphere", "center": [0, 0, 0], "radius": 1, "material": "m" } ]
  })");
}

Scene load(const Json& j, const fs::path& file = "test.json") { return loadSceneFromString(j.dump(), file); }

std::string errorOf(const std::string& text, const fs::path& file = "bad.json") {
  try {
    loadSceneFromString(text, file);
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no error)";
}

// Expects an InputError whose message starts with the file name and names the JSON path.
void expectTextError(const std::string& text, const std::string& path, const std::string& what = "") {
  const std::string msg = errorOf(text);
  EXPECT_EQ(msg.rfind("bad.json: ", 0), 0u) << msg;
  EXPECT_NE(msg.find(path), std::string::npos) << "expected path '" << path << "' in: " << msg;
  if (!what.empty()) {
    EXPECT_NE(msg.find(what), std::string::npos) << "expected '" << what << "' in: " << msg;
  }
}
void expectError(const Json& j, const std::string& path, const std::string& what = "") {
  expectTextError(j.dump(), path, what);
}

Json withObject(const Json& obj) {
  Json j = baseScene();
  j["objects"] = Json::array({obj});
  return j;
}

bool hasWarning(const Scene& s, const std::string& fragment) {
  for (const std::string& w : s.warnings)
    if (w.find(fragment) != std::string::npos) return true;
  return false;
}

class TempDir {
 public:
  TempDir() {
    path_ = fs::temp_directory_path() / ("tegel_loader_" + std::to_string(::getpid()) + "_" +
                                         ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  const fs::path& path() const { return path_; }
  fs::path write(const std::string& name, const std::string& text) const {
    const fs::path p = path_ / name;
    fs::create_directories(p.parent_path());
    std::ofstream(p, std::ios::binary) << text;
    return p;
  }

 private:
  fs::path path_;
};

// ---------------------------------------------------------------------------------------
// Errors

TEST(SceneLoaderErrors, MalformedJsonNamesLineAndByte) {
  const std::string msg = errorOf("{\n  \"version\": 1,\n  \"camera\": {\n}\n  oops\n");
  EXPECT_EQ(msg.rfind("bad.json: ", 0), 0u) << msg;
  EXPECT_NE(msg.find("line 5"), std::string::npos) << msg;
  EXPECT_NE(msg.find("byte"), std::string::npos) << msg;
  expectTextError("", "(json)");
  expectTextError("[1, 2", "(json)");
}

TEST(SceneLoaderErrors, TopLevel) {
  expectTextError("[]", "(top level)", "must be an object");
  Json j = baseScene();
  j.erase("version");
  expectError(j, "version", "missing required key");
  j = baseScene();
  j["version"] = 2;
  expectError(j, "version", "unsupported");
  j["version"] = "1";
  expectError(j, "version", "must be a number");
  j = baseScene();
  j.erase("objects");
  expectError(j, "objects", "missing");
  j = baseScene();
  j["objects"] = Json::object();
  expectError(j, "objects", "must be an array");
  j = baseScene();
  j["ambient"] = -0.5;
  expectError(j, "ambient");
  j = baseScene();
  j["materials"] = Json::array();
  expectError(j, "materials", "must be an object");
  j = baseScene();
  j["lights"] = Json::object();
  expectError(j, "lights", "must be an array");
  j = baseScene();
  j["lights"][0] = "sun";
  expectError(j, "lights[0]", "must be an object");
}

TEST(SceneLoaderErrors, Camera) {
  Json j = baseScene();
  j.erase("camera");
  expectError(j, "camera", "missing");
  j = baseScene();
  j["camera"]["eye"] = "here";
  expectError(j, "camera.eye", "array of 3 numbers");
  j["camera"]["eye"] = {1, 2};
  expectError(j, "camera.eye");
  j = baseScene();
  j["camera"]["eye"] = {0, 0, 0};
  expectError(j, "camera.target", "must differ");
  for (double fov : {0.0, 180.0, -10.0, 200.0}) {
    j = baseScene();
    j["camera"]["fov_y"] = fov;
    expectError(j, "camera.fov_y");
  }
  j = baseScene();
  j["camera"]["up"] = {0, 0, 1};  // parallel to the view direction (0,0,-1)
  expectError(j, "camera.up");
}

TEST(SceneLoaderErrors, NonFiniteNumbers) {
  // JSON has no inf literal, but 1e999 overflows to inf in the parser.
  const std::string base = baseScene().dump();
  auto replaced = [&](const std::string& from, const std::string& to) {
    std::string s = base;
    const auto p = s.find(from);
    EXPECT_NE(p, std::string::npos) << from;
    return s.replace(p, from.size(), to);
  };
  expectTextError(replaced("\"eye\":[0,0,5]", "\"eye\":[0,1e999,5]"), "camera.eye[1]", "finite");
  expectTextError(replaced("\"radius\":1", "\"radius\":1e999"), "objects[0].radius", "finite");
  expectTextError(replaced("\"radius\":1", "\"radius\":-1e999"), "objects[0].radius", "finite");
  expectTextError(replaced("\"position\":[0,5,0]", "\"position\":[0,5,1E400]"), "lights[0].position[2]", "finite");
}

TEST(SceneLoaderErrors, Image) {
  for (const char* k : {"width", "height"}) {
    for (int v : {0, -1, 16385}) {
      Json j = baseScene();
      j["image"][k] = v;
      expectError(j, std::string("image.") + k, "1..16384");
    }
  }
  Json j = baseScene();
  j["image"]["width"] = 12.5;
  expectError(j, "image.width", "integer");
  j = baseScene();
  j["image"]["background"] = {0, -1, 0};
  expectError(j, "image.background[1]");
  j = baseScene();
  j["image"]["width"] = 16384;
  j["image"]["height"] = 1;
  EXPECT_EQ(load(j).image.width, 16384);
}

TEST(SceneLoaderErrors, Render) {
  Json j = baseScene();
  for (int spp : {0, -1, 4097}) {
    j["render"]["spp"] = spp;
    expectError(j, "render.spp");
  }
  j = baseScene();
  for (int d : {-1, 65}) {
    j["render"]["max_depth"] = d;
    expectError(j, "render.max_depth");
  }
  j = baseScene();
  j["render"]["backend"] = "gpu";
  {  // core knows no backend: the name is checked against the registry when the options resolve
    std::string msg = "(no error)";
    try {
      (void)CliRenderFlags{}.resolve(load(j, "bad.json"));
    } catch (const InputError& e) {
      msg = e.what();
    }
    EXPECT_EQ(msg, "bad.json: render.backend: unknown backend 'gpu' (" + backendNames() + ")");
  }
  j = baseScene();
  j["render"]["shading"] = "toon";
  expectError(j, "render.shading");
  j = baseScene();
  j["render"]["specular"] = "cook-torrance";
  expectError(j, "render.specular");
  j = baseScene();
  j["render"]["cull_backfaces"] = 1;
  expectError(j, "render.cull_backfaces", "true, false or \"auto\"");
}

TEST(SceneLoaderErrors, Lights) {
  Json j = baseScene();
  j["lights"][0]["type"] = "spot";
  expectError(j, "lights[0].type", "unknown light type");
  j = baseScene();
  j["lights"][0].erase("position");
  expectError(j, "lights[0].position", "missing");
  j = baseScene();
  j["lights"][0] = {{"type", "directional"}, {"direction", {0, 0, 0}}};
  expectError(j, "lights[0].direction", "non-zero");
  j = baseScene();
  j["lights"][0]["intensity"] = -1;
  expectError(j, "lights[0].intensity");
  j = baseScene();
  j["lights"][0]["color"] = {1, 1, -1};
  expectError(j, "lights[0].color[2]");
  j = baseScene();
  j["lights"] = Json::array();
  for (int i = 0; i < 33; ++i) j["lights"].push_back({{"type", "point"}, {"position", {i, 5, 0}}});
  expectError(j, "lights", "at most 32");
  j["lights"].erase(32);
  EXPECT_EQ(load(j).lights.size(), 32u);
}

TEST(SceneLoaderErrors, Materials) {
  Json j = baseScene();
  j["materials"]["m"]["diffuse"] = "red";
  expectError(j, "materials.m.diffuse");
  j = baseScene();
  j["materials"]["m"]["diffuse"] = {{"checker", {{"a", {1, 1, 1}}, {"scale", 0}}}};
  expectError(j, "materials.m.diffuse.checker.scale", "> 0");
  j = baseScene();
  j["materials"]["m"]["specular"] = "shiny";
  expectError(j, "materials.m.specular");
  j = baseScene();
  j["materials"]["m"]["shading"] = "toon";
  expectError(j, "materials.m.shading");
  j = baseScene();
  j["materials"]["m"]["reflect"] = 1.5;
  expectError(j, "materials.m.reflect");
  j = baseScene();
  j["materials"]["m"]["ior"] = 0;
  expectError(j, "materials.m.ior");
  j = baseScene();
  j["objects"][0]["material"] = "nope";
  expectError(j, "objects[0].material", "unknown material 'nope'");
}

TEST(SceneLoaderErrors, Objects) {
  expectError(withObject({{"type", "cone"}}), "objects[0].type", "unknown object type 'cone'");
  expectError(withObject({{"radius", 1}}), "objects[0].type", "missing");
  expectError(withObject(5), "objects[0]", "must be an object");
  for (double r : {0.0, -1.0}) {
    expectError(withObject({{"type", "sphere"}, {"center", {0, 0, 0}}, {"radius", r}}), "objects[0].radius", "> 0");
    expectError(withObject({{"type", "icosphere"}, {"radius", r}}), "objects[0].radius", "> 0");
  }
  expectError(withObject({{"type", "sphere"}, {"center", {0, 0}}, {"radius", 1}}), "objects[0].center");
  expectError(withObject({{"type", "sphere"}, {"center", {0, 0, 0}}, {"radius", 1}, {"tessellation", 9}}),
              "objects[0].tessellation");
  for (int s : {-1, 9})
    expectError(withObject({{"type", "icosphere"}, {"subdivisions", s}}), "objects[0].subdivisions", "0..8");
  expectError(withObject({{"type", "box"}, {"min", {0, 0, 0}}, {"max", {1, 0, 1}}}), "objects[0].max");
  expectError(withObject({{"type", "box"}, {"min", {0, 0, 0}}}), "objects[0].max", "missing");
  expectError(withObject({{"type", "quad"}, {"corners", {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}}}}), "objects[0].corners",
              "4 corners");
  expectError(withObject({{"type", "quad"}, {"corners", {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1}}}}),
              "objects[0].corners[3]");
  expectError(withObject({{"type", "terrain"}, {"size", 0}}), "objects[0].size");
  expectError(withObject({{"type", "terrain"}, {"size", 2049}}), "objects[0].size");
  expectError(withObject({{"type", "terrain"}, {"size", 4}, {"extent", 0}}), "objects[0].extent");
  expectError(withObject({{"type", "mesh"}}), "objects[0].file", "missing");
}

// An empty `objects` list loaded with a warning and rendered an image of the background
// only, exit 0: a generator that wrote no objects (or a filter that kept none) looked like
// a finished render. An empty scene is not valid (docs/scene-format.md "Top level"): it is
// an error naming the path.
TEST(SceneLoaderErrors, EmptyObjectListIsAnError) {
  Json j = baseScene();
  j["objects"] = Json::array();
  EXPECT_EQ(errorOf(j.dump()), "bad.json: objects: empty (the scene has no objects: its image would be the "
                               "background only)");
}

TEST(SceneLoaderErrors, TrianglesIndices) {
  const Json pos = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  expectError(withObject({{"type", "triangles"}, {"positions", pos}, {"indices", {{0, 1, 3}}}}),
              "objects[0].indices[0][2]", "out of range");
  expectError(withObject({{"type", "triangles"}, {"positions", pos}, {"indices", {{0, -1, 2}}}}),
              "objects[0].indices[0][1]");
  expectError(withObject({{"type", "triangles"}, {"positions", pos}, {"indices", {{0, 1}}}}),
              "objects[0].indices[0]");
  expectError(withObject({{"type", "triangles"}, {"positions", pos}, {"indices", {{0, 1, 2}}},
                          {"normals", {{0, 0, 1}}}}),
              "objects[0].normals", "one normal per position");
  expectError(withObject({{"type", "triangles"}, {"indices", {{0, 1, 2}}}}), "objects[0].positions", "missing");
}

TEST(SceneLoaderErrors, Transforms) {
  Json sphere = {{"type", "sphere"}, {"center", {0, 0, 0}}, {"radius", 1}};
  sphere["transform"] = {{"scale", {1, 2, 1}}};
  expectError(withObject(sphere), "objects[0].transform.scale", "uniform");
  Json box = {{"type", "box"}, {"min", {0, 0, 0}}, {"max", {1, 1, 1}}, {"transform", {{"scale", 0}}}};
  expectError(withObject(box), "objects[0].transform.scale", "non-zero");
  box["transform"] = {{"rotate_deg", {0, "x", 0}}};
  expectError(withObject(box), "objects[0].transform.rotate_deg[1]");
  box["transform"] = 3;
  expectError(withObject(box), "objects[0].transform");
}

TEST(SceneLoaderErrors, Animation) {
  Json j = baseScene();
  j["animation"] = {{"frames", 0}, {"keys", {{{"frame", 0}, {"eye", {0, 0, 5}}}}}};
  expectError(j, "animation.frames");
  j["animation"] = {{"frames", 4}, {"keys", Json::array()}};
  expectError(j, "animation.keys");
  j["animation"] = {{"frames", 4}, {"keys", {{{"frame", 0}, {"eye", {0, 0, 0}}}}}};
  expectError(j, "animation.keys[0]", "must differ");
}

// ---------------------------------------------------------------------------------------
// Warnings

// Unknown keys were warnings ("unknown key (ignored)") and the scene rendered with the
// defaults: a misspelt "radus" or "lihgts" went unnoticed in a batch log. They are errors.
TEST(SceneLoaderErrors, UnknownKeysNamed) {
  Json j = baseScene();
  j["objects"][0]["radus"] = 2;
  expectError(j, "objects[0].radus", "unknown key (known here: type, center, radius, material, tessellation, transform)");
  j = baseScene();
  j["lihgts"] = Json::array();
  expectError(j, "lihgts", "unknown key");
  j = baseScene();
  j["camera"]["fov"] = 30;
  expectError(j, "camera.fov", "unknown key");
  j = baseScene();
  j["materials"]["m"]["shinyness"] = 3;
  expectError(j, "materials.m.shinyness", "unknown key");
  j = baseScene();
  j["objects"][0]["transform"] = {{"rotate", {0, 90, 0}}};
  expectError(j, "objects[0].transform.rotate", "unknown key (known here: translate, rotate_deg, scale)");
  EXPECT_TRUE(load(baseScene()).warnings.empty());
}

TEST(SceneLoaderWarnings, DegenerateTrianglesDroppedWithOneCountingWarning) {
  const Json pos = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {2, 0, 0}};
  Json j = baseScene();
  j["objects"].push_back({{"type", "triangles"}, {"positions", pos},
                          {"indices", {{0, 1, 2}, {0, 1, 3}, {0, 0, 2}, {1, 2, 0}}}, {"material", "m"}});
  const Scene s = load(j);
  ASSERT_EQ(s.meshes.size(), 1u);
  EXPECT_EQ(s.meshes[0].indices.size(), 2u);
  EXPECT_EQ(s.degenerateDropped, 2u);
  EXPECT_EQ(s.invalidDropped, 0u);
  ASSERT_EQ(s.warnings.size(), 1u);
  EXPECT_NE(s.warnings[0].find("objects[1]"), std::string::npos) << s.warnings[0];
  EXPECT_NE(s.warnings[0].find("2 degenerate"), std::string::npos) << s.warnings[0];
}

TEST(SceneLoaderWarnings, NonFiniteAfterTransformDropped) {
  // Finite in the file, but the transform overflows one vertex to infinity.
  const Json pos = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1e300, 0, 0}};
  Json j = baseScene();
  j["objects"].push_back({{"type", "triangles"}, {"positions", pos}, {"indices", {{0, 1, 2}, {0, 3, 2}}},
                          {"transform", {{"scale", 1e10}}}});
  const Scene s = load(j);
  EXPECT_EQ(s.invalidDropped, 1u);
  EXPECT_EQ(s.meshes[0].indices.size(), 1u);
  EXPECT_TRUE(hasWarning(s, "1 invalid"));
}

// ---------------------------------------------------------------------------------------
// Contents

TEST(SceneLoader, DefaultsAndSettings) {
  Json j = baseScene();
  Scene s = load(j);
  EXPECT_EQ(s.image.width, 640);
  EXPECT_EQ(s.image.height, 360);
  EXPECT_EQ(s.camera.fovY, 45.0);
  EXPECT_EQ(s.camera.up, Vec3(0, 1, 0));
  EXPECT_EQ(s.ambient, 0.1);
  EXPECT_EQ(s.file, fs::path("test.json"));
  j["image"] = {{"width", 64}, {"height", 36}, {"background", {0.1, 0.2, 0.3}}};
  j["render"] = {{"backend", "raster"}, {"shading", "gouraud"}, {"specular", "phong"},
                 {"max_depth", 0},      {"spp", 4},             {"cull_backfaces", false}};
  j["ambient"] = 0.25;
  j["camera"]["fov_y"] = 60;
  s = load(j);
  EXPECT_EQ(s.image.width, 64);
  EXPECT_EQ(s.image.height, 36);
  EXPECT_EQ(s.image.background, Vec3(0.1, 0.2, 0.3));
  EXPECT_EQ(s.render.backend, "raster");
  EXPECT_EQ(s.render.shading, ShadingModel::Gouraud);
  EXPECT_EQ(s.render.specular, SpecularModel::Phong);
  EXPECT_EQ(s.render.maxDepth, 0);
  EXPECT_EQ(s.render.spp, 4);
  EXPECT_EQ(s.render.cull, CullMode::Off);
  EXPECT_EQ(s.ambient, 0.25);
  EXPECT_EQ(s.camera.fovY, 60);
}

TEST(SceneLoader, MaterialsParsed) {
  Json j = baseScene();
  j["materials"]["chk"] = Json::parse(R"({"diffuse": {"checker": {"a": [1, 0, 0], "b": [0, 0, 1], "scale": 0.5}},
      "specular": [0.1, 0.2, 0.3], "shininess": 64, "reflect": 0.25, "transmit": 0.5, "ior": 1.33,
      "ambient": 0.3, "shading": "flat"})");
  j["materials"]["grey"] = Json::parse(R"({"specular": 0.7})");
  const Scene s = load(j);
  const uint32_t c = s.materialIndex("chk"), g = s.materialIndex("grey");
  ASSERT_NE(c, UINT32_MAX);
  ASSERT_NE(g, UINT32_MAX);
  const Material& m = s.materials[c];
  ASSERT_TRUE(m.checker);
  EXPECT_EQ(m.checker->a, Vec3(1, 0, 0));
  EXPECT_EQ(m.checker->b, Vec3(0, 0, 1));
  EXPECT_EQ(m.checker->scale, 0.5);
  EXPECT_EQ(m.specular, Vec3(0.1, 0.2, 0.3));
  EXPECT_EQ(m.shininess, 64);
  EXPECT_EQ(m.reflect, 0.25);
  EXPECT_EQ(m.transmit, 0.5);
  EXPECT_EQ(m.ior, 1.33);
  EXPECT_EQ(m.ambient, 0.3);
  EXPECT_EQ(m.shading, ShadingModel::Flat);
  const Material& d = s.materials[g];
  EXPECT_EQ(d.specular, Vec3(0.7));
  EXPECT_EQ(d.diffuse, Vec3(0.8));  // docs/scene-format.md defaults
  EXPECT_EQ(d.shininess, 1.0);
  EXPECT_EQ(d.reflect, 0.0);
  EXPECT_EQ(d.ior, 1.5);
  EXPECT_FALSE(d.ambient);
  EXPECT_FALSE(d.shading);
  EXPECT_FALSE(d.checker);
}

TEST(SceneLoader, ObjectWithoutMaterialGetsDefault) {
  const Scene s = load(withObject({{"type", "box"}, {"min", {0, 0, 0}}, {"max", {1, 1, 1}}}));
  ASSERT_EQ(s.meshes.size(), 1u);
  EXPECT_EQ(s.materials[s.meshes[0].material].name, "default");
  EXPECT_EQ(s.materials[s.meshes[0].material].diffuse, Vec3(0.8));
}

TEST(SceneLoader, Lights) {
  Json j = baseScene();
  j["lights"] = Json::parse(R"([
    {"type": "point", "position": [1, 2, 3], "intensity": 2, "color": [1, 0.5, 0.25]},
    {"type": "directional", "direction": [0, -3, 4], "shadows": false}])");
  const Scene s = load(j);
  ASSERT_EQ(s.lights.size(), 2u);
  EXPECT_EQ(s.lights[0].type, Light::Type::Point);
  EXPECT_EQ(s.lights[0].position, Vec3(1, 2, 3));
  EXPECT_EQ(s.lights[0].color, Vec3(2, 1, 0.5));
  EXPECT_TRUE(s.lights[0].shadows);
  EXPECT_EQ(s.lights[1].type, Light::Type::Directional);
  EXPECT_NEAR(glm::length(s.lights[1].direction - Vec3(0, -0.6, 0.8)), 0.0, 1e-15);
  EXPECT_EQ(s.lights[1].color, Vec3(1));
  EXPECT_FALSE(s.lights[1].shadows);
}

TEST(SceneLoader, ObjectTypesAndTriangleCounts) {
  Json j = baseScene();
  j["objects"] = Json::parse(R"([
    {"type": "sphere", "center": [1, 2, 3], "radius": 0.5, "tessellation": 3, "material": "m"},
    {"type": "icosphere", "center": [0, 0, 0], "radius": 2, "subdivisions": 2, "material": "m"},
    {"type": "box", "min": [-1, -1, -1], "max": [1, 1, 1], "material": "m"},
    {"type": "quad", "corners": [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], "material": "m"},
    {"type": "triangles", "positions": [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]],
     "indices": [[0, 1, 2], [1, 3, 2]], "material": "m"},
    {"type": "terrain", "size": 10, "extent": 5, "height": 1, "seed": 3, "material": "m"}])");
  const Scene s = load(j);
  ASSERT_EQ(s.spheres.size(), 1u);
  EXPECT_EQ(s.spheres[0].center, Vec3(1, 2, 3));
  EXPECT_EQ(s.spheres[0].radius, 0.5);
  EXPECT_EQ(s.spheres[0].tessellation, 3);
  ASSERT_EQ(s.meshes.size(), 5u);
  EXPECT_EQ(s.meshes[0].indices.size(), 320u);
  EXPECT_TRUE(s.meshes[0].convex);
  for (const Vec3& p : s.meshes[0].positions) EXPECT_NEAR(glm::length(p), 2.0, 1e-12);
  EXPECT_EQ(s.meshes[1].indices.size(), 12u);
  EXPECT_TRUE(s.meshes[1].convex);
  EXPECT_EQ(s.meshes[2].indices.size(), 2u);
  EXPECT_TRUE(s.meshes[2].convex);
  EXPECT_EQ(s.meshes[3].indices.size(), 2u);
  EXPECT_FALSE(s.meshes[3].convex);
  EXPECT_EQ(s.meshes[4].indices.size(), 200u);
  EXPECT_EQ(s.triangleCount(), 320u + 12 + 2 + 2 + 200);
  for (const Mesh& m : s.meshes) {
    EXPECT_EQ(m.normals.size(), m.positions.size()) << m.name;
    EXPECT_EQ(m.material, 0u);
    EXPECT_NE(m.name.find("objects["), std::string::npos);
  }
  EXPECT_NE(s.meshes[1].name.find("objects[2] (box)"), std::string::npos) << s.meshes[1].name;
}

TEST(SceneLoader, InlineTrianglesNormalsGivenOrComputed) {
  Json obj = Json::parse(R"({"type": "triangles", "positions": [[0, 0, 0], [1, 0, 0], [0, 0, -1]],
      "indices": [[0, 1, 2]]})");
  Scene s = load(withObject(obj));
  for (const Vec3& n : s.meshes[0].normals) EXPECT_NEAR(glm::length(n - Vec3(0, 1, 0)), 0.0, 1e-15);
  obj["normals"] = {{0, 0, 2}, {0, 0, 3}, {1, 0, 0}};
  s = load(withObject(obj));
  EXPECT_EQ(s.meshes[0].normals[0], Vec3(0, 0, 1));  // normalised
  EXPECT_EQ(s.meshes[0].normals[2], Vec3(1, 0, 0));
}

TEST(SceneLoader, TransformKnownPoint) {
  // scale 2 -> (2,0,0); rotate Y 90 -> (0,0,-2); translate (1,2,3) -> (1,2,1).
  Json obj = Json::parse(R"({"type": "triangles", "positions": [[1, 0, 0], [0, 1, 0], [0, 0, 1]],
      "indices": [[0, 1, 2]], "transform": {"scale": 2, "rotate_deg": [0, 90, 0], "translate": [1, 2, 3]}})");
  Scene s = load(withObject(obj));
  EXPECT_NEAR(glm::length(s.meshes[0].positions[0] - Vec3(1, 2, 1)), 0.0, 1e-12);
  // non-uniform scale as an array; normal by the inverse transpose
  obj = Json::parse(R"({"type": "triangles", "positions": [[1, 0, 0], [0, 1, 0], [1, 0, 1]],
      "indices": [[0, 1, 2]], "transform": {"scale": [2, 1, 1]}})");
  s = load(withObject(obj));
  const Vec3 expect = glm::normalize(Vec3(1, 2, 0));
  for (const Vec3& n : s.meshes[0].normals) EXPECT_NEAR(glm::length(n - expect), 0.0, 1e-12);
}

TEST(SceneLoader, SphereTransform) {
  Json obj = Json::parse(R"({"type": "sphere", "center": [1, 0, 0], "radius": 0.5,
      "transform": {"scale": 3, "rotate_deg": [0, 0, 90], "translate": [0, 0, 1]}})");
  const Scene s = load(withObject(obj));
  ASSERT_EQ(s.spheres.size(), 1u);
  EXPECT_NEAR(glm::length(s.spheres[0].center - Vec3(0, 3, 1)), 0.0, 1e-12);
  EXPECT_EQ(s.spheres[0].radius, 1.5);
}

TEST(SceneLoader, AnimationKeysSorted) {
  Json j = baseScene();
  j["animation"] = Json::parse(R"({"frames": 10, "keys": [
      {"frame": 9, "eye": [0, 0, 9], "target": [0, 0, 0]},
      {"frame": 0, "eye": [0, 0, 1], "target": [0, 0, 0]},
      {"frame": 4, "eye": [0, 0, 5]}]})");
  const Scene s = load(j);
  EXPECT_EQ(s.animation.frames, 10);
  ASSERT_EQ(s.animation.keys.size(), 3u);
  EXPECT_EQ(s.animation.keys[0].frame, 0);
  EXPECT_EQ(s.animation.keys[1].frame, 4);
  EXPECT_EQ(s.animation.keys[1].target, Vec3(0, 0, 0));  // defaults to the camera's
  EXPECT_EQ(s.animation.keys[2].frame, 9);
  EXPECT_NEAR(s.cameraAtFrame(2).eye.z, 3.0, 1e-12);
}

// ---------------------------------------------------------------------------------------
// Mesh files (assimp)

constexpr const char* kQuadObj =
    "mtllib missing.mtl\n"
    "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
    "usemtl nothing\n"
    "f 1 2 3 4\n";

TEST(SceneLoaderMesh, ObjRelativePathMissingMtlTriangulatedComputedNormals) {
  TempDir dir;
  dir.write("sub/meshes/quad.obj", kQuadObj);
  Json j = withObject({{"type", "mesh"}, {"file", "meshes/quad.obj"}, {"material", "m"}});
  const fs::path scene = dir.write("sub/scene.json", j.dump());
  const Scene s = loadScene(scene);
  ASSERT_EQ(s.meshes.size(), 1u);
  EXPECT_EQ(s.meshes[0].indices.size(), 2u);  // the quad face is triangulated
  EXPECT_EQ(s.meshes[0].positions.size(), 4u);
  for (const Vec3& n : s.meshes[0].normals) EXPECT_NEAR(glm::length(n - Vec3(0, 0, 1)), 0.0, 1e-12);
  EXPECT_NE(s.meshes[0].name.find("mesh meshes/quad.obj"), std::string::npos);
}

TEST(SceneLoaderMesh, ObjNormalsFromFileAndTransform) {
  TempDir dir;
  dir.write("tri.obj",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 1 0 0\nvn 0 2 0\nvn 0 0 1\nf 1//1 2//2 3//3\n");
  Json j = withObject({{"type", "mesh"}, {"file", "tri.obj"}, {"transform", {{"translate", {0, 0, 5}}}}});
  const Scene s = loadScene(dir.write("scene.json", j.dump()));
  ASSERT_EQ(s.meshes.size(), 1u);
  const Mesh& m = s.meshes[0];
  ASSERT_EQ(m.positions.size(), 3u);
  // assimp may reorder vertices; match normals to positions
  for (size_t i = 0; i < 3; ++i) {
    const Vec3 p = m.positions[i];
    EXPECT_EQ(p.z, 5.0);
    const Vec3 expect = p.x == 1 ? Vec3(0, 1, 0) : p.y == 1 ? Vec3(0, 0, 1) : Vec3(1, 0, 0);
    EXPECT_NEAR(glm::length(m.normals[i] - expect), 0.0, 1e-6) << i;
  }
}

TEST(SceneLoaderMesh, ObjSeamsAreNotWeldedAcrossDifferentNormals) {
  // Two triangles sharing an edge by position but with different normals on each side:
  // the shared positions must stay separate vertices.
  TempDir dir;
  dir.write("crease.obj",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nvn 0 0 1\nvn 0 1 0\n"
            "f 1//1 2//1 3//1\nf 1//2 4//2 2//2\n");
  const Scene s = loadScene(dir.write("scene.json", withObject({{"type", "mesh"}, {"file", "crease.obj"}}).dump()));
  EXPECT_EQ(s.meshes[0].indices.size(), 2u);
  EXPECT_EQ(s.meshes[0].positions.size(), 6u);
}

TEST(SceneLoaderMesh, Ply) {
  TempDir dir;
  dir.write("tri.ply",
            "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
            "element face 2\nproperty list uchar int vertex_indices\nend_header\n"
            "0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2\n3 0 2 3\n");
  const Scene s = loadScene(dir.write("scene.json", withObject({{"type", "mesh"}, {"file", "tri.ply"}}).dump()));
  ASSERT_EQ(s.meshes.size(), 1u);
  EXPECT_EQ(s.meshes[0].indices.size(), 2u);
}

TEST(SceneLoaderMesh, Gltf) {
  // One triangle; buffer: 3 float3 positions (36 bytes) + 3 uint16 indices (6 bytes) + pad.
  TempDir dir;
  const std::string gltf = R"({
    "asset": {"version": "2.0"},
    "scenes": [{"nodes": [0]}], "scene": 0,
    "nodes": [{"mesh": 0, "translation": [0, 0, 2]}],
    "meshes": [{"primitives": [{"attributes": {"POSITION": 1}, "indices": 0}]}],
    "buffers": [{"uri": "data:application/octet-stream;base64,AAABAAIAAAAAAAAAAAAAAAAAAAAAAIA/AAAAAAAAAAAAAAAAAACAPwAAAAA=", "byteLength": 44}],
    "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 6, "target": 34963},
                    {"buffer": 0, "byteOffset": 8, "byteLength": 36, "target": 34962}],
    "accessors": [{"bufferView": 0, "byteOffset": 0, "componentType": 5123, "count": 3, "type": "SCALAR", "max": [2], "min": [0]},
                  {"bufferView": 1, "byteOffset": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                   "max": [1, 1, 0], "min": [0, 0, 0]}]
  })";
  dir.write("tri.gltf", gltf);
  const Scene s = loadScene(dir.write("scene.json", withObject({{"type", "mesh"}, {"file", "tri.gltf"}}).dump()));
  ASSERT_EQ(s.meshes.size(), 1u);
  ASSERT_EQ(s.meshes[0].indices.size(), 1u);
  for (const Vec3& p : s.meshes[0].positions) EXPECT_EQ(p.z, 2.0);  // node translation applied
}

// Scene::inputs lists every file read for the scene (the command line refuses to write over
// them): each mesh once, and what assimp opened with it, an OBJ's .mtl, a glTF's buffer.
TEST(SceneLoaderMesh, InputsAreTheMeshesAndTheFilesAssimpOpens) {
  TempDir dir;
  dir.write("quad.obj", "mtllib quad.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nusemtl grey\nf 1 2 3 4\n");
  dir.write("quad.mtl", "newmtl grey\nKd 0.5 0.5 0.5\n");
  // the one triangle of SceneLoaderMesh.Gltf, its buffer in a file
  const unsigned char bin[44] = {0, 0, 1, 0, 2, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0,
                                 0x80, 0x3f, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0x80, 0x3f, 0, 0, 0, 0};
  dir.write("tri.bin", std::string(reinterpret_cast<const char*>(bin), sizeof bin));
  dir.write("tri.gltf", R"({
    "asset": {"version": "2.0"}, "scenes": [{"nodes": [0]}], "scene": 0, "nodes": [{"mesh": 0}],
    "meshes": [{"primitives": [{"attributes": {"POSITION": 1}, "indices": 0}]}],
    "buffers": [{"uri": "tri.bin", "byteLength": 44}],
    "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 6, "target": 34963},
                    {"buffer": 0, "byteOffset": 8, "byteLength": 36, "target": 34962}],
    "accessors": [{"bufferView": 0, "byteOffset": 0, "componentType": 5123, "count": 3, "type": "SCALAR", "max": [2], "min": [0]},
                  {"bufferView": 1, "byteOffset": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                   "max": [1, 1, 0], "min": [0, 0, 0]}] })");
  Json j = baseScene();
  j["objects"] = {{{"type", "mesh"}, {"file", "quad.obj"}},
                  {{"type", "mesh"}, {"file", "tri.gltf"}},
                  {{"type", "mesh"}, {"file", "quad.obj"}}};
  const Scene s = loadScene(dir.write("scene.json", j.dump()));
  ASSERT_EQ(s.triangleCount(), 5u);
  std::vector<std::pair<std::string, std::string>> inputs;  // file name, JSON path
  for (const SceneInput& in : s.inputs) {
    EXPECT_TRUE(fs::equivalent(in.path, dir.path() / in.path.filename())) << in.path;
    inputs.emplace_back(in.path.filename().string(), in.what);
  }
  const std::string obj = (dir.path() / "quad.obj").string(), gltf = (dir.path() / "tri.gltf").string();
  EXPECT_EQ(inputs, (std::vector<std::pair<std::string, std::string>>{
                        {"quad.obj", "objects[0].file"},
                        {"quad.mtl", "objects[0].file, read with " + obj},
                        {"tri.gltf", "objects[1].file"},
                        {"tri.bin", "objects[1].file, read with " + gltf}}));
}

TEST(SceneLoaderMesh, NonFiniteAndDegenerateFileTrianglesDroppedWithOneWarning) {
  TempDir dir;
  dir.write("bad.obj",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nv nan 0 0\nv 1e999 0 0\nv 2 0 0\n"
            "f 1 2 3\nf 1 4 3\nf 1 5 3\nf 1 2 6\n");
  const Scene s = loadScene(dir.write("scene.json", withObject({{"type", "mesh"}, {"file", "bad.obj"}}).dump()));
  ASSERT_EQ(s.meshes.size(), 1u);
  EXPECT_EQ(s.meshes[0].indices.size(), 1u);
  EXPECT_EQ(s.degenerateDropped, 1u);
  EXPECT_EQ(s.invalidDropped, 2u);
  ASSERT_EQ(s.warnings.size(), 1u);
  EXPECT_NE(s.warnings[0].find("objects[0]: dropped 1 degenerate (zero-area) and 2 invalid"), std::string::npos)
      << s.warnings[0];
  for (const Vec3& n : s.meshes[0].normals) EXPECT_TRUE(std::isfinite(n.x) && std::isfinite(n.y) && std::isfinite(n.z));
}

TEST(SceneLoaderMesh, MissingAndUnreadableFiles) {
  TempDir dir;
  std::string msg;
  try {
    loadScene(dir.write("scene.json", withObject({{"type", "mesh"}, {"file", "nope.obj"}}).dump()));
  } catch (const InputError& e) {
    msg = e.what();
  }
  EXPECT_NE(msg.find("scene.json: objects[0].file: mesh file not found"), std::string::npos) << msg;
  dir.write("junk.ply", "this is not a ply file\n\x01\x02\x03");
  msg.clear();
  try {
    loadScene(dir.write("scene2.json", withObject({{"type", "mesh"}, {"file", "junk.ply"}}).dump()));
  } catch (const InputError& e) {
    msg = e.what();
  }
  EXPECT_NE(msg.find("scene2.json: objects[0].file: "), std::string::npos) << msg;
  msg.clear();
  try {
    loadScene(dir.path() / "no_such_scene.json");
  } catch (const InputError& e) {
    msg = e.what();
  }
  EXPECT_NE(msg.find("no_such_scene.json"), std::string::npos) << msg;
}

// ---------------------------------------------------------------------------------------
// Bundled scenes

TEST(BundledScenes, AllLoadWithoutWarningsAndHaveWhatTheyPromise) {
  const fs::path dir = fs::path(TEGEL_SOURCE_DIR) / "scenes";
  std::map<std::string, Scene> scenes;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (e.path().extension() != ".json") continue;
    SCOPED_TRACE(e.path().string());
    Scene s = loadScene(e.path());
    EXPECT_TRUE(s.warnings.empty()) << s.warnings.front();
    EXPECT_GT(s.triangleCount() + s.spheres.size(), 0u);
    EXPECT_FALSE(s.lights.empty());
    scenes.emplace(e.path().filename().string(), std::move(s));
  }
  for (const char* name : {"quick.json", "cornell.json", "whitted.json", "shading.json", "bunny.json",
                           "terrain.json", "orbit.json"})
    ASSERT_TRUE(scenes.count(name)) << "missing scene " << name;
  auto anyMaterial = [](const Scene& s, auto pred) {
    return std::any_of(s.materials.begin(), s.materials.end(), pred);
  };
  for (const char* name : {"cornell.json", "whitted.json", "shading.json", "bunny.json", "terrain.json"}) {
    EXPECT_EQ(scenes[name].image.width, 640) << name;
    EXPECT_EQ(scenes[name].image.height, 360) << name;
  }
  const Scene& quick = scenes["quick.json"];
  EXPECT_EQ(quick.image.width, 64);
  EXPECT_EQ(quick.image.height, 36);

  const Scene& cornell = scenes["cornell.json"];
  EXPECT_TRUE(anyMaterial(cornell, [](const Material& m) { return m.reflect > 0; }));
  EXPECT_EQ(cornell.lights[0].type, Light::Type::Point);
  EXPECT_TRUE(cornell.lights[0].shadows);
  EXPECT_EQ(cornell.spheres.size(), 2u);

  const Scene& whitted = scenes["whitted.json"];
  EXPECT_TRUE(anyMaterial(whitted, [](const Material& m) { return m.checker.has_value(); }));
  EXPECT_TRUE(anyMaterial(whitted, [](const Material& m) { return m.reflect > 0; }));
  EXPECT_TRUE(anyMaterial(whitted, [](const Material& m) { return m.transmit > 0 && m.ior == 1.5; }));
  EXPECT_TRUE(whitted.lights[0].shadows);

  const Scene& shading = scenes["shading.json"];
  ASSERT_EQ(shading.meshes.size(), 3u);
  std::vector<ShadingModel> models;
  for (const Mesh& m : shading.meshes) {
    EXPECT_EQ(m.indices, shading.meshes[0].indices);  // the same mesh three times
    ASSERT_TRUE(shading.materials[m.material].shading);
    models.push_back(*shading.materials[m.material].shading);
  }
  EXPECT_EQ(models, (std::vector<ShadingModel>{ShadingModel::Flat, ShadingModel::Gouraud, ShadingModel::Phong}));
  for (const Light& l : shading.lights) EXPECT_FALSE(l.shadows);
  EXPECT_FALSE(anyMaterial(shading, [](const Material& m) { return m.reflect > 0 || m.transmit > 0; }));

  EXPECT_EQ(scenes["bunny.json"].triangleCount(), 69451u + 2);
  const Scene& terrain = scenes["terrain.json"];
  EXPECT_GE(terrain.triangleCount(), 1000000u);
  EXPECT_EQ(terrain.lights[0].type, Light::Type::Directional);

  const Scene& orbit = scenes["orbit.json"];
  EXPECT_GE(orbit.animation.frames, 8);
  EXPECT_LE(orbit.animation.frames, 24);
  EXPECT_EQ(orbit.image.width, 320);
  EXPECT_EQ(orbit.image.height, 180);
  EXPECT_NE(orbit.cameraAtFrame(0).eye, orbit.cameraAtFrame(orbit.animation.frames / 2).eye);
}

// ---------------------------------------------------------------------------------------
// CLI: bad scenes exit 2, name the path, write nothing

TEST(SceneLoaderCli, BadScenesExit2NoImage) {
  TempDir dir;
  struct Case {
    std::string name, text, expect;
  };
  Json noVersion = baseScene();
  noVersion.erase("version");
  Json noObjects = baseScene();
  noObjects["objects"] = Json::array();
  const std::vector<Case> cases = {
      {"malformed.json", "{ \"version\": 1, ", "malformed.json: (json): parse error"},
      {"radius.json", withObject({{"type", "sphere"}, {"center", {0, 0, 0}}, {"radius", -1}}).dump(),
       "radius.json: objects[0].radius: must be > 0"},
      {"type.json", withObject({{"type", "teapot"}}).dump(), "type.json: objects[0].type: unknown object type"},
      {"mesh.json", withObject({{"type", "mesh"}, {"file", "missing.obj"}}).dump(), "mesh.json: objects[0].file"},
      {"version.json", noVersion.dump(), "version.json: version: missing required key"},
      {"empty.json", noObjects.dump(), "empty.json: objects: empty"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    const fs::path scene = dir.write(c.name, c.text);
    const fs::path out = dir.path() / (c.name + ".png");
    const fs::path err = dir.path() / (c.name + ".err");
    const std::string cmd = std::string("'") + TEGEL_BINARY_DIR + "/tegel' render '" + scene.string() + "' -o '" +
                            out.string() + "' 2>'" + err.string() + "' >/dev/null";
    const int status = std::system(cmd.c_str());
    ASSERT_TRUE(WIFEXITED(status));
    EXPECT_EQ(WEXITSTATUS(status), 2);
    std::ifstream f(err);
    std::stringstream ss;
    ss << f.rdbuf();
    EXPECT_NE(ss.str().find(c.expect), std::string::npos) << ss.str();
    EXPECT_FALSE(fs::exists(out));
  }
}

// ---------------------------------------------------------------------------------------
// Bad input found by the audit of the tegel program (each used to load, then render
// infinite or NaN pixels, or allocate what the file claimed)

// An intensity of 1e39 is a finite double but overflows the float lighting: infinite pixels
// (--validate: "internal error", exit 1). Colours, intensities and ambient are at most 1e6.
TEST(SceneLoaderErrors, ColourAndIntensityAboveFloatRangeNamed) {
  Json j = baseScene();
  j["lights"][0]["intensity"] = 1e39;
  expectError(j, "lights[0].intensity", "at most 1e6");
  j = baseScene();
  j["lights"][0]["intensity"] = 1e4;
  j["lights"][0]["color"] = {1, 1e3, 1};  // each at most 1e6, the product 1e7 is not
  expectError(j, "lights[0].intensity", "color x intensity must be at most 1e6");
  j = baseScene();
  j["ambient"] = 1e39;
  expectError(j, "ambient", "at most 1e6");
  j = baseScene();
  j["image"] = {{"background", {0, 2e6, 0}}};
  expectError(j, "image.background[1]", "at most 1e6");
  j = baseScene();
  j["materials"]["m"]["diffuse"] = {1e39, 0, 0};
  expectError(j, "materials.m.diffuse[0]", "at most 1e6");
  j = baseScene();
  j["materials"]["m"]["specular"] = 1e39;
  expectError(j, "materials.m.specular", "at most 1e6");
  j = baseScene();
  j["materials"]["m"]["ambient"] = 1e7;
  expectError(j, "materials.m.ambient", "at most 1e6");
  j = baseScene();
  j["materials"]["m"]["diffuse"] = {{"checker", {{"a", {1, 1, 1}}, {"b", {0, 0, 1e39}}}}};
  expectError(j, "materials.m.diffuse.checker.b[2]", "at most 1e6");
  // the limit itself loads
  j = baseScene();
  j["lights"][0]["intensity"] = 1e6;
  j["ambient"] = 1e6;
  j["materials"]["m"]["diffuse"] = {1e6, 0, 0};
  EXPECT_EQ(load(j).lights[0].color.x, 1e6);
}

// Animation keys were only checked for eye != target: a key looking along camera.up, or
// two keys whose interpolation passes eye through target, rendered NaN frames (exit 0).
TEST(SceneLoaderErrors, AnimationFrameCameraParallelToUpOrDegenerateNamed) {
  Json j = baseScene();
  j["animation"] = {{"frames", 3}, {"keys", {{{"frame", 0}}, {{"frame", 2}, {"eye", {0, 5, 0}}}}}};
  expectError(j, "animation.keys", "frame 2: the view direction (target - eye) is parallel to camera.up");
  // a key at frame 1 between two good ones
  j["animation"]["keys"] = {{{"frame", 0}}, {{"frame", 1}, {"eye", {0, -3, 0}}}, {{"frame", 2}}};
  expectError(j, "animation.keys", "frame 1: the view direction");
  // eye and target swap over 4 frames: they meet at frame 2 (no key there)
  j["animation"] = {{"frames", 5},
                    {"keys", {{{"frame", 0}, {"eye", {0, 0, 5}}, {"target", {0, 0, -5}}},
                              {{"frame", 4}, {"eye", {0, 0, -5}}, {"target", {0, 0, 5}}}}}};
  expectError(j, "animation.keys", "frame 2: the camera's eye and target coincide");
  // keys 1e308 apart: the interpolated view direction overflows
  j["animation"]["keys"] = {{{"frame", 0}, {"eye", {1e308, 0, 0}}}, {{"frame", 4}, {"eye", {-1e308, 0, 0}}}};
  expectError(j, "animation.keys", "not finite");
  // a path that keeps eye and target apart and off the up axis loads
  j["animation"]["keys"] = {{{"frame", 0}, {"eye", {0, 0, 5}}}, {{"frame", 4}, {"eye", {5, 0, 0}}}};
  const Scene s = load(j);
  EXPECT_EQ(s.animation.frames, 5);
}

// `"positions": [], "indices": []`, and an object whose every triangle is dropped (all
// degenerate, or a box from -1e308 to 1e308: non-finite), loaded with a warning ("object has
// no triangles left") and rendered nothing; an empty mesh file is an error, so are these.
TEST(SceneLoaderErrors, EmptyMeshesNamed) {
  expectError(withObject({{"type", "triangles"}, {"positions", {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}}},
                          {"indices", {{0, 1, 2}, {0, 0, 1}}}}),
              "objects[0]", "dropped 2 degenerate (zero-area) triangles: the object has no triangles left");
  expectError(withObject({{"type", "box"}, {"min", {-1e308, -1e308, -1e308}}, {"max", {1e308, 1e308, 1e308}}}),
              "objects[0]", "12 invalid (non-finite vertex) triangles: the object has no triangles left");
  expectError(withObject({{"type", "triangles"}, {"positions", Json::array()}, {"indices", Json::array()}}),
              "objects[0].indices", "at least one triangle");
  expectError(withObject({{"type", "triangles"}, {"positions", {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}},
                          {"indices", Json::array()}}),
              "objects[0].indices", "at least one triangle");
}

// A 200-byte PLY whose header declares 2e9 vertices, or whose one face has 2e9 indices:
// assimp reserved them first (8-24 GB, seconds of page faults, or std::bad_alloc). The
// counts must fit the file's size.
TEST(SceneLoaderMesh, PlyHeaderCountsLargerThanTheFileNamed) {
  TempDir dir;
  const std::string header = "ply\nformat binary_little_endian 1.0\nelement vertex VCOUNT\nproperty float x\n"
                             "property float y\nproperty float z\nelement face FCOUNT\n"
                             "property list uchar int vertex_indices\nend_header\n";
  auto ply = [&](const std::string& v, const std::string& f, const std::string& data) {
    std::string h = header;
    h.replace(h.find("VCOUNT"), 6, v);
    h.replace(h.find("FCOUNT"), 6, f);
    return h + data;
  };
  // 3 vertices and 1 triangle, little-endian binary
  std::string data;
  const float xyz[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
  data.append(reinterpret_cast<const char*>(xyz), sizeof xyz);
  data.push_back(char(3));
  const int32_t idx[3] = {0, 1, 2};
  data.append(reinterpret_cast<const char*>(idx), sizeof idx);
  dir.write("ok.ply", ply("3", "1", data));
  EXPECT_EQ(loadScene(dir.write("ok.json", withObject({{"type", "mesh"}, {"file", "ok.ply"}}).dump()))
                .triangleCount(),
            1u);
  for (const auto& [v, f, what] : {std::tuple<std::string, std::string, std::string>{"2000000000", "1", "2000000000 'vertex'"},
                                   {"3", "2000000000", "2000000000 'face'"},
                                   {"4", "2", "more elements than its 49 bytes of data"}}) {
    dir.write("huge.ply", ply(v, f, data));
    std::string msg;
    try {
      loadScene(dir.write("huge.json", withObject({{"type", "mesh"}, {"file", "huge.ply"}}).dump()));
    } catch (const InputError& e) {
      msg = e.what();
    }
    EXPECT_NE(msg.find("huge.json: objects[0].file: cannot read mesh"), std::string::npos) << msg;
    EXPECT_NE(msg.find(what), std::string::npos) << msg;
  }
  // a face of 2e9 indices in the data (binary, then ASCII)
  std::string h = header;  // the face's count a uint (4 bytes) in place of the uchar
  h.replace(h.find("list uchar"), 10, "list uint ");
  const uint32_t n = 2000000000u;
  const std::string longList = data.substr(0, 36) + std::string(reinterpret_cast<const char*>(&n), 4) + data.substr(37);
  h.replace(h.find("VCOUNT"), 6, "3");
  h.replace(h.find("FCOUNT"), 6, "1");
  std::string ascii = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
                      "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n";
  for (const auto& [name, text] : {std::pair<std::string, std::string>{"list.ply", h + longList},
                                   {"alist.ply", ascii + "2000000000 0 1 2\n"}}) {
    dir.write(name, text);
    std::string msg;
    try {
      loadScene(dir.write("list.json", withObject({{"type", "mesh"}, {"file", name}}).dump()));
    } catch (const InputError& e) {
      msg = e.what();
    }
    EXPECT_NE(msg.find("its 'face' element 0 has a list of 2000000000 items"), std::string::npos) << name << ": " << msg;
  }
  // the last ASCII line without its newline still loads
  dir.write("last.ply", ascii + "3 0 1 2");
  EXPECT_EQ(loadScene(dir.write("last.json", withObject({{"type", "mesh"}, {"file", "last.ply"}}).dump()))
                .triangleCount(),
            1u);
}

// 52 icospheres of subdivision 8 (68M triangles) in a few hundred bytes of JSON used to be
// generated until memory ran out (1000 of them: 1.3 billion triangles, std::bad_alloc or the
// OOM killer). The declared counts are summed before anything is generated.
TEST(SceneLoaderErrors, SceneTriangleBudgetCheckedBeforeGenerating) {
  Json j = baseScene();
  j["objects"] = Json::array();
  for (int i = 0; i < 52; ++i)
    j["objects"].push_back({{"type", "icosphere"}, {"subdivisions", i == 0 ? Json(8.0) : Json(8)}});
  expectError(j, "objects", "the scene would have 68157440 triangles, more than 67108864");
  j["objects"] = Json::array();
  for (int i = 0; i < 9; ++i) j["objects"].push_back({{"type", "terrain"}, {"size", 2048}});
  expectError(j, "objects", "the scene would have 75497472 triangles");
  // below the budget, and a bad count keeps its own error
  j["objects"] = {{{"type", "icosphere"}, {"subdivisions", 2}}, {{"type", "icosphere"}, {"subdivisions", 99}}};
  expectError(j, "objects[1].subdivisions", "must be in 0..8");
}

// A mesh file placed several times is read once; each placement keeps its own transform.
TEST(SceneLoaderMesh, SameFileTwiceReadOnceTransformedApart) {
  TempDir dir;
  dir.write("quad.obj", kQuadObj);
  Json j = baseScene();
  j["objects"] = {{{"type", "mesh"}, {"file", "quad.obj"}},
                  {{"type", "mesh"}, {"file", "./quad.obj"}, {"transform", {{"translate", {10, 0, 0}}}}},
                  {{"type", "mesh"}, {"file", "quad.obj"}}};
  const Scene s = loadScene(dir.write("scene.json", j.dump()));
  ASSERT_EQ(s.meshes.size(), 3u);
  for (const Mesh& m : s.meshes) ASSERT_EQ(m.positions.size(), 4u);
  for (size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(s.meshes[1].positions[i], s.meshes[0].positions[i] + Vec3(10, 0, 0));
    EXPECT_EQ(s.meshes[2].positions[i], s.meshes[0].positions[i]);
  }
}

// Any format assimp knows was read, by extension or by content: an OFF file whose header
// declares 2e9 vertices ran out of memory (std::bad_alloc, exit 2 only by luck of the
// allocator). Mesh files are the formats of docs/scene-format.md, named by extension (any case).
TEST(SceneLoaderMesh, OnlyObjPlyGltfByExtension) {
  TempDir dir;
  dir.write("huge.off", "OFF\n2000000000 1 0\n0 0 0\n");
  dir.write("quad.mesh", kQuadObj);
  dir.write("QUAD.OBJ", kQuadObj);
  for (const char* name : {"huge.off", "quad.mesh"}) {
    std::string msg;
    try {
      loadScene(dir.write("scene.json", withObject({{"type", "mesh"}, {"file", name}}).dump()));
    } catch (const InputError& e) {
      msg = e.what();
    }
    EXPECT_NE(msg.find("scene.json: objects[0].file: unsupported mesh format"), std::string::npos) << msg;
    EXPECT_NE(msg.find("(OBJ, PLY, glTF, FBX, NFF: .obj .ply .gltf .glb .fbx .nff)"), std::string::npos) << msg;
  }
  EXPECT_EQ(loadScene(dir.write("ok.json", withObject({{"type", "mesh"}, {"file", "QUAD.OBJ"}}).dump())).triangleCount(),
            2u);
}

// A 2 GB scene file was read whole, then parsed: std::bad_alloc, "internal error", exit 1
// where memory is short. At most 1 GiB (sparse here: no disk is used).
TEST(SceneLoaderErrors, SceneFileAbove1GiBNamed) {
  TempDir dir;
  const fs::path p = dir.write("big.json", "{");
  fs::resize_file(p, uintmax_t(2) << 30);
  std::string msg;
  try {
    loadScene(p);
  } catch (const InputError& e) {
    msg = e.what();
  }
  EXPECT_NE(msg.find("big.json: the scene file is 2147483648 bytes, more than 1 GiB"), std::string::npos) << msg;
}

}  // namespace
}  // namespace tegel

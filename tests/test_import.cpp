// Scene import (core/scene_import.h, core/nff_reader.cpp, core/framing.h): the mapping rules of
// docs/scene-format.md "Importing other formats" on the corpus scripts/gen_import_corpus.py
// writes (glTF, GLB, OBJ/MTL, NFF), hostile NFF input, --print-scene round trips, automatic
// framing of the bunny and the Sponza atrium, and every corpus scene rendered by the three
// backends, agreeing with the reference as tests/test_differential.cpp requires.
#include "cli/backends.h"
#include "cli_run.h"
#include "core/framing.h"
#include "core/geometry.h"
#include "core/image_io.h"
#include "core/image_metrics.h"
#include "core/render.h"
#include "core/scene.h"
#include "core/scene_import.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <unistd.h>

namespace tegel {
namespace {

namespace fs = std::filesystem;
const fs::path kSource = TEGEL_SOURCE_DIR;
constexpr double kPi = 3.14159265358979323846;

// The corpus, generated once per test program into a fresh folder.
const fs::path& corpus() {
  static const fs::path dir = [] {
    const fs::path d = fs::temp_directory_path() / ("tegel_import_" + std::to_string(::getpid()));
    fs::create_directories(d);
    const std::string cmd = "python3 " + (kSource / "scripts/gen_import_corpus.py").string() + " " + d.string();
    if (std::system(cmd.c_str()) != 0) throw std::runtime_error("failed: " + cmd);
    return d;
  }();
  return dir;
}

fs::path writeFile(const std::string& name, const std::string& text) {
  const fs::path p = corpus() / name;
  std::ofstream(p, std::ios::binary) << text;
  return p;
}

const Mesh& meshNamed(const Scene& s, const std::string& part) {
  for (const Mesh& m : s.meshes)
    if (m.name.find(part) != std::string::npos) return m;
  throw std::runtime_error("no mesh named " + part);
}
Vec3 centroid(const Mesh& m) {
  Vec3 c(0);
  for (const Vec3& p : m.positions) c += p;
  return c / double(m.positions.size());
}
const Material& material(const Scene& s, const std::string& name) {
  const uint32_t i = s.materialIndex(name);
  if (i == UINT32_MAX) throw std::runtime_error("no material " + name);
  return s.materials[i];
}
size_t warningsWith(const Scene& s, const std::string& what) {
  size_t n = 0;
  for (const std::string& w : s.warnings) n += w.find(what) != std::string::npos;
  return n;
}

#define EXPECT_VEC_NEAR(a, b, eps)   \
  do {                               \
    const Vec3 a_ = (a), b_ = (b);   \
    EXPECT_NEAR(a_.x, b_.x, eps);    \
    EXPECT_NEAR(a_.y, b_.y, eps);    \
    EXPECT_NEAR(a_.z, b_.z, eps);    \
  } while (0)

Vec3 rotX(const Vec3& v, double deg) {
  const double a = deg * kPi / 180, c = std::cos(a), s = std::sin(a);
  return {v.x, c * v.y - s * v.z, s * v.y + c * v.z};
}
Vec3 rotY(const Vec3& v, double deg) {
  const double a = deg * kPi / 180, c = std::cos(a), s = std::sin(a);
  return {c * v.x + s * v.z, v.y, -s * v.x + c * v.z};
}

TEST(ImportFormat, ChosenByExtensionAndSniffed) {
  EXPECT_EQ(sceneFormatOf("a.GLTF"), SceneFormat::Gltf);
  EXPECT_EQ(sceneFormatOf("a.glb"), SceneFormat::Gltf);
  EXPECT_EQ(sceneFormatOf("a.Obj"), SceneFormat::Obj);
  EXPECT_EQ(sceneFormatOf("a.nff"), SceneFormat::Nff);
  EXPECT_EQ(sceneFormatOf("a.fbx"), SceneFormat::Fbx);
  EXPECT_EQ(sceneFormatOf("a.json"), SceneFormat::Json);
  fs::copy_file(corpus() / "corpus.glb", corpus() / "binary.model", fs::copy_options::overwrite_existing);
  EXPECT_EQ(sceneFormatOf(corpus() / "binary.model"), SceneFormat::Gltf);
  EXPECT_EQ(sceneFormatOf(writeFile("text.model", "  {\"version\": 1}")), SceneFormat::Json);
  // a sniffed PLY reads through the PLY reader, whatever its extension
  const fs::path ply = writeFile("tri.model", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                                              "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
                                              "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
  EXPECT_EQ(sceneFormatOf(ply), SceneFormat::Ply);
  const Scene s = loadScene(ply);
  EXPECT_EQ(s.imported.format, "ply");
  EXPECT_EQ(s.triangleCount(), 1u);
  EXPECT_TRUE(s.imported.cameraFramed);
}

TEST(ImportGltf, CamerasMapToFovAndImageSize) {
  const Scene s = loadScene(corpus() / "corpus.gltf");
  EXPECT_EQ(s.imported.format, "gltf");
  EXPECT_EQ(s.imported.cameras, 2u);
  EXPECT_EQ(s.imported.cameraName, "main");
  EXPECT_FALSE(s.imported.cameraFramed);
  EXPECT_NEAR(s.camera.fovY, 0.7 * 180 / kPi, 1e-4);  // yfov 0.7 rad
  EXPECT_EQ(s.image.width, 640);
  EXPECT_EQ(s.image.height, 400);  // 640 / aspectRatio 1.6
  EXPECT_VEC_NEAR(s.camera.eye, Vec3(0, 2.2, 7), 1e-5);
  EXPECT_VEC_NEAR(glm::normalize(s.camera.target - s.camera.eye), rotX(Vec3(0, 0, -1), -14), 1e-5);
  // by name and by index; no aspect ratio: the image size stays the default
  for (const std::string pick : {"top", "1"}) {
    const Scene t = loadScene(corpus() / "corpus.gltf", {pick});
    EXPECT_EQ(t.imported.cameraName, "top");
    EXPECT_NEAR(t.camera.fovY, 0.9 * 180 / kPi, 1e-4);
    EXPECT_EQ(t.image.height, 360);
    EXPECT_VEC_NEAR(t.camera.eye, Vec3(0, 9, 0), 1e-5);
    EXPECT_VEC_NEAR(glm::normalize(t.camera.target - t.camera.eye), Vec3(0, -1, 0), 1e-5);
  }
  try {
    loadScene(corpus() / "corpus.gltf", {"2"});
    FAIL() << "camera 2 accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("has 2 cameras (0: 'main', 1: 'top')"), std::string::npos) << e.what();
  }
  EXPECT_THROW(loadScene(corpus() / "corpus.gltf", {"nosuch"}), InputError);
}

TEST(ImportGltf, PunctualLights) {
  const Scene s = loadScene(corpus() / "corpus.gltf");
  ASSERT_EQ(s.lights.size(), 3u);
  EXPECT_FALSE(s.imported.lightsAdded);
  EXPECT_EQ(s.lights[0].type, Light::Type::Directional);
  // the node's rotation turns -z; colour x intensity
  EXPECT_VEC_NEAR(s.lights[0].color, Vec3(0.7), 1e-6);
  EXPECT_NEAR(glm::length(s.lights[0].direction), 1.0, 1e-9);
  EXPECT_LT(s.lights[0].direction.y, -0.5);
  EXPECT_EQ(s.lights[1].type, Light::Type::Point);
  EXPECT_VEC_NEAR(s.lights[1].position, Vec3(3, 5, 4), 1e-6);
  EXPECT_VEC_NEAR(s.lights[1].color, Vec3(0.5, 0.45, 0.4), 1e-6);
  EXPECT_EQ(s.lights[2].type, Light::Type::Point);  // the spot light, as a point light
  EXPECT_VEC_NEAR(s.lights[2].position, Vec3(-3, 4, 2), 1e-6);
  EXPECT_EQ(warningsWith(s, "1 spot lights rendered as point lights"), 1u);
}

TEST(ImportGltf, MetallicRoughnessTransmissionIor) {
  const Scene s = loadScene(corpus() / "corpus.gltf");
  const Material& red = material(s, "red_plastic");  // metallic 0, roughness 0.5
  EXPECT_VEC_NEAR(red.diffuse, Vec3(0.8, 0.15, 0.1), 1e-6);
  EXPECT_VEC_NEAR(red.specular, Vec3(0.5), 1e-6);  // 1 - roughness
  EXPECT_NEAR(red.shininess, 2 / std::pow(0.5, 4) - 2, 1e-9);  // 30
  EXPECT_EQ(red.reflect, 0);
  const Material& mirror = material(s, "mirror");  // metallic 1, roughness 0
  EXPECT_EQ(mirror.reflect, 1);
  EXPECT_VEC_NEAR(mirror.diffuse, Vec3(0), 1e-9);  // a metal has no diffuse term
  EXPECT_EQ(mirror.shininess, 1e4);                // capped
  const Material& glass = material(s, "glass");
  EXPECT_EQ(glass.transmit, 1);
  EXPECT_NEAR(glass.ior, 1.5, 1e-6);
  EXPECT_VEC_NEAR(glass.diffuse, Vec3(0), 1e-9);  // transmission replaces the diffuse term
  const Material& floor = material(s, "floor");   // roughness 1: no highlight
  EXPECT_VEC_NEAR(floor.specular, Vec3(0), 1e-9);
  EXPECT_EQ(floor.shininess, 0);
  EXPECT_EQ(s.materials.size(), 4u);  // assimp's extra default material is unused: dropped
}

TEST(ImportGltf, NodeHierarchyAndInstancing) {
  const Scene s = loadScene(corpus() / "corpus.gltf");
  EXPECT_EQ(s.meshes.size(), 6u);  // floor, three cubes, two balls
  EXPECT_EQ(s.imported.sourceMeshes, 4u);  // the cube converted once for its three nodes
  size_t cubes = 0;
  for (const Mesh& m : s.meshes) cubes += m.name.find("cube at node") != std::string::npos;
  EXPECT_EQ(cubes, 3u);
  // group: translate (0, 0.5, -0.5), rotate y 30, scale 0.8; stack: translate (0, 1, 0)
  const Vec3 group(0, 0.5, -0.5);
  EXPECT_VEC_NEAR(centroid(meshNamed(s, "node cube_c")), group + rotY(0.8 * Vec3(0, 1, 0), 30), 1e-5);
  EXPECT_VEC_NEAR(centroid(meshNamed(s, "node cube_a")), group + rotY(0.8 * Vec3(-1.5, 0.125, 0), 30), 1e-5);
  // cube_c: 0.8 * 0.5 = 0.4 wide; its triangles keep their area ratio
  const Mesh& c = meshNamed(s, "node cube_c");
  double area = 0;
  for (const auto& t : c.indices)
    area += 0.5 * glm::length(glm::cross(c.positions[t[1]] - c.positions[t[0]], c.positions[t[2]] - c.positions[t[0]]));
  EXPECT_NEAR(area, 6 * 0.4 * 0.4, 1e-5);
  EXPECT_TRUE(c.closed);
  // the buffer is an input of the scene (the command line refuses to write over it)
  bool bin = false;
  for (const SceneInput& in : s.inputs) bin |= in.path.filename() == "corpus.bin";
  EXPECT_TRUE(bin);
}

TEST(ImportGltf, BinaryGlbIsTheSameScene) {
  const Scene a = loadScene(corpus() / "corpus.gltf"), b = loadScene(corpus() / "corpus.glb");
  ASSERT_EQ(a.meshes.size(), b.meshes.size());
  for (size_t i = 0; i < a.meshes.size(); ++i) EXPECT_EQ(a.meshes[i].positions, b.meshes[i].positions);
  EXPECT_EQ(a.camera.eye, b.camera.eye);
  EXPECT_EQ(a.lights.size(), b.lights.size());
  EXPECT_EQ(a.materials.size(), b.materials.size());
}

TEST(ImportGltf, UnmappableThingsWarnOncePerKind) {
  const Scene s = loadScene(corpus() / "unmapped.gltf");
  EXPECT_EQ(s.meshes.size(), 1u);  // rendering goes on
  EXPECT_EQ(warningsWith(s, "textures (in 1 materials) ignored"), 1u);
  EXPECT_EQ(warningsWith(s, "1 emissive materials"), 1u);
  EXPECT_EQ(warningsWith(s, "1 meshes with morph targets"), 1u);
  EXPECT_EQ(warningsWith(s, "1 animations ignored"), 1u);
  EXPECT_TRUE(s.imported.cameraFramed);
  EXPECT_TRUE(s.imported.lightsAdded);
}

TEST(ImportObj, MtlMapping) {
  const Scene s = loadScene(corpus() / "corpus.obj");
  EXPECT_EQ(s.imported.format, "obj");
  const Material& matte = material(s, "matte");
  EXPECT_VEC_NEAR(matte.diffuse, Vec3(0.7, 0.7, 0.65), 1e-6);
  ASSERT_TRUE(matte.ambient.has_value());
  EXPECT_NEAR(*matte.ambient, 0.1, 1e-6);  // Ka 1 1 1 scales the scene ambient 0.1
  const Material& shiny = material(s, "shiny");
  EXPECT_VEC_NEAR(shiny.specular, Vec3(0.6), 1e-6);
  EXPECT_NEAR(shiny.shininess, 80, 1e-6);
  EXPECT_FALSE(shiny.ambient.has_value());  // no Ka: the scene's ambient
  EXPECT_NEAR(material(s, "mirror").reflect, 0.9, 1e-6);  // illum 3: the largest Ks
  const Material& glass = material(s, "glass");          // illum 7, d 0.1, Ni 1.45
  EXPECT_NEAR(glass.transmit, 0.9, 1e-6);
  EXPECT_NEAR(glass.ior, 1.45, 1e-6);
  EXPECT_NEAR(glass.reflect, 0.2, 1e-6);
  EXPECT_NEAR(material(s, "translucent").transmit, 0.25, 1e-6);  // Tr 0.25
  EXPECT_EQ(material(s, "translucent").reflect, 0);
  bool mtl = false;
  for (const SceneInput& in : s.inputs) mtl |= in.path.filename() == "corpus.mtl";
  EXPECT_TRUE(mtl);
}

// FBX: the OBJ corpus exported by Debian's assimp-utils (`assimp export -ffbxa`, ASCII FBX),
// read back. (assimp 5.2.5 cannot read its own binary FBX export: "FBX-Tokenize ... block
// offset is out of range", an exit 2 naming the file.)
TEST(ImportFbx, TheObjCorpusExportedByAssimp) {
  if (!fs::exists("/usr/bin/assimp")) GTEST_SKIP() << "assimp-utils (/usr/bin/assimp) is not installed";
  const fs::path fbx = corpus() / "exported.fbx";
  const std::string cmd =
      "/usr/bin/assimp export " + (corpus() / "corpus.obj").string() + " " + fbx.string() + " -ffbxa >/dev/null 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  const Scene obj = loadScene(corpus() / "corpus.obj"), s = loadScene(fbx);
  EXPECT_EQ(s.imported.format, "fbx");
  EXPECT_EQ(s.triangleCount(), obj.triangleCount());
  EXPECT_VEC_NEAR(material(s, "shiny").diffuse, material(obj, "shiny").diffuse, 1e-6);
  EXPECT_VEC_NEAR(material(s, "shiny").specular, material(obj, "shiny").specular, 1e-6);
  const auto [lo, hi] = s.bounds();
  const auto [olo, ohi] = obj.bounds();
  EXPECT_VEC_NEAR(lo, olo, 1e-5);
  EXPECT_VEC_NEAR(hi, ohi, 1e-5);
}

// Every corner of the bounds lies inside the view (the bounding sphere fits the narrower side).
void expectBoundsInView(const Scene& s) {
  const auto [lo, hi] = s.bounds();
  const Vec3 f = glm::normalize(s.camera.target - s.camera.eye);
  const Vec3 r = glm::normalize(glm::cross(f, s.camera.up)), u = glm::cross(r, f);
  const double ty = std::tan(0.5 * s.camera.fovY * kPi / 180), tx = ty * s.image.width / s.image.height;
  for (int k = 0; k < 8; ++k) {
    const Vec3 p((k & 1) ? hi.x : lo.x, (k & 2) ? hi.y : lo.y, (k & 4) ? hi.z : lo.z);
    const Vec3 d = p - s.camera.eye;
    const double z = glm::dot(d, f);
    ASSERT_GT(z, 0);
    EXPECT_LE(std::abs(glm::dot(d, r)) / z, tx * 1.0001);
    EXPECT_LE(std::abs(glm::dot(d, u)) / z, ty * 1.0001);
  }
}

TEST(ImportFraming, ExteriorFramesTheBoundsWithHeadlightAndKeyLight) {
  const Scene s = loadScene(corpus() / "corpus.obj");
  EXPECT_TRUE(s.imported.cameraFramed);
  EXPECT_FALSE(s.imported.interior) << s.imported.enclosed;  // a floor with objects: half the rays escape
  EXPECT_NEAR(s.camera.fovY, 40, 1e-12);
  expectBoundsInView(s);
  ASSERT_EQ(s.lights.size(), 2u);
  EXPECT_TRUE(s.imported.lightsAdded);
  EXPECT_EQ(s.lights[0].type, Light::Type::Point);
  EXPECT_EQ(s.lights[0].position, s.camera.eye);  // the headlight
  EXPECT_EQ(s.lights[1].type, Light::Type::Directional);
  EXPECT_TRUE(s.lights[1].shadows);
  EXPECT_LT(glm::dot(s.lights[1].direction, s.camera.up), 0);  // from above
  // the direction the camera looks from is (0.45, 0.35, 1)
  const auto [lo, hi] = s.bounds();
  EXPECT_VEC_NEAR(glm::normalize(s.camera.eye - 0.5 * (lo + hi)), glm::normalize(Vec3(0.45, 0.35, 1)), 1e-9);
}

TEST(ImportFraming, TheBunnyIsSeenFromOutside) {
  const Scene s = loadScene(kSource / "scenes/meshes/bunny.obj");
  EXPECT_FALSE(s.imported.interior) << s.imported.enclosed;
  expectBoundsInView(s);
}

TEST(ImportFraming, InsideAClosedRoom) {
  // a box seen from inside: its faces wound inward, a cube on its floor
  std::string obj;
  const double h = 5;
  for (int k = 0; k < 8; ++k)
    obj += "v " + std::to_string((k & 4) ? 2 * h : -2 * h) + " " + std::to_string((k & 2) ? h : -h) + " " +
           std::to_string((k & 1) ? h : -h) + "\n";
  // the outward box faces reversed
  for (const char* f : {"f 1 3 4 2", "f 5 6 8 7", "f 1 2 6 5", "f 3 7 8 4", "f 1 5 7 3", "f 2 4 8 6"}) obj += f + std::string("\n");
  obj += "v -1 -5 -1\nv 1 -5 -1\nv 1 -3 -1\nv -1 -3 -1\nf 9 10 11 12\n";
  const Scene s = loadScene(writeFile("room.obj", obj));
  EXPECT_TRUE(s.imported.interior) << s.imported.enclosed;
  // 3/4 of the way to the end of x, a fifth of the way up
  EXPECT_VEC_NEAR(s.camera.eye, Vec3(-7.5, -3, 0), 1e-9);
  EXPECT_VEC_NEAR(s.camera.target, Vec3(2.5, -3, 0), 1e-9);
  EXPECT_EQ(s.camera.fovY, 60);
}

// Sponza (scenes/meshes/sponza.obj): an interior without materials, framed from inside.
TEST(ImportFraming, SponzaFromInside) {
  const Scene s = loadScene(kSource / "scenes/meshes/sponza.obj");
  EXPECT_EQ(s.triangleCount(), 66453u);  // 66,454 less the one zero-area triangle
  EXPECT_TRUE(s.imported.interior) << s.imported.enclosed;
  const auto [lo, hi] = s.bounds();
  for (int k = 0; k < 3; ++k) {
    EXPECT_GT(s.camera.eye[k], lo[k]);
    EXPECT_LT(s.camera.eye[k], hi[k]);
  }
  // rendered small: the walls fill the view, little background shows through the open roof
  Scene small = s;
  small.image.width = 64;
  small.image.height = 36;
  RenderOptions o = optionsFromScene(small);
  o.threads = 2;
  Renderer r(small, o, createBackend("ray"));
  Framebuffer fb;
  RenderStats st;
  r.renderFrame(small.camera, fb, st);
  const Image im = toImage(fb);
  size_t background = 0;
  for (int y = 0; y < im.height; ++y)
    for (int x = 0; x < im.width; ++x) {
      bool bg = true;
      for (int c = 0; c < 3; ++c) bg &= std::abs(im.at(x, y)[c] - float(small.image.background[c])) < 1e-6f;
      background += bg;
    }
  EXPECT_LT(double(background) / (im.width * im.height), 0.2);
}

TEST(ImportNff, MappingRules) {
  const Scene s = loadScene(corpus() / "corpus.nff");
  EXPECT_EQ(s.imported.format, "nff");
  EXPECT_VEC_NEAR(s.camera.eye, Vec3(0, -6, 3), 0);
  EXPECT_VEC_NEAR(s.camera.up, Vec3(0, 0, 1), 0);
  EXPECT_EQ(s.camera.fovY, 40);
  EXPECT_EQ(s.image.width, 96);
  EXPECT_EQ(s.image.height, 72);
  EXPECT_VEC_NEAR(s.image.background, Vec3(0.1, 0.2, 0.4), 0);
  ASSERT_EQ(s.lights.size(), 2u);
  EXPECT_VEC_NEAR(s.lights[0].color, Vec3(1 / std::sqrt(2.0)), 1e-12);  // no colour: 1/sqrt(lights)
  EXPECT_VEC_NEAR(s.lights[1].color, Vec3(0.5, 0.5, 0.6), 0);
  // f 0.9 0.8 0.7 Kd 0.7 Ks 0.3 Shine 30 T 0 ior 1
  const Material& m0 = s.materials[s.meshes[0].material];
  EXPECT_VEC_NEAR(m0.diffuse, 0.7 * Vec3(0.9, 0.8, 0.7), 1e-12);
  EXPECT_VEC_NEAR(m0.specular, Vec3(0.3), 0);
  EXPECT_EQ(m0.shininess, 30);
  EXPECT_EQ(m0.reflect, 0.3);
  ASSERT_EQ(s.spheres.size(), 1u);
  EXPECT_EQ(s.spheres[0].radius, 0.9);
  const Material& glass = s.materials[s.meshes[1].material];  // the patch
  EXPECT_EQ(glass.transmit, 0.8);
  EXPECT_EQ(glass.ior, 1.4);
  // polygon: 2 triangles, patch: 1, cone: 24 sides x 2
  ASSERT_EQ(s.meshes.size(), 3u);
  EXPECT_EQ(s.meshes[0].indices.size(), 2u);
  EXPECT_EQ(s.meshes[1].indices.size(), 1u);
  EXPECT_EQ(s.meshes[2].indices.size(), 48u);
  // the patch keeps its normals (normalized)
  EXPECT_VEC_NEAR(s.meshes[1].normals[0], glm::normalize(Vec3(0, -1, 0.3)), 1e-12);
  // the cone's normals point outward and its triangles are wound so
  const Mesh& cone = s.meshes[2];
  for (const auto& t : cone.indices) {
    const Vec3 g = glm::cross(cone.positions[t[1]] - cone.positions[t[0]], cone.positions[t[2]] - cone.positions[t[0]]);
    EXPECT_GT(glm::dot(g, cone.normals[t[0]]), 0);
    const Vec3 radial = cone.positions[t[0]] - Vec3(1.5, 1, cone.positions[t[0]].z);
    EXPECT_GT(glm::dot(cone.normals[t[0]], radial), 0);
  }
}

TEST(ImportNff, ConcavePolygonsAreEarClipped) {
  // an L of area 3 (a fan from vertex 0 would cover 4 and cross the outline)
  const ImportedFile f = readNff("p 6\n0 0 0\n2 0 0\n2 1 0\n1 1 0\n1 2 0\n0 2 0\n", "l.nff", 100);
  ASSERT_EQ(f.parts.size(), 1u);
  const Mesh& m = f.parts[0];
  ASSERT_EQ(m.indices.size(), 4u);
  double area = 0;
  for (const auto& t : m.indices) {
    const Vec3 g = glm::cross(m.positions[t[1]] - m.positions[t[0]], m.positions[t[2]] - m.positions[t[0]]);
    EXPECT_GT(g.z, 0);  // counter-clockwise, as the polygon
    area += 0.5 * glm::length(g);
  }
  EXPECT_NEAR(area, 3.0, 1e-12);
}

TEST(ImportNff, HostileInputNamesTheLine) {
  std::string lights;
  for (int i = 0; i < 33; ++i) lights += "l 0 0 " + std::to_string(i) + "\n";
  const struct {
    std::string text, expect;
  } cases[] = {
      {"p 5\n0 0 0\n1 0 0\n", "bad.nff:1: the polygon declares 5 vertices, more than the rest of the file holds"},
      {"s 0 0 0 abc\n", "bad.nff:1: 'abc' is not a number (s: radius)"},
      {"\n\nfoo 1 2 3\n", "bad.nff:3: unknown entity 'foo'"},
      {"s 0 0 0 1e999\n", "bad.nff:1: '1e999' is not a number"},
      {"p 99999999999\n", "bad.nff:1: p: vertex count 99999999999 is outside 3..65536"},
      {"p 2\n0 0 0\n1 0 0\n", "bad.nff:1: p: vertex count 2 is outside 3..65536"},
      {"c\n0 0 0 1\n0 0 0 1\n", "bad.nff:1: c: the base and apex must differ"},
      {"f 1 1 1\n", "bad.nff:1: the file ends early: expected f: Kd"},
      {"v\nfrom 0 0 0\nat 0 0 0\nup 0 1 0\nangle 40\ns 0 0 0 1\n", "bad.nff:1: 'at' must differ from 'from'"},
      {"v\nfrom 0 0 5\nat 0 0 0\nup 0 1 0\nangle 400\n", "bad.nff:5: angle must be in (0, 180) degrees"},
      {"v\nfrom 0 0 5\nat 0 0 0\nangle 40\ns 0 0 0 1\n", "bad.nff:1: the 'v' entity needs from, at, up and angle (missing: up)"},
      {"v\nfrom 0 0 5\nat 0 0 0\nup 0 1 0\nangle 40\nresolution 0 10\n", "bad.nff:6: resolution x 0 is outside 1..16384"},
      {"b 0 -1 0\ns 0 0 0 1\n", "bad.nff:1: b: colour components must be in 0..1e6"},
      {lights, "bad.nff:33: more than 32 lights"},
      {"# only a comment\n", "bad.nff:1: the file has no objects"},
      {"s 0 0 0 1\ns 0 0 0 1\ns 0 0 0 1\n", "bad.nff:3: more than 640 triangles"},
  };
  for (const auto& c : cases) {
    try {
      readNff(c.text, "bad.nff", 640);
      ADD_FAILURE() << "accepted: " << c.text;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(c.expect), std::string::npos) << "got: " << e.what();
    }
  }
}

// Mutations of the corpus NFF (deterministic: byte flips, deleted and duplicated spans,
// truncations, digits turned huge): each either reads or is an InputError, never a crash,
// a hang or another exception. The fuzz build (fuzz/) runs the sanitizers; this runs in
// every build.
TEST(ImportNff, MutatedFilesReadOrFailCleanly) {
  std::ifstream f(corpus() / "corpus.nff", std::ios::binary);
  const std::string seed((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  std::mt19937_64 rng(23);
  const std::string alphabet = "0123456789-+.eE \n#pcsfvlb9999999999";
  size_t ok = 0, refused = 0;
  for (int i = 0; i < 3000; ++i) {
    std::string t = seed;
    for (int k = 1 + int(rng() % 4); k > 0 && !t.empty(); --k) {
      const size_t at = rng() % t.size();
      switch (rng() % 5) {
        case 0: t[at] = alphabet[rng() % alphabet.size()]; break;
        case 1: t.erase(at, 1 + rng() % 16); break;
        case 2: t.insert(at, t.substr(at, 1 + rng() % 32)); break;
        case 3: t.resize(at); break;
        default: t.insert(at, "99999999999"); break;
      }
    }
    try {
      readNff(t, "m.nff", 1u << 20);
      ++ok;
    } catch (const InputError& e) {
      ASSERT_EQ(std::string(e.what()).rfind("m.nff:", 0), 0u) << e.what();
      ++refused;
    }
  }
  EXPECT_GT(ok, 0u);
  EXPECT_GT(refused, 0u);
}

TEST(ImportNff, CommandLineExitsTwoAndWritesNothing) {
  const fs::path bad = writeFile("truncated.nff", "v\nfrom 0 0 5\nat 0 0 0\nup 0 1 0\nangle 40\np 4\n0 0 0\n1 0 0\n");
  const fs::path out = corpus() / "truncated.png";
  const testing::CliResult r = testing::runTegel({"render", bad.string(), "-o", out.string()});
  EXPECT_EQ(r.exitCode, 2);
  EXPECT_NE(r.err.find("truncated.nff:6: the polygon declares 4 vertices"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out));
}

TEST(ImportJson, MeshObjectsTakeEveryFormatAndParts) {
  nlohmann::json j = {{"version", 1},
                      {"camera", {{"eye", {0, 3, 9}}, {"target", {0, 0, 0}}}},
                      {"objects", nlohmann::json::array({
                                      {{"type", "mesh"}, {"file", "corpus.nff"}},
                                      {{"type", "mesh"}, {"file", "corpus.glb"}, {"part", 3}},
                                  })}};
  const Scene s = loadSceneFromString(j.dump(), corpus() / "scene.json");
  ASSERT_EQ(s.meshes.size(), 2u);
  // polygon 2 + patch 1 + cone 48 + the sphere at level 3 (1280)
  EXPECT_EQ(s.meshes[0].indices.size(), 2u + 1u + 48u + 1280u);
  EXPECT_EQ(s.meshes[1].indices.size(), 12u);  // part 3: a cube
  j["objects"][1]["part"] = 6;
  try {
    loadSceneFromString(j.dump(), corpus() / "scene.json");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("objects[1].part: part 6 of"), std::string::npos) << e.what();
  }
}

Image renderWith(const Scene& scene, const RenderOptions& opt, const std::string& kind) {
  Renderer r(scene, opt, createBackend(kind));
  Framebuffer fb;
  RenderStats stats;
  r.renderFrame(scene.camera, fb, stats);
  return toImage(fb);
}

TEST(ImportPrintScene, RoundTripRendersTheSameImage) {
  for (const char* name : {"corpus.gltf", "corpus.obj", "corpus.nff"}) {
    const Scene s = loadScene(corpus() / name);
    RenderOptions o = optionsFromScene(s);
    o.width = 48, o.height = 32, o.threads = 2;
    const std::string text = resolvedSceneJson(s, o);
    const fs::path printed = writeFile(std::string(name) + ".json", text);
    const Scene back = loadScene(printed);
    EXPECT_EQ(back.triangleCount(), s.triangleCount()) << name;
    EXPECT_EQ(back.lights.size(), s.lights.size()) << name;
    EXPECT_EQ(back.image.width, 48) << name;
    RenderOptions bo = optionsFromScene(back);
    bo.threads = 2;
    const Image a = renderWith(s, o, "ray"), b = renderWith(back, bo, "ray");
    EXPECT_EQ(countOffPixels(a, b, 0.0), 0u) << name;
  }
}

// The differential criterion of tests/test_differential.cpp on an imported scene: the ray
// backend against the reference with every effect, the rasterizer against the reference with
// local lighting on the rasterizer's geometry (spheres as its icospheres), both at most 0.5%
// of the pixels off by more than 0.05.
void expectBackendsAgree(Scene scene, const std::string& what) {
  constexpr double kMaxOff = 0.005;
  scene.image.width = 96;
  scene.image.height = 64;
  RenderOptions o = optionsFromScene(scene);
  o.threads = 2;
  const Image ref = renderWith(scene, o, "reference"), ray = renderWith(scene, o, "ray");
  const double px = double(ref.width) * ref.height;
  EXPECT_LE(countOffPixels(ref, ray) / px, kMaxOff) << what << ": ray";
  Scene local = scene;
  local.render.maxDepth = 0;
  local.render.aaFixed = true;
  for (Light& l : local.lights) l.shadows = false;
  RenderOptions lo = optionsFromScene(local);
  lo.threads = 2;
  Scene tess = local;
  for (const Sphere& sp : local.spheres) {
    Material m = local.materials[sp.material];
    m.name += " (tessellated sphere)";
    m.shading = ShadingModel::Phong;
    tess.materials.push_back(m);
    Mesh mesh = tessellateSphere(sp, sp.tessellation);
    mesh.material = uint32_t(tess.materials.size() - 1);
    tess.meshes.push_back(std::move(mesh));
  }
  tess.spheres.clear();
  const Image lref = renderWith(tess, lo, "reference"), ras = renderWith(local, lo, "raster");
  EXPECT_LE(countOffPixels(lref, ras) / px, kMaxOff) << what << ": raster (local lighting)";
  // not a blank image: the scene is in view
  EXPECT_GT(countOffPixels(ref, renderWith(tess, lo, "reference"), 0.0), 0u) << what;
}

TEST(ImportDifferential, CorpusAgreesAcrossBackends) {
  expectBackendsAgree(loadScene(corpus() / "corpus.gltf"), "corpus.gltf camera main");
  expectBackendsAgree(loadScene(corpus() / "corpus.gltf", {"top"}), "corpus.gltf camera top");
  expectBackendsAgree(loadScene(corpus() / "corpus.glb"), "corpus.glb");
  expectBackendsAgree(loadScene(corpus() / "corpus.obj"), "corpus.obj (automatic framing)");
  expectBackendsAgree(loadScene(corpus() / "corpus.nff"), "corpus.nff");
}

TEST(ImportCli, InfoJsonAndBunnyRender) {
  CLI::App app{"tegel"};
  int code = 0;
  registerInfoCommand(app, code);
  const std::string file = (corpus() / "corpus.gltf").string();
  std::vector<std::string> argv = {"tegel", "info", file, "--json", "--width", "320"};
  std::vector<char*> ptrs;
  for (std::string& s : argv) ptrs.push_back(s.data());
  std::ostringstream out;
  auto* old = std::cout.rdbuf(out.rdbuf());
  app.parse(int(ptrs.size()), ptrs.data());
  std::cout.rdbuf(old);
  ASSERT_EQ(code, 0);
  const nlohmann::json j = nlohmann::json::parse(out.str());
  EXPECT_EQ(j["objects"]["triangles"], 12 * 3 + 2 + 2 * 396);
  EXPECT_EQ(j["lights"]["count"], 3);
  EXPECT_EQ(j["image"]["width"], 320);
  EXPECT_EQ(j["camera"]["chosen"], "main");
  EXPECT_GT(j["memory_estimate_bytes"]["total"].get<uint64_t>(), 0u);
  bool refraction = false;
  for (const auto& e : j["effects"]) refraction |= e["effect"] == "refraction" && e["on"] == true;
  EXPECT_TRUE(refraction);
  ASSERT_TRUE(j["backends"].contains("raster"));
  EXPECT_FALSE(j["backends"]["raster"]["drops"].empty());  // shadows, reflection, refraction
  EXPECT_TRUE(j["backends"]["ray"]["drops"].empty());

  const fs::path png = corpus() / "bunny.png";
  const testing::CliResult r = testing::runTegel(
      {"render", (kSource / "scenes/meshes/bunny.obj").string(), "-o", png.string(), "--width", "64", "--height", "48", "-q"});
  EXPECT_EQ(r.exitCode, 0) << r.err;
  EXPECT_TRUE(fs::exists(png));
}

}  // namespace
}  // namespace tegel

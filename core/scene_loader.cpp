// JSON scene loader (docs/scene-format.md, version 1), with nlohmann-json; mesh files
// through mesh_reader.h (PLY a reader of its own, OBJ and glTF assimp). Every error is an
// InputError "<file>: <json path>: <what>", an unknown key too; dropped triangles become
// warnings in Scene::warnings. Every number read is checked with std::isfinite (JSON has no
// NaN literal, but 1e999 parses as inf).
#include "geometry.h"
#include "file_source.h"
#include "mesh_reader.h"
#include "scene_import.h"
#include "scene.h"

#include <cstdio>
#include <limits>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <initializer_list>
#include <map>
#include <sstream>

namespace tegel {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;

constexpr int kMaxImageSize = 16384;   // width/height in 1..16384
constexpr int kMaxSpp = 4096;          // same limit as validateOptions (core/render.cpp)
constexpr int kMaxDepthLimit = 64;     // same limit as validateOptions
constexpr int kMaxLightCount = 32;     // = kMaxLights (core/shading.h): a 32-bit mask per sample
constexpr int kMaxSubdivisions = 8;    // 20 * 4^8 = 1.3M triangles per icosphere
constexpr int kMaxTerrainSize = 2048;  // 2 * 2048^2 = 8.4M triangles
constexpr int kMaxFrames = 1000000;
// Colour components, intensities and ambient (and a light's colour x intensity) are at most
// 1e6: the float lighting sums stay finite. A pixel sums at most 32 lights of 1e6 times a
// diffuse and specular of 1e6 (6.5e13), and the reflected and refracted weights of a
// bounce add up to at most 2, so 64 bounces give < 2^65 * 6.5e13 = 2.4e33 < 3.4e38 (float
// max). An intensity of 1e39 (finite in double) used to give infinite pixels.
constexpr double kMaxColor = 1e6;
// kMaxSceneTriangles (scene.h), 2^26 = 67M triangles (8 terrains or 51 icospheres of the
// largest size): about 2.4 GB of mesh data here and several times that in a backend. A few
// hundred bytes of JSON asking for 1000 icospheres of subdivision 8 (1.3 billion triangles)
// used to run out of memory (std::bad_alloc, exit 1, or the OOM killer).

const char* typeName(const Json& j) { return j.type_name(); }

class Loader {
 public:
  Loader(const fs::path& file, Scene& scene) : file_(file), scene_(scene) {
    base_ = file.has_parent_path() ? file.parent_path() : fs::path(".");
  }

  void load(const Json& root);

 private:
  [[noreturn]] void fail(const std::string& path, const std::string& what) const {
    throw InputError(file_.string() + ": " + path + ": " + what);
  }
  void warn(const std::string& path, const std::string& what) {
    scene_.warnings.push_back(file_.string() + ": " + path + ": " + what);
  }
  static std::string key(const std::string& path, const std::string& k) {
    return path.empty() ? k : path + "." + k;
  }
  static std::string idx(const std::string& path, size_t i) { return path + "[" + std::to_string(i) + "]"; }

  // Value readers: `path` names j itself.
  const Json& object(const Json& j, const std::string& path) const {
    if (!j.is_object()) fail(path, std::string("must be an object, got ") + typeName(j));
    return j;
  }
  const Json& array(const Json& j, const std::string& path) const {
    if (!j.is_array()) fail(path, std::string("must be an array, got ") + typeName(j));
    return j;
  }
  double number(const Json& j, const std::string& path) const {
    if (!j.is_number()) fail(path, std::string("must be a number, got ") + typeName(j));
    const double v = j.get<double>();
    if (!std::isfinite(v)) fail(path, "must be a finite number");
    return v;
  }
  int64_t integer(const Json& j, const std::string& path, int64_t lo, int64_t hi) const {
    const double v = number(j, path);
    if (v != std::floor(v)) fail(path, "must be an integer, got " + j.dump());
    if (v < double(lo) || v > double(hi))
      fail(path, "must be in " + std::to_string(lo) + ".." + std::to_string(hi) + ", got " + j.dump());
    return int64_t(v);
  }
  std::string string(const Json& j, const std::string& path) const {
    if (!j.is_string()) fail(path, std::string("must be a string, got ") + typeName(j));
    return j.get<std::string>();
  }
  bool boolean(const Json& j, const std::string& path) const {
    if (!j.is_boolean()) fail(path, std::string("must be true or false, got ") + typeName(j));
    return j.get<bool>();
  }
  Vec3 vec3(const Json& j, const std::string& path) const {
    if (!j.is_array() || j.size() != 3)
      fail(path, std::string("must be an array of 3 numbers, got ") + (j.is_array() ? "an array of " + std::to_string(j.size()) : typeName(j)));
    return {number(j[0], idx(path, 0)), number(j[1], idx(path, 1)), number(j[2], idx(path, 2))};
  }
  Vec3 color(const Json& j, const std::string& path) const {
    const Vec3 c = vec3(j, path);
    for (int i = 0; i < 3; ++i) {
      if (c[i] < 0) fail(idx(path, size_t(i)), "colour components must be >= 0");
      if (c[i] > kMaxColor) fail(idx(path, size_t(i)), "colour components must be at most 1e6, got " + j[i].dump());
    }
    return c;
  }
  // A non-negative brightness (intensity, ambient, grey specular) up to kMaxColor.
  double brightness(const Json& j, const std::string& path) const {
    const double v = number(j, path);
    if (v < 0) fail(path, "must be >= 0");
    if (v > kMaxColor) fail(path, "must be at most 1e6, got " + j.dump());
    return v;
  }

  // Member access on an object `o` at `path`.
  const Json* find(const Json& o, const char* k) const {
    auto it = o.find(k);
    return it == o.end() ? nullptr : &*it;
  }
  const Json& require(const Json& o, const std::string& path, const char* k) const {
    const Json* v = find(o, k);
    if (!v) fail(key(path, k), "missing required key");
    return *v;
  }
  // An unknown key is an error (a misspelt "radus" would otherwise render the default).
  void checkKeys(const Json& o, const std::string& path, std::initializer_list<const char*> allowed) const {
    for (auto it = o.begin(); it != o.end(); ++it) {
      bool ok = false;
      for (const char* a : allowed) ok = ok || it.key() == a;
      if (ok) continue;
      std::string known;
      for (const char* a : allowed) known += (known.empty() ? "" : ", ") + std::string(a);
      fail(key(path, it.key()), "unknown key (known here: " + known + ")");
    }
  }
  double optNumber(const Json& o, const std::string& path, const char* k, double def) const {
    const Json* v = find(o, k);
    return v ? number(*v, key(path, k)) : def;
  }

  void loadCamera(const Json& j, const std::string& path);
  void loadImage(const Json& j, const std::string& path);
  void loadRender(const Json& j, const std::string& path);
  void loadLight(const Json& j, const std::string& path);
  void loadMaterial(const Json& j, const std::string& path, const std::string& name);
  void loadObject(const Json& j, const std::string& path);
  void loadAnimation(const Json& j, const std::string& path);
  Mat4 loadTransform(const Json& o, const std::string& path, Vec3* uniformScale = nullptr);
  uint32_t materialOf(const Json& o, const std::string& path);
  Mesh loadMeshFile(const Json& o, const std::string& path);
  Mesh loadTriangles(const Json& o, const std::string& path);
  void addMesh(Mesh m, const std::string& path, const std::string& name);
  // The triangles the generated and inline objects will have (icosphere, terrain, box,
  // quad, triangles), summed before any is generated; values the loader will reject
  // count as 0 (their error comes later, with its path).
  static uint64_t declaredTriangles(const Json& objects);
  // Counts `n` more triangles (a mesh file's) for the object at `path`; InputError above
  // kMaxSceneTriangles.
  void countTriangles(uint64_t n, const std::string& path) {
    triangles_ += n;
    if (triangles_ > kMaxSceneTriangles)
      fail(path, "the scene would have more than " + std::to_string(kMaxSceneTriangles) + " triangles (this object: " +
                     std::to_string(n) + ")");
  }

  fs::path file_;
  fs::path base_;
  Scene& scene_;
  uint64_t triangles_ = 0;  // generated and loaded so far (kMaxSceneTriangles)
  std::map<std::string, Mesh> meshFiles_;  // mesh files read so far, before their transforms
  std::map<std::string, std::vector<Mesh>> imports_;  // files read for their parts ("part")
};

void Loader::load(const Json& root) {
  object(root, "(top level)");
  checkKeys(root, "", {"version", "description", "camera", "image", "render", "ambient", "lights",
                       "materials", "objects", "animation"});
  const int64_t version = integer(require(root, "", "version"), "version", INT32_MIN, INT32_MAX);
  if (version != 1) fail("version", "unsupported version " + std::to_string(version) + " (this tegel reads version 1)");
  if (const Json* d = find(root, "description")) string(*d, "description");
  loadCamera(require(root, "", "camera"), "camera");
  if (const Json* j = find(root, "image")) loadImage(*j, "image");
  if (const Json* j = find(root, "render")) loadRender(*j, "render");
  if (const Json* j = find(root, "ambient")) scene_.ambient = brightness(*j, "ambient");
  if (const Json* j = find(root, "lights")) {
    array(*j, "lights");
    if (j->size() > size_t(kMaxLightCount))
      fail("lights", "at most " + std::to_string(kMaxLightCount) + " lights are supported, got " +
                         std::to_string(j->size()));
    for (size_t i = 0; i < j->size(); ++i) loadLight((*j)[i], idx("lights", i));
  }
  if (const Json* j = find(root, "materials")) {
    object(*j, "materials");
    for (auto it = j->begin(); it != j->end(); ++it) loadMaterial(it.value(), "materials." + it.key(), it.key());
  }
  const Json& objects = array(require(root, "", "objects"), "objects");
  // was a warning: a render of nothing but the background is a mistake (a generator that
  // wrote no objects), not a result
  if (objects.empty()) fail("objects", "empty (the scene has no objects: its image would be the background only)");
  triangles_ = declaredTriangles(objects);
  if (triangles_ > kMaxSceneTriangles)
    fail("objects", "the scene would have " + std::to_string(triangles_) + " triangles, more than " +
                        std::to_string(kMaxSceneTriangles));
  for (size_t i = 0; i < objects.size(); ++i) {
    const size_t meshes = scene_.meshes.size(), spheres = scene_.spheres.size();
    loadObject(objects[i], idx("objects", i));
    for (size_t k = meshes; k < scene_.meshes.size(); ++k) scene_.meshes[k].object = uint32_t(i);
    for (size_t k = spheres; k < scene_.spheres.size(); ++k) scene_.spheres[k].object = uint32_t(i);
  }
  if (const Json* j = find(root, "animation")) loadAnimation(*j, "animation");
}

uint64_t Loader::declaredTriangles(const Json& objects) {
  auto intIn = [](const Json* v, int64_t lo, int64_t hi, int64_t def) -> int64_t {
    if (!v) return def;
    if (!v->is_number()) return -1;
    const double d = v->get<double>();  // 8.0 is an integer for integer() too
    if (!(d >= double(lo) && d <= double(hi)) || d != std::floor(d)) return -1;
    return int64_t(d);
  };
  uint64_t n = 0;
  for (const Json& o : objects) {
    if (!o.is_object() || !o.contains("type") || !o["type"].is_string()) continue;
    const std::string type = o["type"].get<std::string>();
    if (type == "icosphere") {
      const int64_t sub = intIn(o.contains("subdivisions") ? &o["subdivisions"] : nullptr, 0, kMaxSubdivisions, 3);
      if (sub >= 0) n += uint64_t(20) << (2 * sub);  // 20 * 4^sub
    } else if (type == "terrain") {
      const int64_t size = intIn(o.contains("size") ? &o["size"] : nullptr, 1, kMaxTerrainSize, -1);
      if (size > 0) n += 2 * uint64_t(size) * uint64_t(size);
    } else if (type == "triangles") {
      if (o.contains("indices") && o["indices"].is_array()) n += o["indices"].size();
    } else if (type == "box") {
      n += 12;
    } else if (type == "quad") {
      n += 2;
    }
  }
  return n;
}

void Loader::loadCamera(const Json& j, const std::string& path) {
  object(j, path);
  checkKeys(j, path, {"eye", "target", "up", "fov_y"});
  Camera& c = scene_.camera;
  c.eye = vec3(require(j, path, "eye"), key(path, "eye"));
  c.target = vec3(require(j, path, "target"), key(path, "target"));
  if (const Json* v = find(j, "up")) c.up = vec3(*v, key(path, "up"));
  c.fovY = optNumber(j, path, "fov_y", c.fovY);
  if (!(c.fovY > 0 && c.fovY < 180)) fail(key(path, "fov_y"), "must be in (0, 180) degrees");
  const Vec3 view = c.target - c.eye;
  if (glm::length(view) == 0) fail(key(path, "target"), "must differ from camera.eye");
  if (glm::length(c.up) == 0) fail(key(path, "up"), "must not be the zero vector");
  if (glm::length(glm::cross(glm::normalize(view), glm::normalize(c.up))) < 1e-9)
    fail(key(path, "up"), "must not be parallel to the view direction (target - eye)");
}

void Loader::loadImage(const Json& j, const std::string& path) {
  object(j, path);
  checkKeys(j, path, {"width", "height", "background"});
  ImageSettings& im = scene_.image;
  if (const Json* v = find(j, "width")) im.width = int(integer(*v, key(path, "width"), 1, kMaxImageSize));
  if (const Json* v = find(j, "height")) im.height = int(integer(*v, key(path, "height"), 1, kMaxImageSize));
  if (const Json* v = find(j, "background")) im.background = color(*v, key(path, "background"));
}

void Loader::loadRender(const Json& j, const std::string& path) {
  object(j, path);
  checkKeys(j, path, {"backend", "shading", "specular", "max_depth", "spp", "cull_backfaces", "aa"});
  RenderSettings& r = scene_.render;
  const std::string where = file_.string() + ": ";
  if (const Json* v = find(j, "backend")) r.backend = string(*v, key(path, "backend"));  // checked by the registry
  if (const Json* v = find(j, "shading")) r.shading = parseShading(string(*v, key(path, "shading")), where + key(path, "shading"));
  if (const Json* v = find(j, "specular")) r.specular = parseSpecular(string(*v, key(path, "specular")), where + key(path, "specular"));
  if (const Json* v = find(j, "max_depth")) r.maxDepth = int(integer(*v, key(path, "max_depth"), 0, kMaxDepthLimit));
  if (const Json* v = find(j, "spp")) r.spp = int(integer(*v, key(path, "spp"), 1, kMaxSpp));
  if (const Json* v = find(j, "cull_backfaces")) {
    const std::string p = key(path, "cull_backfaces");
    if (v->is_boolean()) r.cull = v->get<bool>() ? CullMode::On : CullMode::Off;
    else if (v->is_string() && v->get<std::string>() == "auto") r.cull = CullMode::Auto;
    else fail(p, "must be true, false or \"auto\"");
  }
  if (const Json* v = find(j, "aa")) {
    const std::string a = string(*v, key(path, "aa"));
    if (a != "stratified" && a != "fixed") fail(key(path, "aa"), "must be \"stratified\" or \"fixed\"");
    r.aaFixed = a == "fixed";
  }
}

void Loader::loadLight(const Json& j, const std::string& path) {
  object(j, path);
  Light l;
  const std::string type = string(require(j, path, "type"), key(path, "type"));
  if (type == "point") {
    checkKeys(j, path, {"type", "position", "intensity", "color", "shadows"});
    l.type = Light::Type::Point;
    l.position = vec3(require(j, path, "position"), key(path, "position"));
  } else if (type == "directional") {
    checkKeys(j, path, {"type", "direction", "intensity", "color", "shadows"});
    l.type = Light::Type::Directional;
    const Vec3 d = vec3(require(j, path, "direction"), key(path, "direction"));
    const double len = glm::length(d);
    if (!(len > 0) || !std::isfinite(len)) fail(key(path, "direction"), "must be a non-zero vector");
    l.direction = d / len;
  } else {
    fail(key(path, "type"), "unknown light type '" + type + "' (point, directional)");
  }
  const Json* iv = find(j, "intensity");
  const double intensity = iv ? brightness(*iv, key(path, "intensity")) : 1.0;
  Vec3 c(1, 1, 1);
  if (const Json* v = find(j, "color")) c = color(*v, key(path, "color"));
  l.color = c * intensity;
  if (std::max({l.color.x, l.color.y, l.color.z}) > kMaxColor)
    fail(key(path, "intensity"), "color x intensity must be at most 1e6 per component");
  if (const Json* v = find(j, "shadows")) l.shadows = boolean(*v, key(path, "shadows"));
  scene_.lights.push_back(l);
}

void Loader::loadMaterial(const Json& j, const std::string& path, const std::string& name) {
  object(j, path);
  checkKeys(j, path, {"diffuse", "specular", "shininess", "reflect", "transmit", "ior", "ambient", "shading"});
  Material m;
  m.name = name;
  if (const Json* v = find(j, "diffuse")) {
    const std::string p = key(path, "diffuse");
    if (v->is_object()) {
      checkKeys(*v, p, {"checker"});
      const std::string cp = key(p, "checker");
      const Json& c = object(require(*v, p, "checker"), cp);
      checkKeys(c, cp, {"a", "b", "scale"});
      Checker chk;
      if (const Json* a = find(c, "a")) chk.a = color(*a, key(cp, "a"));
      if (const Json* b = find(c, "b")) chk.b = color(*b, key(cp, "b"));
      chk.scale = optNumber(c, cp, "scale", chk.scale);
      if (!(chk.scale > 0)) fail(key(cp, "scale"), "must be > 0");
      m.checker = chk;
      m.diffuse = 0.5 * (chk.a + chk.b);
    } else {
      m.diffuse = color(*v, p);
    }
  }
  if (const Json* v = find(j, "specular")) {
    const std::string p = key(path, "specular");
    if (v->is_number()) {
      m.specular = Vec3(brightness(*v, p));
    } else if (v->is_array()) {
      m.specular = color(*v, p);
    } else {
      fail(p, std::string("must be a number or an RGB array, got ") + typeName(*v));
    }
  }
  m.shininess = optNumber(j, path, "shininess", m.shininess);
  if (m.shininess < 0) fail(key(path, "shininess"), "must be >= 0");
  m.reflect = optNumber(j, path, "reflect", m.reflect);
  if (m.reflect < 0 || m.reflect > 1) fail(key(path, "reflect"), "must be in [0, 1]");
  m.transmit = optNumber(j, path, "transmit", m.transmit);
  if (m.transmit < 0 || m.transmit > 1) fail(key(path, "transmit"), "must be in [0, 1]");
  m.ior = optNumber(j, path, "ior", m.ior);
  if (!(m.ior > 0)) fail(key(path, "ior"), "must be > 0");
  if (const Json* v = find(j, "ambient")) m.ambient = brightness(*v, key(path, "ambient"));
  if (const Json* v = find(j, "shading"))
    m.shading = parseShading(string(*v, key(path, "shading")), file_.string() + ": " + key(path, "shading"));
  scene_.materials.push_back(m);
}

uint32_t Loader::materialOf(const Json& o, const std::string& path) {
  const Json* v = find(o, "material");
  if (!v) {
    // No material named: a shared default grey (the material defaults), created on first use.
    uint32_t i = scene_.materialIndex("default");
    if (i == UINT32_MAX) {
      Material m;
      m.name = "default";
      scene_.materials.push_back(m);
      i = uint32_t(scene_.materials.size() - 1);
    }
    return i;
  }
  const std::string name = string(*v, key(path, "material"));
  const uint32_t i = scene_.materialIndex(name);
  if (i == UINT32_MAX) {
    std::string known;
    for (const Material& m : scene_.materials) known += (known.empty() ? "" : ", ") + m.name;
    fail(key(path, "material"), "unknown material '" + name + "' (" +
                                    (known.empty() ? "no materials defined" : "defined: " + known) + ")");
  }
  return i;
}

Mat4 Loader::loadTransform(const Json& o, const std::string& objPath, Vec3* scaleOut) {
  Vec3 translate(0), rotate(0), scale(1);
  if (const Json* t = find(o, "transform")) {
    const std::string path = key(objPath, "transform");
    object(*t, path);
    checkKeys(*t, path, {"translate", "rotate_deg", "scale"});
    if (const Json* v = find(*t, "translate")) translate = vec3(*v, key(path, "translate"));
    if (const Json* v = find(*t, "rotate_deg")) rotate = vec3(*v, key(path, "rotate_deg"));
    if (const Json* v = find(*t, "scale")) {
      const std::string p = key(path, "scale");
      scale = v->is_number() ? Vec3(number(*v, p)) : vec3(*v, p);
      if (scale.x == 0 || scale.y == 0 || scale.z == 0) fail(p, "must be non-zero");
    }
  }
  if (scaleOut) *scaleOut = scale;
  return makeTransform(translate, rotate, scale);
}

void Loader::addMesh(Mesh m, const std::string& path, const std::string& name) {
  m.name = path + " (" + name + ")";
  const auto [degenerate, invalid] = dropBadTriangles(m);
  if (degenerate || invalid) {
    std::string what = "dropped";
    if (degenerate) what += " " + std::to_string(degenerate) + " degenerate (zero-area)";
    if (degenerate && invalid) what += " and";
    if (invalid) what += " " + std::to_string(invalid) + " invalid (non-finite vertex)";
    what += (degenerate + invalid == 1) ? " triangle" : " triangles";
    // every triangle bad: an empty mesh, an error like an empty mesh file (was a warning)
    if (m.indices.empty()) fail(path, what + ": the object has no triangles left");
    warn(path, what);
    scene_.degenerateDropped += degenerate;
    scene_.invalidDropped += invalid;
  }
  m.closed = isClosedOutward(m);
  scene_.meshes.push_back(std::move(m));
}

Mesh Loader::loadTriangles(const Json& o, const std::string& path) {
  Mesh m;
  const std::string pp = key(path, "positions");
  const Json& pos = array(require(o, path, "positions"), pp);
  if (pos.size() > UINT32_MAX) fail(pp, "too many positions");
  for (size_t i = 0; i < pos.size(); ++i) m.positions.push_back(vec3(pos[i], idx(pp, i)));
  const std::string ip = key(path, "indices");
  const Json& ind = array(require(o, path, "indices"), ip);
  for (size_t i = 0; i < ind.size(); ++i) {
    const std::string tp = idx(ip, i);
    if (!ind[i].is_array() || ind[i].size() != 3) fail(tp, "must be an array of 3 vertex indices");
    std::array<uint32_t, 3> t{};
    for (size_t k = 0; k < 3; ++k) {
      const std::string kp = idx(tp, k);
      const double v = number(ind[i][k], kp);
      if (v != std::floor(v) || v < 0) fail(kp, "must be a non-negative integer, got " + ind[i][k].dump());
      if (v >= double(m.positions.size()))
        fail(kp, "index " + ind[i][k].dump() + " out of range (" + std::to_string(m.positions.size()) +
                     " positions)");
      t[k] = uint32_t(v);
    }
    m.indices.push_back(t);
  }
  if (m.indices.empty()) fail(ip, "must hold at least one triangle (an empty mesh)");
  if (const Json* nj = find(o, "normals")) {
    const std::string np = key(path, "normals");
    array(*nj, np);
    if (nj->size() != m.positions.size())
      fail(np, "must have one normal per position (" + std::to_string(m.positions.size()) + "), got " +
                   std::to_string(nj->size()));
    for (size_t i = 0; i < nj->size(); ++i) {
      const Vec3 n = vec3((*nj)[i], idx(np, i));
      const double len = glm::length(n);
      m.normals.push_back(len > 0 ? n / len : Vec3(0));
    }
  } else {
    computeVertexNormals(m);
  }
  return m;
}

Mesh Loader::loadMeshFile(const Json& o, const std::string& path) {
  const std::string fp = key(path, "file");
  const std::string name = string(require(o, path, "file"), fp);
  const fs::path p = fs::path(name).is_absolute() ? fs::path(name) : base_ / name;
  const file_source::Kind kind = file_source::stat(p);  // on disk, or as rank 0 sent it
  if (kind == file_source::Kind::Missing) fail(fp, "mesh file not found: " + p.string());
  if (kind == file_source::Kind::NotRegular) fail(fp, "not a regular file: " + p.string());
  // the documented formats only: assimp reads dozens more (OFF, STL, 3DS, ...), each one more
  // parser to trust with counts from the file (an OFF header of 2e9 vertices: bad_alloc)
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  if (ext != ".obj" && ext != ".ply" && ext != ".gltf" && ext != ".glb" && ext != ".fbx" && ext != ".nff")
    fail(fp, "unsupported mesh format '" + p.extension().string() + "' in " + p.string() +
                 " (OBJ, PLY, glTF, FBX, NFF: .obj .ply .gltf .glb .fbx .nff)");
  // one read per file: a scene placing the bunny 1000 times read and welded it 1000 times
  // before kMaxSceneTriangles stopped it
  const std::string cacheKey = p.lexically_normal().string();
  if (const Json* pj = find(o, "part")) {
    // one placement of the importer's (scene_import.h), as --print-scene writes them
    const std::string pp = key(path, "part");
    const int64_t part = integer(*pj, pp, 0, INT32_MAX);
    auto it = imports_.find(cacheKey);
    if (it == imports_.end()) {
      ImportedFile f;
      try {
        f = importFile(p, kMaxSceneTriangles);
      } catch (const InputError& e) {
        fail(fp, e.what());
      }
      scene_.inputs.push_back({p, fp});
      for (const std::string& other : f.opened)
        if (other != p.string()) scene_.inputs.push_back({other, fp + ", read with " + p.string()});
      it = imports_.emplace(cacheKey, std::move(f.parts)).first;
    }
    if (uint64_t(part) >= it->second.size())
      fail(pp, "part " + std::to_string(part) + " of " + p.string() + ", which has " +
                   std::to_string(it->second.size()) + " parts (0.." + std::to_string(it->second.size()) + " - 1)");
    return it->second[size_t(part)];
  }
  if (auto it = meshFiles_.find(cacheKey); it != meshFiles_.end()) return it->second;
  MeshFile mf;
  try {
    mf = readMeshFile(p, kMaxSceneTriangles);  // mesh_reader.cpp: bounded, no hang, no abort
  } catch (const InputError& e) {
    fail(fp, e.what());
  }
  scene_.inputs.push_back({p, fp});
  for (const std::string& f : mf.opened)
    if (f != p.string()) scene_.inputs.push_back({f, fp + ", read with " + p.string()});
  if (mf.droppedFaces > 0)
    warn(fp, "dropped " + std::to_string(mf.droppedFaces) + " faces of fewer than 3 vertices in " + p.string());
  if (mf.mesh.indices.empty()) fail(fp, "mesh file " + p.string() + " contains no triangles");
  meshFiles_[cacheKey] = mf.mesh;
  return std::move(mf.mesh);
}

void Loader::loadObject(const Json& o, const std::string& path) {
  object(o, path);
  const std::string type = string(require(o, path, "type"), key(path, "type"));
  if (type == "sphere") {
    checkKeys(o, path, {"type", "center", "radius", "material", "tessellation", "transform"});
    Sphere s;
    s.center = vec3(require(o, path, "center"), key(path, "center"));
    s.radius = number(require(o, path, "radius"), key(path, "radius"));
    if (!(s.radius > 0)) fail(key(path, "radius"), "must be > 0");
    if (const Json* v = find(o, "tessellation"))
      s.tessellation = int(integer(*v, key(path, "tessellation"), 0, kMaxSubdivisions));
    s.material = materialOf(o, path);
    Vec3 scale;
    const Mat4 xf = loadTransform(o, path, &scale);
    if (std::abs(scale.x) != std::abs(scale.y) || std::abs(scale.x) != std::abs(scale.z))
      fail(key(key(path, "transform"), "scale"), "a sphere takes only a uniform scale");
    s.center = Vec3(xf * glm::dvec4(s.center, 1.0));
    s.radius *= std::abs(scale.x);
    if (!std::isfinite(s.radius) || !std::isfinite(s.center.x) || !std::isfinite(s.center.y) ||
        !std::isfinite(s.center.z))
      fail(key(path, "transform"), "transformed sphere is not finite");
    s.name = path + " (sphere)";
    scene_.spheres.push_back(s);
    return;
  }

  Mesh m;
  std::string name = type;
  if (type == "mesh") {
    checkKeys(o, path, {"type", "file", "part", "material", "transform"});
    m = loadMeshFile(o, path);
    countTriangles(m.indices.size(), path);
    name = "mesh " + o["file"].get<std::string>();
  } else if (type == "icosphere") {
    checkKeys(o, path, {"type", "center", "radius", "subdivisions", "material", "transform"});
    Vec3 center(0);
    if (const Json* v = find(o, "center")) center = vec3(*v, key(path, "center"));
    const double radius = optNumber(o, path, "radius", 1.0);
    if (!(radius > 0)) fail(key(path, "radius"), "must be > 0");
    int sub = 3;
    if (const Json* v = find(o, "subdivisions")) sub = int(integer(*v, key(path, "subdivisions"), 0, kMaxSubdivisions));
    m = makeIcosphere(sub);
    for (Vec3& p : m.positions) p = center + radius * p;
  } else if (type == "box") {
    checkKeys(o, path, {"type", "min", "max", "material", "transform"});
    const Vec3 lo = vec3(require(o, path, "min"), key(path, "min"));
    const Vec3 hi = vec3(require(o, path, "max"), key(path, "max"));
    for (int i = 0; i < 3; ++i)
      if (!(hi[i] > lo[i])) fail(key(path, "max"), "must be greater than min in every coordinate");
    m = makeBox(lo, hi);
  } else if (type == "quad") {
    checkKeys(o, path, {"type", "corners", "material", "transform"});
    const std::string cp = key(path, "corners");
    const Json& c = array(require(o, path, "corners"), cp);
    if (c.size() != 4) fail(cp, "must hold 4 corners, got " + std::to_string(c.size()));
    std::array<Vec3, 4> corners;
    for (size_t i = 0; i < 4; ++i) corners[i] = vec3(c[i], idx(cp, i));
    m = makeQuad(corners);
    if (!m.convex) {  // makeQuad's planarity test (relative 1e-9)
      const Vec3 n = glm::normalize(glm::cross(corners[1] - corners[0], corners[2] - corners[0]));
      char off[64];
      std::snprintf(off, sizeof off, "%.6g", std::abs(glm::dot(n, corners[3] - corners[0])));
      warn(cp, std::string("the 4 corners are not in one plane (corner 3 is ") + off +
                   " units off the plane of corners 0, 1, 2): it renders as two triangles folded "
                   "along the diagonal from corner 0 to corner 2");
    }
  } else if (type == "triangles") {
    checkKeys(o, path, {"type", "positions", "indices", "normals", "material", "transform"});
    m = loadTriangles(o, path);
  } else if (type == "terrain") {
    checkKeys(o, path, {"type", "size", "extent", "height", "seed", "material", "transform"});
    const int size = int(integer(require(o, path, "size"), key(path, "size"), 1, kMaxTerrainSize));
    const double extent = optNumber(o, path, "extent", 10.0);
    if (!(extent > 0)) fail(key(path, "extent"), "must be > 0");
    const double height = optNumber(o, path, "height", 2.0);
    if (height < 0) fail(key(path, "height"), "must be >= 0");
    uint32_t seed = 1;
    if (const Json* v = find(o, "seed")) seed = uint32_t(integer(*v, key(path, "seed"), 0, UINT32_MAX));
    m = makeTerrain(size, extent, height, seed);
  } else {
    fail(key(path, "type"), "unknown object type '" + type +
                                "' (mesh, sphere, icosphere, box, quad, triangles, terrain)");
  }
  m.material = materialOf(o, path);
  // Computed (area-weighted) normals need no recomputation after the transform: the sum of
  // cross products maps exactly by the inverse transpose, cross(Ma, Mb) = det(M) M^-T cross(a, b).
  if (find(o, "transform")) transformMesh(m, loadTransform(o, path));
  addMesh(std::move(m), path, name);
}

void Loader::loadAnimation(const Json& j, const std::string& path) {
  object(j, path);
  checkKeys(j, path, {"frames", "keys"});
  Animation& a = scene_.animation;
  a.frames = int(integer(require(j, path, "frames"), key(path, "frames"), 1, kMaxFrames));
  const std::string kp = key(path, "keys");
  const Json& keys = array(require(j, path, "keys"), kp);
  if (keys.empty()) fail(kp, "must hold at least one key");
  for (size_t i = 0; i < keys.size(); ++i) {
    const std::string p = idx(kp, i);
    object(keys[i], p);
    checkKeys(keys[i], p, {"frame", "eye", "target"});
    CameraKey k;
    k.frame = number(require(keys[i], p, "frame"), key(p, "frame"));
    if (k.frame < 0) fail(key(p, "frame"), "must be >= 0");
    k.eye = find(keys[i], "eye") ? vec3(keys[i]["eye"], key(p, "eye")) : scene_.camera.eye;
    k.target = find(keys[i], "target") ? vec3(keys[i]["target"], key(p, "target")) : scene_.camera.target;
    if (k.eye == k.target) fail(p, "eye and target must differ");
    a.keys.push_back(k);
  }
  std::stable_sort(a.keys.begin(), a.keys.end(),
                   [](const CameraKey& x, const CameraKey& y) { return x.frame < y.frame; });
  // Every frame's camera must be valid like camera is (a key, or an interpolation between
  // two keys, looking along camera.up or with eye = target used to render NaN pixels).
  // The frames are walked with a moving key index, eye and target interpolated as in
  // Scene::cameraAtFrame (which searches the keys for each frame: O(frames x keys)).
  const std::vector<CameraKey>& ks = a.keys;
  size_t seg = 0;
  for (int f = 0; f < a.frames; ++f) {
    while (seg + 1 < ks.size() && ks[seg + 1].frame < f) ++seg;
    Vec3 eye = ks.front().eye, target = ks.front().target;
    if (f >= ks.back().frame) {
      eye = ks.back().eye;
      target = ks.back().target;
    } else if (f > ks.front().frame) {
      const CameraKey &k0 = ks[seg], &k1 = ks[seg + 1];
      const double span = k1.frame - k0.frame;
      const double t = span > 0 ? (f - k0.frame) / span : 0.0;
      eye = glm::mix(k0.eye, k1.eye, t);
      target = glm::mix(k0.target, k1.target, t);
    }
    const Vec3 view = target - eye;
    const double len = glm::length(view);
    auto bad = [&](const char* what) { fail(kp, "frame " + std::to_string(f) + ": " + what); };
    if (!std::isfinite(len)) bad("the distance from eye to target is not finite");
    if (len == 0) bad("the camera's eye and target coincide");
    if (glm::length(glm::cross(view / len, glm::normalize(scene_.camera.up))) < 1e-9)
      bad("the view direction (target - eye) is parallel to camera.up");
  }
}

// "[json.exception.parse_error.101] parse error at line 2, column 3: ..." -> "parse error at ..."
std::string stripJsonPrefix(const std::string& what) {
  const auto p = what.find("] ");
  return p == std::string::npos ? what : what.substr(p + 2);
}

// SAX handler that builds the DOM (nlohmann's own json_sax_dom_parser) and tracks the JSON
// path of the current value, so that a number overflowing to inf (nlohmann error 406, e.g.
// 1e999) can be reported with its path like every other bad value.
class PathTrackingSax {
 public:
  struct Overflow {
    std::string path, token;
  };
  explicit PathTrackingSax(Json& root) : dom_(root, true) {}

  bool null() { return step(), dom_.null(); }
  bool boolean(bool v) { return step(), dom_.boolean(v); }
  bool number_integer(Json::number_integer_t v) { return step(), dom_.number_integer(v); }
  bool number_unsigned(Json::number_unsigned_t v) { return step(), dom_.number_unsigned(v); }
  bool number_float(Json::number_float_t v, const std::string& s) { return step(), dom_.number_float(v, s); }
  bool string(std::string& v) { return step(), dom_.string(v); }
  bool binary(Json::binary_t& v) { return step(), dom_.binary(v); }
  bool start_object(std::size_t n) {
    step();
    frames_.push_back({false, 0, {}});
    return dom_.start_object(n);
  }
  bool key(std::string& k) {
    frames_.back().key = k;
    return dom_.key(k);
  }
  bool end_object() {
    frames_.pop_back();
    return dom_.end_object();
  }
  bool start_array(std::size_t n) {
    step();
    frames_.push_back({true, -1, {}});
    return dom_.start_array(n);
  }
  bool end_array() {
    frames_.pop_back();
    return dom_.end_array();
  }
  template <class Exception>
  bool parse_error(std::size_t pos, const std::string& token, const Exception& ex) {
    if (ex.id == 406) {  // number overflow: the value whose event never came
      step();
      throw Overflow{path(), token};
    }
    return dom_.parse_error(pos, token, ex);  // throws ex
  }

 private:
  struct Frame {
    bool isArray;
    long index;
    std::string key;
  };
  void step() {
    if (!frames_.empty() && frames_.back().isArray) ++frames_.back().index;
  }
  std::string path() const {
    std::string p;
    for (const Frame& f : frames_) {
      if (f.isArray) p += "[" + std::to_string(f.index) + "]";
      else p += (p.empty() ? "" : ".") + f.key;
    }
    return p.empty() ? "(top level)" : p;
  }
  nlohmann::detail::json_sax_dom_parser<Json> dom_;
  std::vector<Frame> frames_;
};

}  // namespace

// Refuses scenes too small for the float backends (docs/hard-cases.md H16): below an extent of
// 1e-15 squared lengths of edges and offsets (~1e-30 and smaller) fall into float's
// denormal range (< 1.2e-38) or flush to zero, so normals, ray directions and depths break.
constexpr double kMinSceneExtent = 1e-15;

static void checkSceneScale(const Scene& scene) {
  const auto [lo, hi] = scene.bounds();
  if (!(hi.x >= lo.x)) return;  // no geometry
  const Vec3 d = hi - lo;
  const double extent = std::max({d.x, d.y, d.z});
  if (extent < kMinSceneExtent) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.3g", extent);
    throw InputError(scene.file.string() + ": objects: the scene's extent " + buf + " is below " +
                     "1e-15; the float backends would underflow (scale the scene up)");
  }
}

Scene loadSceneFromString(const std::string& text, const fs::path& file) {
  Json root;
  try {
    PathTrackingSax sax(root);
    Json::sax_parse(text, &sax);
  } catch (const PathTrackingSax::Overflow& o) {
    throw InputError(file.string() + ": " + o.path + ": number " + o.token +
                     " is out of range (must be a finite number)");
  } catch (const Json::exception& e) {
    const auto* pe = dynamic_cast<const Json::parse_error*>(&e);
    throw InputError(file.string() + ": (json): " + stripJsonPrefix(e.what()) +
                     (pe ? " (byte " + std::to_string(pe->byte) + ")" : std::string()));
  }
  Scene scene;
  scene.file = file;
  Loader(file, scene).load(root);
  checkSceneScale(scene);
  return scene;
}

Scene loadScene(const fs::path& file, const ImportOptions& opt) {
  uintmax_t bytes = 0;  // on disk, or as rank 0 sent it (core/file_source.h)
  const file_source::Kind kind = file_source::stat(file, &bytes);
  if (kind == file_source::Kind::Missing) throw InputError(file.string() + ": scene file not found");
  if (kind == file_source::Kind::NotRegular) throw InputError(file.string() + ": not a regular file");
  if (sceneFormatOf(file) != SceneFormat::Json) return importScene(file, opt);  // scene_import.cpp
  if (!opt.camera.empty())
    throw InputError("--camera: " + file.string() + " is a tegel JSON scene, which has one camera");
  // read whole and parsed into a DOM (about 10x the text): a 20 GB file ran out of memory
  // (std::bad_alloc, "internal error", exit 1). Large meshes belong in mesh files.
  constexpr uintmax_t kMaxSceneBytes = uintmax_t(1) << 30;
  if (bytes > kMaxSceneBytes)
    throw InputError(file.string() + ": the scene file is " + std::to_string(bytes) + " bytes, more than 1 GiB");
  std::string text;
  try {
    text = file_source::read(file);
  } catch (const InputError&) {
    throw InputError(file.string() + ": cannot open scene file");
  }
  return loadSceneFromString(text, file);
}

}  // namespace tegel

// Scene import (scene_import.h): assimp for glTF, OBJ and FBX (through mesh_reader.h's checked
// readAssimpScene), the own readers for PLY and NFF, then the mapping rules of
// docs/scene-format.md "Importing other formats".
#include "scene_import.h"

#include "file_source.h"

#include "files.h"
#include "framing.h"
#include "geometry.h"
#include "mesh_reader.h"

#include <assimp/Importer.hpp>
#include <assimp/ObjMaterial.h>
#include <assimp/material.h>
#include <assimp/scene.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <functional>
#include <cmath>
#include <map>
#include <set>

namespace tegel {
namespace {

namespace fs = std::filesystem;

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return s;
}

[[noreturn]] void fail(const std::string& what) { throw InputError(what); }

constexpr double kMaxColor = 1e6;  // as the JSON loader (scene_loader.cpp)
constexpr double kMaxShininess = 1e4;
// NFF files are tokenized whole (24 bytes a token): 128 MiB of text is about 600 MB of tokens;
// the largest SPD scene at its standard size is under 2 MB
constexpr uintmax_t kMaxNffBytes = uintmax_t(128) << 20;

Mat4 toMat4(const aiMatrix4x4& a) {
  Mat4 m(1.0);  // aiMatrix4x4 is row-major (a1..a4 is the first row); glm is column-major
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) m[c][r] = a[r][c];
  return m;
}

Mat4 globalTransform(const aiNode* n) {
  Mat4 m(1.0);
  for (size_t depth = 0; n && depth < (1u << 20); n = n->mParent, ++depth) m = toMat4(n->mTransformation) * m;
  return m;
}

double clampColour(double v) { return std::isfinite(v) ? std::clamp(v, 0.0, kMaxColor) : 0.0; }
Vec3 colour(const aiColor3D& c) { return {clampColour(c.r), clampColour(c.g), clampColour(c.b)}; }

// Unmappable things, counted per kind, one warning per kind at the end.
struct Unmapped {
  size_t textures = 0, texturedMaterials = 0, emissive = 0, skinned = 0, morphed = 0, animations = 0,
         spot = 0, otherLights = 0, extraLights = 0, orthographic = 0;
  void report(const std::string& file, std::vector<std::string>& w) const {
    auto add = [&](size_t n, const std::string& what) {
      if (n) w.push_back(file + ": " + std::to_string(n) + " " + what);
    };
    add(textures, "textures (in " + std::to_string(texturedMaterials) +
                      " materials) ignored: tegel has no textures, the materials' factors are used");
    add(emissive, "emissive materials rendered without their emission (tegel has no emissive term)");
    add(skinned, "skinned meshes rendered in their bind pose (skins are not supported)");
    add(morphed, "meshes with morph targets rendered without them");
    add(animations, "animations ignored");
    add(spot, "spot lights rendered as point lights (no cone)");
    add(otherLights, "ambient or area lights ignored");
    add(extraLights, "lights beyond tegel's 32 ignored");
    add(orthographic, "orthographic cameras rendered as perspective ones");
  }
};

// The material rules (docs/scene-format.md "Material mapping").
Material mapMaterial(const aiMaterial* am, SceneFormat fmt, Unmapped& un) {
  Material m;
  aiString name;
  if (am->Get(AI_MATKEY_NAME, name) == aiReturn_SUCCESS) m.name = name.C_Str();
  size_t tex = 0;
  for (int t = 1; t <= int(AI_TEXTURE_TYPE_MAX); ++t) tex += am->GetTextureCount(aiTextureType(t));
  if (tex) un.textures += tex, ++un.texturedMaterials;
  aiColor3D emissive(0, 0, 0);
  if (am->Get(AI_MATKEY_COLOR_EMISSIVE, emissive) == aiReturn_SUCCESS && (emissive.r > 0 || emissive.g > 0 || emissive.b > 0))
    ++un.emissive;
  float f = 0;
  if (fmt == SceneFormat::Gltf) {
    // metallic-roughness: diffuse = baseColor (1 - metallic) (1 - transmission), g = 1 - roughness, specular = g (grey),
    // shininess = 2 / roughness^4 - 2 (the Blinn-Phong exponent of GGX alpha = roughness^2),
    // reflect = metallic; KHR_materials_transmission -> transmit, KHR_materials_ior -> ior
    aiColor4D base(0.8f, 0.8f, 0.8f, 1.0f);
    if (am->Get(AI_MATKEY_BASE_COLOR, base) != aiReturn_SUCCESS) {
      aiColor3D d(0.8f, 0.8f, 0.8f);
      am->Get(AI_MATKEY_COLOR_DIFFUSE, d);
      base = aiColor4D(d.r, d.g, d.b, 1.0f);
    }
    const Vec3 baseColour = {clampColour(base.r), clampColour(base.g), clampColour(base.b)};
    double metallic = 1.0, roughness = 1.0;  // glTF's defaults
    if (am->Get(AI_MATKEY_METALLIC_FACTOR, f) == aiReturn_SUCCESS) metallic = f;
    if (am->Get(AI_MATKEY_ROUGHNESS_FACTOR, f) == aiReturn_SUCCESS) roughness = f;
    metallic = std::isfinite(metallic) ? std::clamp(metallic, 0.0, 1.0) : 0.0;
    roughness = std::isfinite(roughness) ? std::clamp(roughness, 0.0, 1.0) : 1.0;
    const double g = 1.0 - roughness;
    m.specular = Vec3(g);
    const double r4 = roughness * roughness * roughness * roughness;
    m.shininess = r4 > 0 ? std::clamp(2.0 / r4 - 2.0, 0.0, kMaxShininess) : kMaxShininess;
    m.reflect = metallic;
    if (am->Get(AI_MATKEY_TRANSMISSION_FACTOR, f) == aiReturn_SUCCESS && std::isfinite(f))
      m.transmit = std::clamp(double(f), 0.0, 1.0);
    if (am->Get(AI_MATKEY_REFRACTI, f) == aiReturn_SUCCESS && std::isfinite(f) && f > 0) m.ior = f;
    // a metal has no diffuse term, and transmission replaces it (glTF's BRDF mixes them so)
    m.diffuse = baseColour * (1.0 - metallic) * (1.0 - m.transmit);
    return m;
  }
  // OBJ/MTL and FBX: the classic Phong keys
  aiColor3D c(0.8f, 0.8f, 0.8f);
  if (am->Get(AI_MATKEY_COLOR_DIFFUSE, c) == aiReturn_SUCCESS) m.diffuse = colour(c);
  aiColor3D ks(0, 0, 0);
  if (am->Get(AI_MATKEY_COLOR_SPECULAR, ks) == aiReturn_SUCCESS) m.specular = colour(ks);
  if (am->Get(AI_MATKEY_SHININESS, f) == aiReturn_SUCCESS && std::isfinite(f))
    m.shininess = std::clamp(double(f), 0.0, kMaxShininess);
  aiColor3D ka(0, 0, 0);
  // Ka scales the scene's ambient (0.1): ambient = 0.1 * mean(Ka). Black Ka, which is also what
  // assimp reports for an MTL without Ka, keeps the scene's ambient.
  if (am->Get(AI_MATKEY_COLOR_AMBIENT, ka) == aiReturn_SUCCESS && (ka.r > 0 || ka.g > 0 || ka.b > 0)) {
    const Vec3 a = colour(ka);
    m.ambient = std::min(0.1 * (a.x + a.y + a.z) / 3.0, kMaxColor);
  }
  double opacity = 1.0;  // MTL d, or 1 - Tr
  if (am->Get(AI_MATKEY_OPACITY, f) == aiReturn_SUCCESS && std::isfinite(f)) opacity = std::clamp(double(f), 0.0, 1.0);
  if (opacity < 1.0) m.transmit = 1.0 - opacity;
  if (am->Get(AI_MATKEY_REFRACTI, f) == aiReturn_SUCCESS && std::isfinite(f) && f > 0) m.ior = f;
  int illum = -1;
  if (fmt == SceneFormat::Obj) am->Get(AI_MATKEY_OBJ_ILLUM, illum);
  const double ksMax = std::min(1.0, std::max({m.specular.x, m.specular.y, m.specular.z}));
  if (illum == 3) {  // mirror: reflect = the largest Ks component (1 when Ks is black)
    m.reflect = ksMax > 0 ? ksMax : 1.0;
  } else if (illum == 7) {  // glass: transmit = 1 - d (1 when d is 1), reflect as illum 3
    m.transmit = opacity < 1.0 ? 1.0 - opacity : 1.0;
    m.reflect = ksMax > 0 ? ksMax : 0.1;
  }
  return m;
}

// Names unique in the file ("" -> material<i>, a repeated name -> name#<i>).
void uniqueNames(std::vector<Material>& ms) {
  std::set<std::string> seen;
  for (size_t i = 0; i < ms.size(); ++i) {
    if (ms[i].name.empty()) ms[i].name = "material" + std::to_string(i);
    if (!seen.insert(ms[i].name).second) {
      ms[i].name += "#" + std::to_string(i);
      seen.insert(ms[i].name);
    }
  }
}

ImportedFile importAssimp(const fs::path& p, SceneFormat fmt, uint64_t maxTriangles) {
  ImportedFile out;
  out.format = fmt;
  Assimp::Importer importer;
  const aiScene* as = readAssimpScene(importer, p, out.opened);
  Unmapped un;
  for (unsigned i = 0; i < as->mNumMaterials; ++i)
    if (as->mMaterials && as->mMaterials[i]) out.materials.push_back(mapMaterial(as->mMaterials[i], fmt, un));
  if (out.materials.empty()) {
    Material m;
    m.name = "default";
    out.materials.push_back(m);
  }
  uniqueNames(out.materials);
  un.animations = as->mNumAnimations;

  // each mesh converted once, in object space; placements copy it under their transform
  std::vector<std::optional<Mesh>> converted(as->mNumMeshes);
  struct Item {
    const aiNode* node;
    aiMatrix4x4 xf;
  };
  uint64_t triangles = 0;
  std::vector<Item> stack{{as->mRootNode, as->mRootNode->mTransformation}};
  for (size_t visited = 0; !stack.empty(); ++visited) {
    if (visited > (1u << 20)) fail("more than 2^20 node placements");
    const Item it = stack.back();
    stack.pop_back();
    for (unsigned c = it.node->mNumChildren; c-- > 0;)
      stack.push_back({it.node->mChildren[c], it.xf * it.node->mChildren[c]->mTransformation});
    for (unsigned k = 0; k < it.node->mNumMeshes; ++k) {
      const unsigned mi = it.node->mMeshes[k];
      const aiMesh* am = as->mMeshes[mi];
      if (triangles + am->mNumFaces > maxTriangles) fail("more than " + std::to_string(maxTriangles) + " triangles");
      if (am->mNumVertices > uint64_t(std::numeric_limits<uint32_t>::max())) fail("more than 2^32 - 1 vertices");
      if (!converted[mi]) {
        Mesh sub;
        sub.positions.reserve(am->mNumVertices);
        for (unsigned v = 0; v < am->mNumVertices; ++v)
          sub.positions.push_back({am->mVertices[v].x, am->mVertices[v].y, am->mVertices[v].z});
        for (unsigned f = 0; f < am->mNumFaces; ++f) {
          const aiFace& face = am->mFaces[f];
          if (face.mNumIndices != 3) continue;
          bool ok = true;
          for (int q = 0; q < 3; ++q) ok = ok && face.mIndices[q] < am->mNumVertices;
          if (ok) sub.indices.push_back({face.mIndices[0], face.mIndices[1], face.mIndices[2]});
        }
        if (am->HasNormals()) {
          sub.normals.reserve(am->mNumVertices);
          for (unsigned v = 0; v < am->mNumVertices; ++v) {
            const Vec3 n(am->mNormals[v].x, am->mNormals[v].y, am->mNormals[v].z);
            const double len = glm::length(n);
            sub.normals.push_back(len > 0 && std::isfinite(len) ? n / len : Vec3(0));
          }
        } else {
          computeVertexNormals(sub);
        }
        sub.material = am->mMaterialIndex < out.materials.size() ? am->mMaterialIndex : 0;
        sub.name = am->mName.length ? am->mName.C_Str() : "mesh " + std::to_string(mi);
        if (am->mNumBones > 0) ++un.skinned;
        if (am->mNumAnimMeshes > 0) ++un.morphed;
        converted[mi] = std::move(sub);
        ++out.sourceMeshes;
      }
      Mesh placed = *converted[mi];
      triangles += placed.indices.size();
      const Mat4 xf = toMat4(it.xf);
      if (xf != Mat4(1.0)) transformMesh(placed, xf);
      const std::string nodeName = it.node->mName.length ? it.node->mName.C_Str() : "(unnamed node)";
      placed.name = placed.name + " at node " + nodeName;
      out.parts.push_back(std::move(placed));
    }
  }

  for (unsigned i = 0; i < as->mNumCameras; ++i) {
    const aiCamera* c = as->mCameras[i];
    if (!c) continue;
    const aiNode* n = as->mRootNode->FindNode(c->mName);
    const Mat4 m = n ? globalTransform(n) : Mat4(1.0);
    NamedCamera nc;
    nc.name = c->mName.C_Str();
    // glTF defines the camera: at its node's origin, looking down -z, +y up. assimp 5.2's glTF
    // reader also copies the node's translation into mPosition, which the node transform would
    // then apply twice, so for glTF the definition is used, not mPosition/mLookAt/mUp.
    const bool gltf = fmt == SceneFormat::Gltf;
    const aiVector3D pos = gltf ? aiVector3D(0, 0, 0) : c->mPosition;
    const aiVector3D look = gltf ? aiVector3D(0, 0, -1) : c->mLookAt;
    const aiVector3D upv = gltf ? aiVector3D(0, 1, 0) : c->mUp;
    const Vec3 eye = Vec3(m * glm::dvec4(pos.x, pos.y, pos.z, 1.0));
    Vec3 dir = Vec3(m * glm::dvec4(look.x, look.y, look.z, 0.0));
    Vec3 up = Vec3(m * glm::dvec4(upv.x, upv.y, upv.z, 0.0));
    if (!(glm::length(dir) > 0) || !std::isfinite(glm::length(dir))) dir = Vec3(0, 0, -1);
    dir = glm::normalize(dir);
    if (!(glm::length(up) > 0) || glm::length(glm::cross(dir, glm::normalize(up))) < 1e-9)
      up = std::abs(dir.y) < 0.99 ? Vec3(0, 1, 0) : Vec3(0, 0, 1);
    nc.camera.eye = eye;
    nc.camera.target = eye + dir;
    nc.camera.up = glm::normalize(up);
    nc.aspect = std::isfinite(c->mAspect) && c->mAspect > 0 ? c->mAspect : 0.0;
    // mHorizontalFOV: assimp 5.2's glTF reader stores yfov * aspect (yfov without an aspect);
    // FBX's is the full horizontal angle
    const double h = std::isfinite(c->mHorizontalFOV) && c->mHorizontalFOV > 0 ? c->mHorizontalFOV : 0.8;
    double fovY = h;
    if (nc.aspect > 0) fovY = gltf ? h / nc.aspect : 2.0 * std::atan(std::tan(0.5 * h) / nc.aspect);
    fovY = fovY * 180.0 / 3.14159265358979323846;
    if (c->mOrthographicWidth > 0) ++un.orthographic;
    nc.camera.fovY = std::clamp(fovY, 1.0, 179.0);
    out.cameras.push_back(nc);
  }

  for (unsigned i = 0; i < as->mNumLights; ++i) {
    const aiLight* l = as->mLights[i];
    if (!l) continue;
    if (l->mType != aiLightSource_POINT && l->mType != aiLightSource_SPOT && l->mType != aiLightSource_DIRECTIONAL) {
      ++un.otherLights;
      continue;
    }
    if (out.lights.size() >= 32) {
      ++un.extraLights;
      continue;
    }
    const aiNode* n = as->mRootNode->FindNode(l->mName);
    const Mat4 m = n ? globalTransform(n) : Mat4(1.0);
    Light t;
    t.color = colour(l->mColorDiffuse);
    if (l->mType == aiLightSource_DIRECTIONAL) {
      t.type = Light::Type::Directional;
      const Vec3 d = Vec3(m * glm::dvec4(l->mDirection.x, l->mDirection.y, l->mDirection.z, 0.0));
      const double len = glm::length(d);
      t.direction = len > 0 && std::isfinite(len) ? d / len : Vec3(0, -1, 0);
    } else {
      if (l->mType == aiLightSource_SPOT) ++un.spot;
      t.type = Light::Type::Point;
      t.position = Vec3(m * glm::dvec4(l->mPosition.x, l->mPosition.y, l->mPosition.z, 1.0));
    }
    out.lights.push_back(t);
  }
  un.report(p.string(), out.warnings);
  return out;
}

ImportedFile importPly(const fs::path& p, uint64_t maxTriangles) {
  MeshFile mf = readPlyFile(p, maxTriangles);  // the bounded PLY reader, whatever the extension
  ImportedFile out;
  out.format = SceneFormat::Ply;
  Material m;
  m.name = "default";
  out.materials.push_back(m);
  mf.mesh.material = 0;
  mf.mesh.name = "ply mesh";
  out.parts.push_back(std::move(mf.mesh));
  out.opened = mf.opened;
  out.droppedFaces = mf.droppedFaces;
  out.sourceMeshes = 1;
  return out;
}

// Refuses scenes too small for the float backends, as the JSON loader does.
void checkScale(const Scene& scene) {
  const auto [lo, hi] = scene.bounds();
  if (!(hi.x >= lo.x)) return;
  const Vec3 d = hi - lo;
  if (std::max({d.x, d.y, d.z}) < 1e-15)
    throw InputError(scene.file.string() + ": the scene's extent is below 1e-15; the float backends would underflow");
}

}  // namespace

const char* toString(SceneFormat f) {
  switch (f) {
    case SceneFormat::Json: return "json";
    case SceneFormat::Gltf: return "gltf";
    case SceneFormat::Obj: return "obj";
    case SceneFormat::Ply: return "ply";
    case SceneFormat::Fbx: return "fbx";
    case SceneFormat::Nff: return "nff";
  }
  return "?";
}

SceneFormat sceneFormatOf(const fs::path& file) {
  const std::string ext = lower(file.extension().string());
  if (ext == ".json") return SceneFormat::Json;
  if (ext == ".gltf" || ext == ".glb") return SceneFormat::Gltf;
  if (ext == ".obj") return SceneFormat::Obj;
  if (ext == ".ply") return SceneFormat::Ply;
  if (ext == ".fbx") return SceneFormat::Fbx;
  if (ext == ".nff") return SceneFormat::Nff;
  // another extension: the first bytes (a whole read, through the one read site; rare)
  if (file_source::stat(file) != file_source::Kind::File) return SceneFormat::Json;
  const std::string head = readTextFile(file).substr(0, 64);
  size_t i = 0;
  while (i < head.size() && std::isspace(static_cast<unsigned char>(head[i]))) ++i;
  if (head.compare(0, 4, "glTF") == 0) return SceneFormat::Gltf;
  if (head.compare(0, 4, "ply\n") == 0 || head.compare(0, 5, "ply\r\n") == 0) return SceneFormat::Ply;
  return SceneFormat::Json;
}

ImportedFile importFile(const fs::path& p, uint64_t maxTriangles) {
  const SceneFormat fmt = sceneFormatOf(p);
  try {
    switch (fmt) {
      case SceneFormat::Nff: {
        uintmax_t size = 0;  // on disk, or as rank 0 sent it (core/file_source.h)
        if (file_source::stat(p, &size) == file_source::Kind::File && size > kMaxNffBytes)
          fail("the file is " + std::to_string(size) + " bytes, more than NFF's 128 MiB limit");
        ImportedFile f = readNff(readTextFile(p), p.string(), maxTriangles);
        f.opened = {p.string()};
        return f;
      }
      case SceneFormat::Ply: return importPly(p, maxTriangles);
      case SceneFormat::Gltf:
      case SceneFormat::Obj:
      case SceneFormat::Fbx: return importAssimp(p, fmt, maxTriangles);
      case SceneFormat::Json: break;
    }
  } catch (const InputError& e) {
    const std::string what = e.what();
    // NFF messages already start with "<file>:<line>:"
    if (what.rfind(p.string() + ":", 0) == 0) throw;
    throw InputError(p.string() + ": " + what);
  } catch (const std::runtime_error& e) {  // assimp's DeadlyImportError, Assimp::AssertFailure
    throw InputError(p.string() + ": " + e.what());
  }
  throw InputError(p.string() + ": a tegel JSON scene, not a file to import");
}

Scene importScene(const fs::path& file, const ImportOptions& opt) {
  ImportedFile f = importFile(file, kMaxSceneTriangles);
  Scene scene;
  scene.file = file;
  ImportNotes& notes = scene.imported;
  notes.format = toString(f.format);
  for (const std::string& o : f.opened)
    if (o != file.string()) scene.inputs.push_back({o, "read with " + file.string()});
  {  // the materials some part or sphere uses (assimp adds a default one to every glTF), in order
    std::vector<uint32_t> remap(f.materials.size(), UINT32_MAX);
    for (const Mesh& m : f.parts)
      if (m.material < remap.size()) remap[m.material] = 0;
    for (const Sphere& sp : f.spheres)
      if (sp.material < remap.size()) remap[sp.material] = 0;
    for (size_t i = 0; i < f.materials.size(); ++i)
      if (remap[i] == 0) remap[i] = uint32_t(scene.materials.size()), scene.materials.push_back(f.materials[i]);
    for (Mesh& m : f.parts) m.material = m.material < remap.size() ? remap[m.material] : 0;
    for (Sphere& sp : f.spheres) sp.material = sp.material < remap.size() ? remap[sp.material] : 0;
  }
  if (scene.materials.empty()) {
    Material m;
    m.name = "default";
    scene.materials.push_back(m);
  }
  for (size_t k = 0; k < f.parts.size(); ++k) {
    Mesh m = std::move(f.parts[k]);
    const auto [degenerate, invalid] = dropBadTriangles(m);
    if (degenerate || invalid) {
      scene.warnings.push_back(file.string() + ": part " + std::to_string(k) + " (" + m.name + "): dropped " +
                               std::to_string(degenerate) + " degenerate and " + std::to_string(invalid) +
                               " invalid triangles");
      scene.degenerateDropped += degenerate;
      scene.invalidDropped += invalid;
    }
    if (m.indices.empty()) continue;
    m.closed = isClosedOutward(m);
    m.name = "part " + std::to_string(k) + " (" + m.name + ")";
    m.object = uint32_t(k);  // AOV object_id: 1 + the part's index in the file
    scene.meshes.push_back(std::move(m));
    notes.meshSource.push_back({fs::absolute(file).lexically_normal().string(), int(k)});
  }
  scene.spheres = std::move(f.spheres);
  for (size_t k = 0; k < scene.spheres.size(); ++k) scene.spheres[k].object = uint32_t(f.parts.size() + k);  // after the parts
  if (scene.meshes.empty() && scene.spheres.empty()) throw InputError(file.string() + ": the file contains no triangles");
  if (f.droppedFaces)
    scene.warnings.push_back(file.string() + ": dropped " + std::to_string(f.droppedFaces) +
                             " faces of fewer than 3 vertices");
  for (const std::string& w : f.warnings) scene.warnings.push_back(w);
  scene.lights = f.lights;
  if (f.background) scene.image.background = *f.background;
  if (f.resolution) scene.image.width = f.resolution->first, scene.image.height = f.resolution->second;
  notes.cameras = f.cameras.size();
  notes.sourceMeshes = f.sourceMeshes;

  if (!f.cameras.empty()) {
    size_t pick = 0;
    if (!opt.camera.empty()) {
      std::string names;
      for (size_t i = 0; i < f.cameras.size(); ++i)
        names += (i ? ", " : "") + std::to_string(i) + ": '" + f.cameras[i].name + "'";
      const bool numeric = std::all_of(opt.camera.begin(), opt.camera.end(), [](char c) { return c >= '0' && c <= '9'; });
      bool found = false;
      if (numeric && opt.camera.size() < 9) {
        pick = size_t(std::stoul(opt.camera));
        found = pick < f.cameras.size();
      } else {
        for (size_t i = 0; i < f.cameras.size() && !found; ++i)
          if (f.cameras[i].name == opt.camera) pick = i, found = true;
      }
      if (!found)
        throw InputError("--camera: " + opt.camera + ": " + file.string() + " has " + std::to_string(f.cameras.size()) +
                         " cameras (" + names + ")");
    }
    const NamedCamera& c = f.cameras[pick];
    scene.camera = c.camera;
    notes.cameraName = c.name;
    if (c.aspect > 0 && !f.resolution)
      scene.image.height = std::clamp(int(std::lround(scene.image.width / c.aspect)), 1, 16384);
  } else {
    if (!opt.camera.empty()) throw InputError("--camera: " + opt.camera + ": " + file.string() + " has no cameras");
    const Framing fr = frameScene(scene, double(scene.image.width) / scene.image.height);
    scene.camera = fr.camera;
    notes.cameraFramed = true;
    notes.interior = fr.interior;
    notes.enclosed = fr.enclosed;
    notes.cameraName = fr.interior ? "automatic (interior)" : "automatic";
  }
  if (scene.lights.empty()) {
    addDefaultLights(scene);
    notes.lightsAdded = true;
  }
  checkScale(scene);
  return scene;
}

std::string sceneToJson(const Scene& s) {
  using Json = nlohmann::ordered_json;
  auto v3 = [](const Vec3& v) { return Json::array({v.x, v.y, v.z}); };
  Json j;
  j["version"] = 1;
  j["description"] = "resolved from " + s.file.string() + " by tegel --print-scene";
  j["camera"] = {{"eye", v3(s.camera.eye)}, {"target", v3(s.camera.target)}, {"up", v3(s.camera.up)},
                 {"fov_y", s.camera.fovY}};
  j["image"] = {{"width", s.image.width}, {"height", s.image.height}, {"background", v3(s.image.background)}};
  Json r = {{"backend", s.render.backend}, {"shading", toString(s.render.shading)},
            {"specular", toString(s.render.specular)}, {"max_depth", s.render.maxDepth}, {"spp", s.render.spp}};
  if (s.render.cull == CullMode::Auto) r["cull_backfaces"] = "auto";
  else r["cull_backfaces"] = s.render.cull == CullMode::On;
  r["aa"] = s.render.aaFixed ? "fixed" : "stratified";
  j["render"] = r;
  j["ambient"] = s.ambient;
  Json lights = Json::array();
  for (const Light& l : s.lights) {
    Json o;
    if (l.type == Light::Type::Point) o = {{"type", "point"}, {"position", v3(l.position)}};
    else o = {{"type", "directional"}, {"direction", v3(l.direction)}};
    o["color"] = v3(l.color);
    o["shadows"] = l.shadows;
    lights.push_back(o);
  }
  j["lights"] = lights;
  Json mats = Json::object();
  for (const Material& m : s.materials) {
    Json o;
    if (m.checker) o["diffuse"] = {{"checker", {{"a", v3(m.checker->a)}, {"b", v3(m.checker->b)}, {"scale", m.checker->scale}}}};
    else o["diffuse"] = v3(m.diffuse);
    o["specular"] = v3(m.specular);
    o["shininess"] = m.shininess;
    o["reflect"] = m.reflect;
    o["transmit"] = m.transmit;
    o["ior"] = m.ior;
    if (m.ambient) o["ambient"] = *m.ambient;
    if (m.shading) o["shading"] = toString(*m.shading);
    mats[m.name] = o;
  }
  j["materials"] = mats;
  Json objects = Json::array();
  for (size_t i = 0; i < s.meshes.size(); ++i) {
    const Mesh& m = s.meshes[i];
    const std::string mat = s.materials[m.material].name;
    if (i < s.imported.meshSource.size()) {
      objects.push_back({{"type", "mesh"}, {"file", s.imported.meshSource[i].first},
                         {"part", s.imported.meshSource[i].second}, {"material", mat}});
      continue;
    }
    Json pos = Json::array(), nrm = Json::array(), ind = Json::array();
    for (const Vec3& p : m.positions) pos.push_back(v3(p));
    for (const Vec3& n : m.normals) nrm.push_back(v3(n));
    for (const auto& t : m.indices) ind.push_back(Json::array({t[0], t[1], t[2]}));
    Json o = {{"type", "triangles"}, {"positions", pos}, {"indices", ind}};
    if (m.normals.size() == m.positions.size()) o["normals"] = nrm;
    o["material"] = mat;
    objects.push_back(o);
  }
  for (const Sphere& sp : s.spheres)
    objects.push_back({{"type", "sphere"}, {"center", v3(sp.center)}, {"radius", sp.radius},
                       {"tessellation", sp.tessellation}, {"material", s.materials[sp.material].name}});
  j["objects"] = objects;
  if (s.animation.frames > 0) {
    Json keys = Json::array();
    for (const CameraKey& k : s.animation.keys) keys.push_back({{"frame", k.frame}, {"eye", v3(k.eye)}, {"target", v3(k.target)}});
    j["animation"] = {{"frames", s.animation.frames}, {"keys", keys}};
  }
  // objects indented, arrays of numbers on one line ([x, y, z], [i, j, k]): readable and editable
  std::string out;
  std::function<void(const Json&, int)> write = [&](const Json& v, int depth) {
    const std::string pad(size_t(2 * depth), ' '), inner(size_t(2 * depth + 2), ' ');
    if (v.is_object() && !v.empty()) {
      out += "{\n";
      size_t k = 0;
      for (auto it = v.begin(); it != v.end(); ++it, ++k) {
        out += inner + Json(it.key()).dump() + ": ";
        write(it.value(), depth + 1);
        out += k + 1 < v.size() ? ",\n" : "\n";
      }
      out += pad + "}";
    } else if (v.is_array() && !v.empty() && !std::all_of(v.begin(), v.end(), [](const Json& e) { return e.is_number(); })) {
      out += "[\n";
      for (size_t k = 0; k < v.size(); ++k) {
        out += inner;
        write(v[k], depth + 1);
        out += k + 1 < v.size() ? ",\n" : "\n";
      }
      out += pad + "]";
    } else if (v.is_array()) {
      out += "[";
      for (size_t k = 0; k < v.size(); ++k) out += (k ? ", " : "") + v[k].dump();
      out += "]";
    } else {
      out += v.dump();
    }
  };
  write(j, 0);
  return out + "\n";
}

}  // namespace tegel

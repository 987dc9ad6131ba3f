// Mesh files for untrusted input (mesh_reader.h). Mutated PLY files hung assimp's PLY reader
// (a damaged end_header: it read past the header for ever), crashed it (SIGSEGV on a negative
// index) and aborted it in TriangulateProcess (ai_assert numOut != mNumFaces); the reader
// here replaces it: one pass over the bytes, every count checked against the bytes left before
// anything is reserved, every index against the vertex count. OBJ and glTF stay with assimp
// (its OBJ reader gave nothing but clean errors on the same mutations, and glTF is a format of
// its own), imported raw and checked before the post-processing steps run, since those
// trust the raw faces.
#include "mesh_reader.h"

#include "file_source.h"
#include "geometry.h"
#include "scene_import.h"

#include <assimp/DefaultIOSystem.h>
#include <assimp/Importer.hpp>
#include <assimp/MemoryIOWrapper.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>

// Debian's assimp is built with ASSIMP_BUILD_DEBUG, so its ai_assert calls this function,
// which prints and aborts. A definition here interposes the library's (ELF symbol
// interposition: the executable's definition wins) and turns a failed internal assertion into
// an exception, which Importer::ReadFile reports as a failed import and ApplyPostProcessing
// lets through to readMeshFile: an exit 2 naming the file instead of SIGABRT.
namespace Assimp {
struct AssertFailure : std::runtime_error {
  using std::runtime_error::runtime_error;
};
void aiAssertViolation(const char* expression, const char* file, int line) {
  throw AssertFailure(std::string("assimp internal check failed: ") + (expression ? expression : "?") + " (" +
                      (file ? file : "?") + ":" + std::to_string(line) + ")");
}
}  // namespace Assimp

namespace tegel {
namespace {

namespace fs = std::filesystem;

[[noreturn]] void fail(const std::string& what) { throw InputError(what); }

// ---------------------------------------------------------------------------------------
// PLY

enum class Ty { I8, U8, I16, U16, I32, U32, F32, F64 };

bool parseType(std::string_view t, Ty& ty) {
  static const std::pair<const char*, Ty> names[] = {
      {"char", Ty::I8},    {"int8", Ty::I8},     {"uchar", Ty::U8},   {"uint8", Ty::U8},
      {"short", Ty::I16},  {"int16", Ty::I16},   {"ushort", Ty::U16}, {"uint16", Ty::U16},
      {"int", Ty::I32},    {"int32", Ty::I32},   {"uint", Ty::U32},   {"uint32", Ty::U32},
      {"float", Ty::F32},  {"float32", Ty::F32}, {"double", Ty::F64}, {"float64", Ty::F64}};
  for (const auto& [n, v] : names)
    if (t == n) {
      ty = v;
      return true;
    }
  return false;
}

size_t sizeOf(Ty t) {
  switch (t) {
    case Ty::I8: case Ty::U8: return 1;
    case Ty::I16: case Ty::U16: return 2;
    case Ty::I32: case Ty::U32: case Ty::F32: return 4;
    case Ty::F64: return 8;
  }
  return 4;
}
bool isInteger(Ty t) { return t != Ty::F32 && t != Ty::F64; }

struct Prop {
  std::string name;
  bool list = false;
  Ty countTy = Ty::U8, ty = Ty::F32;
};
struct Elem {
  std::string name;
  uint64_t count = 0;
  std::vector<Prop> props;
};

std::vector<std::string_view> words(std::string_view line) {
  std::vector<std::string_view> w;
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
    const size_t s = i;
    while (i < line.size() && line[i] != ' ' && line[i] != '\t') ++i;
    if (i > s) w.push_back(line.substr(s, i - s));
  }
  return w;
}

class PlyReader {
 public:
  PlyReader(std::string_view d, uint64_t maxTriangles) : d_(d), maxTriangles_(maxTriangles) {}

  MeshFile read() {
    header();
    for (const Elem& e : elems_) body(e);
    if (!haveVertex_) fail("no 'vertex' element");
    if (!haveFace_) fail("no 'face' element (a point cloud has no triangles)");
    const uint64_t n = out_.mesh.positions.size();
    for (size_t t = 0; t < out_.mesh.indices.size(); ++t)
      for (uint32_t v : out_.mesh.indices[t])
        if (v >= n)
          fail("triangle " + std::to_string(t) + " uses vertex " + std::to_string(v) + ", but there are only " +
               std::to_string(n) + " vertices");
    return std::move(out_);
  }

 private:
  std::string_view line() {  // the next header line without its "\n" or "\r\n"
    if (pos_ >= d_.size()) fail("the header ends before 'end_header'");
    const size_t e = d_.find('\n', pos_);
    if (e == std::string_view::npos) fail("the header ends before 'end_header'");
    std::string_view l = d_.substr(pos_, e - pos_);
    pos_ = e + 1;
    if (!l.empty() && l.back() == '\r') l.remove_suffix(1);
    return l;
  }

  void header() {
    if (line() != "ply") fail("not a PLY file (its first line is not 'ply')");
    bool haveFormat = false;
    for (int n = 2;; ++n) {
      const std::string_view l = line();
      const std::vector<std::string_view> w = words(l);
      const std::string at = "header line " + std::to_string(n) + ": ";
      if (w.empty()) fail(at + "empty line");
      if (w[0] == "end_header") break;
      if (w[0] == "comment" || w[0] == "obj_info") continue;
      if (w[0] == "format") {
        if (w.size() != 3) fail(at + "expected 'format <ascii|binary_little_endian|binary_big_endian> 1.0'");
        if (w[1] == "ascii") ascii_ = true;
        else if (w[1] == "binary_little_endian") big_ = false;
        else if (w[1] == "binary_big_endian") big_ = true;
        else fail(at + "unknown format '" + std::string(w[1]) + "'");
        haveFormat = true;
      } else if (w[0] == "element") {
        if (w.size() != 3) fail(at + "expected 'element <name> <count>'");
        Elem e;
        e.name = w[1];
        const auto r = std::from_chars(w[2].data(), w[2].data() + w[2].size(), e.count);
        if (r.ec != std::errc() || r.ptr != w[2].data() + w[2].size())
          fail(at + "element count '" + std::string(w[2]) + "' is not a non-negative integer");
        // real files have 2 to 5 elements of a few properties; the bound keeps the header
        // checks linear (a megabyte of "element" lines would be compared pairwise)
        if (elems_.size() >= 256) fail(at + "more than 256 elements");
        for (const Elem& o : elems_)
          if (o.name == e.name) fail(at + "a second '" + e.name + "' element");
        elems_.push_back(std::move(e));
      } else if (w[0] == "property") {
        if (elems_.empty()) fail(at + "a property before any element");
        if (elems_.back().props.size() >= 256) fail(at + "more than 256 properties in one element");
        Prop p;
        if (w.size() == 5 && w[1] == "list") {
          p.list = true;
          if (!parseType(w[2], p.countTy) || !isInteger(p.countTy))
            fail(at + "list count type '" + std::string(w[2]) + "' is not an integer type");
          if (!parseType(w[3], p.ty)) fail(at + "unknown type '" + std::string(w[3]) + "'");
          p.name = w[4];
        } else if (w.size() == 3) {
          if (!parseType(w[1], p.ty)) fail(at + "unknown type '" + std::string(w[1]) + "'");
          p.name = w[2];
        } else {
          fail(at + "expected 'property <type> <name>' or 'property list <type> <type> <name>'");
        }
        elems_.back().props.push_back(std::move(p));
      } else {
        fail(at + "unknown keyword '" + std::string(w[0]) + "'");
      }
    }
    if (!haveFormat) fail("the header has no 'format' line");
    // every element takes at least minBytes: the counts are bounded by the file's size
    // before anything is reserved (a 200-byte file declaring 2e9 vertices)
    const uint64_t size = d_.size() - pos_ + (ascii_ ? 1 : 0);  // ASCII: the last newline may be missing
    uint64_t need = 0;
    for (const Elem& e : elems_) {
      uint64_t minBytes = 0;
      for (const Prop& p : e.props) minBytes += ascii_ ? 2 : sizeOf(p.list ? p.countTy : p.ty);
      if (minBytes == 0) continue;  // an element of no properties takes no bytes
      if (e.count > size / minBytes)
        fail("its header declares " + std::to_string(e.count) + " '" + e.name + "' elements, more than its " +
             std::to_string(size) + " bytes of data can hold");
      need += e.count * minBytes;
      if (need > size) fail("its header declares more elements than its " + std::to_string(size) + " bytes of data can hold");
    }
  }

  // -- values ---------------------------------------------------------------------------
  [[noreturn]] void truncated() const {
    fail("the data ends early, in '" + cur_->name + "' element " + std::to_string(curIndex_) + " of " +
         std::to_string(cur_->count));
  }
  std::string_view token() {
    while (pos_ < d_.size() && (d_[pos_] == ' ' || d_[pos_] == '\t' || d_[pos_] == '\r' || d_[pos_] == '\n')) ++pos_;
    const size_t s = pos_;
    while (pos_ < d_.size() && !(d_[pos_] == ' ' || d_[pos_] == '\t' || d_[pos_] == '\r' || d_[pos_] == '\n')) ++pos_;
    if (pos_ == s) truncated();
    return d_.substr(s, pos_ - s);
  }
  [[noreturn]] void badValue(const std::string& what) const {
    fail("'" + cur_->name + "' element " + std::to_string(curIndex_) + ": " + what);
  }
  // one scalar, as a double (every PLY type is exact in a double); finite, integral for integers
  double value(Ty t, bool ranged = true) {
    double v = 0;
    if (ascii_) {
      const std::string_view tok = token();
      const char* end = tok.data() + tok.size();
      if (isInteger(t)) {
        int64_t i = 0;
        const auto r = std::from_chars(tok.data(), end, i);
        if (r.ec != std::errc() || r.ptr != end) badValue("'" + std::string(tok.substr(0, 40)) + "' is not an integer");
        v = double(i);
      } else {
        const auto r = std::from_chars(tok.data(), end, v);
        if (r.ec != std::errc() || r.ptr != end) badValue("'" + std::string(tok.substr(0, 40)) + "' is not a number");
      }
    } else {
      const size_t n = sizeOf(t);
      if (d_.size() - pos_ < n) truncated();
      unsigned char b[8] = {};
      for (size_t k = 0; k < n; ++k) b[k] = static_cast<unsigned char>(d_[pos_ + (big_ ? n - 1 - k : k)]);
      pos_ += n;
      uint64_t u = 0;
      for (size_t k = 0; k < n; ++k) u |= uint64_t(b[k]) << (8 * k);
      switch (t) {
        case Ty::I8: v = double(int8_t(uint8_t(u))); break;
        case Ty::U8: v = double(uint8_t(u)); break;
        case Ty::I16: v = double(int16_t(uint16_t(u))); break;
        case Ty::U16: v = double(uint16_t(u)); break;
        case Ty::I32: v = double(int32_t(uint32_t(u))); break;
        case Ty::U32: v = double(uint32_t(u)); break;
        case Ty::F32: {
          float f;
          const uint32_t u32 = uint32_t(u);
          std::memcpy(&f, &u32, 4);
          v = f;
          break;
        }
        case Ty::F64: std::memcpy(&v, &u, 8); break;
      }
    }
    if (!std::isfinite(v)) badValue("a value is not finite");
    if (ranged && ascii_ && isInteger(t)) {
      static const double lo[] = {-128, 0, -32768, 0, -2147483648.0, 0};
      static const double hi[] = {127, 255, 32767, 65535, 2147483647.0, 4294967295.0};
      const int k = int(t);
      if (v < lo[k] || v > hi[k]) badValue("value " + std::to_string(int64_t(v)) + " is out of its type's range");
    }
    return v;
  }
  // a list's item count, bounded by the bytes left (each item takes >= 2 bytes in ASCII)
  uint64_t listCount(const Prop& p) {
    const double c = value(p.countTy, false);  // the size check first: it says more than a range error
    if (c < 0) badValue("a list count is negative");
    const uint64_t n = uint64_t(c), left = d_.size() - pos_;
    if (n > left / (ascii_ ? 2 : sizeOf(p.ty)))
      fail("its '" + cur_->name + "' element " + std::to_string(curIndex_) + " has a list of " + std::to_string(n) +
           " items, more than the " + std::to_string(left) + " bytes left can hold");
    static const double hi[] = {127, 255, 32767, 65535, 2147483647.0, 4294967295.0};
    if (c > hi[int(p.countTy)]) badValue("list count " + std::to_string(n) + " is out of its type's range");
    return n;
  }

  // -- elements -------------------------------------------------------------------------
  void body(const Elem& e) {
    cur_ = &e;
    curIndex_ = 0;
    if (e.props.empty() || e.count == 0) return;  // takes no bytes; counts bounded in header()
    if (e.name == "vertex") return vertices(e);
    if (e.name == "face") return faces(e);
    for (; curIndex_ < e.count; ++curIndex_)
      for (const Prop& p : e.props) skip(p);
  }
  void skip(const Prop& p) {
    const uint64_t n = p.list ? listCount(p) : 1;
    if (!ascii_) {  // already bounded by the bytes left (listCount)
      pos_ += n * sizeOf(p.ty);
      return;
    }
    for (uint64_t k = 0; k < n; ++k) value(p.ty);
  }
  int find(const Elem& e, const char* name, bool list) const {
    for (size_t i = 0; i < e.props.size(); ++i)
      if (e.props[i].name == name && e.props[i].list == list) return int(i);
    return -1;
  }
  void vertices(const Elem& e) {
    haveVertex_ = true;
    const int ix = find(e, "x", false), iy = find(e, "y", false), iz = find(e, "z", false);
    if (ix < 0 || iy < 0 || iz < 0) fail("the 'vertex' element lacks one of the properties x, y, z");
    const int inx = find(e, "nx", false), iny = find(e, "ny", false), inz = find(e, "nz", false);
    const bool normals = inx >= 0 && iny >= 0 && inz >= 0;
    if (e.count > uint64_t(std::numeric_limits<uint32_t>::max())) fail("more than 2^32 - 1 vertices");
    Mesh& m = out_.mesh;
    m.positions.reserve(e.count);
    if (normals) m.normals.reserve(e.count);
    std::vector<double> row(e.props.size());
    for (; curIndex_ < e.count; ++curIndex_) {
      for (size_t i = 0; i < e.props.size(); ++i) {
        if (e.props[i].list) {
          skip(e.props[i]);
        } else {
          row[i] = value(e.props[i].ty);
        }
      }
      m.positions.push_back({row[ix], row[iy], row[iz]});
      if (normals) {
        const Vec3 n(row[inx], row[iny], row[inz]);
        const double len = glm::length(n);
        m.normals.push_back(len > 0 && std::isfinite(len) ? n / len : Vec3(0));
      }
    }
  }
  void faces(const Elem& e) {
    haveFace_ = true;
    int il = find(e, "vertex_indices", true);
    if (il < 0) il = find(e, "vertex_index", true);
    if (il < 0) fail("the 'face' element has no 'vertex_indices' list");
    if (!isInteger(e.props[il].ty)) fail("the face's vertex indices are not of an integer type");
    auto& tris = out_.mesh.indices;
    tris.reserve(std::min<uint64_t>(e.count, maxTriangles_));
    for (; curIndex_ < e.count; ++curIndex_) {
      for (size_t i = 0; i < e.props.size(); ++i) {
        if (int(i) != il) {
          skip(e.props[i]);
          continue;
        }
        const uint64_t n = listCount(e.props[i]);
        uint32_t first = 0, prev = 0;
        for (uint64_t k = 0; k < n; ++k) {
          const double v = value(e.props[i].ty);
          if (v < 0) badValue("a negative vertex index " + std::to_string(int64_t(v)));
          const uint32_t idx = uint32_t(v);
          if (k == 0) first = idx;
          if (k >= 2) {  // fan: (0, k-1, k), as assimp's TriangulateProcess does for convex faces
            if (tris.size() >= maxTriangles_) fail("more than " + std::to_string(maxTriangles_) + " triangles");
            tris.push_back({first, prev, idx});
          }
          prev = idx;
        }
        if (n < 3) ++out_.droppedFaces;
      }
    }
  }

  std::string_view d_;
  size_t pos_ = 0;
  uint64_t maxTriangles_;
  bool ascii_ = false, big_ = false, haveVertex_ = false, haveFace_ = false;
  std::vector<Elem> elems_;
  const Elem* cur_ = nullptr;
  uint64_t curIndex_ = 0;
  MeshFile out_;
};

// ---------------------------------------------------------------------------------------
// assimp (OBJ, glTF)

// assimp's file access, recording every file it opens: a mesh file names others (an OBJ's
// mtllib, a glTF's buffer URIs) that are inputs of the scene as much as the mesh is.
class RecordingIOSystem : public Assimp::DefaultIOSystem {
 public:
  explicit RecordingIOSystem(std::vector<std::string>& opened) : opened_(opened) {}
  Assimp::IOStream* Open(const char* file, const char* mode) override {
    Assimp::IOStream* s = DefaultIOSystem::Open(file, mode);
    if (s && std::find(opened_.begin(), opened_.end(), file) == opened_.end()) {
      opened_.push_back(file);
      file_source::note(file);  // rank 0 of a distributed render: sent to the other ranks
    }
    return s;
  }

 private:
  std::vector<std::string>& opened_;
};

// The same, on the ranks of a distributed render that replay the files rank 0 read
// (core/file_source.h): assimp opens them from memory, under the names rank 0 opened.
class ReplayingIOSystem : public Assimp::IOSystem {
 public:
  explicit ReplayingIOSystem(std::vector<std::string>& opened) : opened_(opened) {}
  bool Exists(const char* file) const override { return file_source::replayed(file) != nullptr; }
  char getOsSeparator() const override { return '/'; }
  Assimp::IOStream* Open(const char* file, const char* mode) override {
    if (mode && std::strchr(mode, 'w')) return nullptr;
    const std::string* bytes = file_source::replayed(file);
    if (!bytes) return nullptr;
    if (std::find(opened_.begin(), opened_.end(), file) == opened_.end()) opened_.push_back(file);
    return new Assimp::MemoryIOStream(reinterpret_cast<const uint8_t*>(bytes->data()), bytes->size());
  }
  void Close(Assimp::IOStream* s) override { delete s; }

 private:
  std::vector<std::string>& opened_;
};

// The raw import, before post-processing: TriangulateProcess and JoinIdenticalVertices index
// mVertices with every face index unchecked, and TriangulateProcess trusts mPrimitiveTypes
// (its ai_assert numOut != mNumFaces). Checks each face and recomputes the types.
void checkRaw(aiScene* s) {
  if (!s->mRootNode) fail("no node hierarchy");
  if (s->mNumMeshes > 0 && !s->mMeshes) fail("no mesh array");
  for (unsigned i = 0; i < s->mNumMeshes; ++i) {
    aiMesh* m = s->mMeshes[i];
    const std::string at = "mesh " + std::to_string(i) + ": ";
    if (!m) fail(at + "missing");
    if (m->mNumVertices > 0 && !m->mVertices) fail(at + "no vertex array");
    if (m->mNumFaces > 0 && !m->mFaces) fail(at + "no face array");
    unsigned types = 0;
    for (unsigned f = 0; f < m->mNumFaces; ++f) {
      const aiFace& face = m->mFaces[f];
      if (face.mNumIndices == 0 || !face.mIndices) fail(at + "face " + std::to_string(f) + " has no vertices");
      for (unsigned k = 0; k < face.mNumIndices; ++k)
        if (face.mIndices[k] >= m->mNumVertices)
          fail(at + "face " + std::to_string(f) + " uses vertex " + std::to_string(face.mIndices[k]) +
               ", but there are only " + std::to_string(m->mNumVertices) + " vertices");
      types |= face.mNumIndices == 1   ? aiPrimitiveType_POINT
               : face.mNumIndices == 2 ? aiPrimitiveType_LINE
               : face.mNumIndices == 3 ? aiPrimitiveType_TRIANGLE
                                       : aiPrimitiveType_POLYGON;
    }
    m->mPrimitiveTypes = types;
  }
  // a node's mesh references
  std::vector<const aiNode*> stack{s->mRootNode};
  for (size_t visited = 0; !stack.empty(); ++visited) {
    if (visited > (1u << 20)) fail("more than 2^20 nodes (or a cycle in the node hierarchy)");
    const aiNode* n = stack.back();
    stack.pop_back();
    if (n->mNumMeshes > 0 && !n->mMeshes) fail("a node without its mesh list");
    for (unsigned k = 0; k < n->mNumMeshes; ++k)
      if (n->mMeshes[k] >= s->mNumMeshes) fail("a node refers to mesh " + std::to_string(n->mMeshes[k]) + " of " +
                                               std::to_string(s->mNumMeshes));
    if (n->mNumChildren > 0 && !n->mChildren) fail("a node without its child list");
    for (unsigned c = 0; c < n->mNumChildren; ++c) {
      if (!n->mChildren[c]) fail("a missing child node");
      stack.push_back(n->mChildren[c]);
    }
  }
}

}  // namespace

const aiScene* readAssimpScene(Assimp::Importer& importer, const fs::path& p, std::vector<std::string>& opened) {
  // the importer owns and deletes it
  if (file_source::mode() == file_source::Mode::Replay) importer.SetIOHandler(new ReplayingIOSystem(opened));
  else importer.SetIOHandler(new RecordingIOSystem(opened));
  // Keep only triangles: points and lines are removed by SortByPType.
  importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE, aiPrimitiveType_POINT | aiPrimitiveType_LINE);
  const aiScene* as = importer.ReadFile(p.string(), 0);
  if (!as || (as->mFlags & AI_SCENE_FLAGS_INCOMPLETE)) fail(importer.GetErrorString());
  checkRaw(const_cast<aiScene*>(as));
  as = importer.ApplyPostProcessing(aiProcess_Triangulate | aiProcess_JoinIdenticalVertices | aiProcess_SortByPType);
  if (!as || !as->mRootNode) fail(std::string("post-processing failed: ") + importer.GetErrorString());
  if (!opened.empty() && opened.front() != p.string()) {
    auto it = std::find(opened.begin(), opened.end(), p.string());
    if (it != opened.end()) std::rotate(opened.begin(), it, it + 1);
  }
  return as;
}

MeshFile readPly(std::string_view data, uint64_t maxTriangles) {
  MeshFile out = PlyReader(data, maxTriangles).read();
  if (out.mesh.normals.empty()) computeVertexNormals(out.mesh);
  return out;
}

MeshFile readPlyFile(const fs::path& p, uint64_t maxTriangles) {
  uintmax_t size = 0;  // on disk, or as rank 0 sent it (core/file_source.h)
  if (file_source::stat(p, &size) != file_source::Kind::File) fail("cannot get its size");
  // a file of kMaxSceneTriangles triangles and their vertices, binary, is under 2 GiB
  if (size > (uintmax_t(4) << 30)) fail("the file is " + std::to_string(size) + " bytes, more than 4 GiB");
  std::string data;
  try {
    data = file_source::read(p);
  } catch (const InputError&) {
    fail("cannot read the file");
  }
  MeshFile out = readPly(data, maxTriangles);
  out.opened = {p.string()};
  return out;
}

MeshFile readMeshFile(const fs::path& p, uint64_t maxTriangles) {
  const std::string prefix = "cannot read mesh " + p.string() + ": ";
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  try {
    if (ext == ".ply") return readPlyFile(p, maxTriangles);
    if (ext == ".obj" || ext == ".gltf" || ext == ".glb" || ext == ".fbx" || ext == ".nff") {
      // every part of the file in one mesh, in the importer's order (scene_import.h), NFF spheres
      // tessellated at level 3
      ImportedFile f;
      try {
        f = importFile(p, maxTriangles);
      } catch (const InputError& e) {  // "<file>: what": the prefix below names the file
        const std::string w = e.what(), named = p.string() + ": ";
        fail(w.rfind(named, 0) == 0 ? w.substr(named.size()) : w);
      }
      MeshFile out;
      out.opened = f.opened;
      out.droppedFaces = f.droppedFaces;
      Mesh& m = out.mesh;
      auto append = [&](const Mesh& sub) {
        if (m.positions.size() + sub.positions.size() > uint64_t(std::numeric_limits<uint32_t>::max()))
          fail("more than 2^32 - 1 vertices");
        const uint32_t offset = uint32_t(m.positions.size());
        m.positions.insert(m.positions.end(), sub.positions.begin(), sub.positions.end());
        m.normals.insert(m.normals.end(), sub.normals.begin(), sub.normals.end());
        for (auto t : sub.indices) m.indices.push_back({t[0] + offset, t[1] + offset, t[2] + offset});
      };
      for (const Mesh& part : f.parts) append(part);
      for (const Sphere& s : f.spheres) append(tessellateSphere(s, 3));
      if (m.indices.size() > maxTriangles) fail("more than " + std::to_string(maxTriangles) + " triangles");
      return out;
    }
    fail("unsupported mesh format '" + p.extension().string() + "' (.obj .ply .gltf .glb .fbx .nff)");
  } catch (const InputError& e) {
    throw InputError(prefix + e.what());
  } catch (const std::runtime_error& e) {  // assimp's DeadlyImportError, Assimp::AssertFailure
    throw InputError(prefix + e.what());
  }
}

}  // namespace tegel

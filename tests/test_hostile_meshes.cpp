// Untrusted mesh files (issue 22, docs/reliability.md): every damaged file ends with exit 2 and
// a message naming it, never a hang or an abort. tests/data/hostile_meshes/ holds the mutated
// tetrahedra that hung (hang_*), crashed (segv_*) and aborted (abort_*) tegel 0.1 through
// assimp's PLY reader; the PLY reader of core/mesh_reader.cpp is tested here directly too.
#include "cli_process.h"
#include "core/mesh_reader.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>

namespace fs = std::filesystem;
using namespace tegel;
using tegel::testing::freshTempDir;
using tegel::testing::runTegelProcess;

namespace {

void write(const fs::path& p, const std::string& text) {
  std::ofstream(p, std::ios::binary) << text;
}

std::string sceneFor(const fs::path& mesh) {
  return std::string(R"({"version":1,"camera":{"eye":[2,2,3],"target":[0,0,0],"up":[0,1,0],"fov_y":40},)") +
         R"("image":{"width":16,"height":16},"lights":[{"type":"point","position":[3,3,3],"intensity":1}],)" +
         R"("materials":{"m":{"diffuse":[0.8,0.8,0.8]}},"objects":[{"type":"mesh","file":")" + mesh.string() +
         R"(","material":"m"}]})";
}

std::string plyError(const std::string& text) {
  try {
    readPly(text, 1000);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

const std::string kHeader =
    "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
    "element face 2\nproperty list uchar int vertex_indices\nend_header\n";
const std::string kVerts = "0 0 0\n1 0 0\n1 1 0\n0 1 0\n";

}  // namespace

// Each regression input, through the command line as a farm job runs it: exit 2, the file
// named, no image. `timeout` turns a hang into exit 137 (a failure here, not a stuck ctest).
TEST(HostileMeshes, EachRegressionInputExitsTwoNamingTheFile) {
  const fs::path dir = freshTempDir("hostile", "cli");
  int n = 0;
  for (const auto& e : fs::directory_iterator(fs::path(TEGEL_SOURCE_DIR) / "tests/data/hostile_meshes")) {
    ++n;
    const fs::path scene = dir / (e.path().stem().string() + ".json"), out = dir / "out.png";
    write(scene, sceneFor(e.path()));
    const std::string cmd = "render -q '" + scene.string() + "' -o '" + out.string() + "'";
    const auto r = runTegelProcess(cmd);
    EXPECT_EQ(r.exitCode, 2) << e.path() << "\n" << r.output;
    EXPECT_NE(r.output.find(e.path().string()), std::string::npos) << r.output;
    EXPECT_FALSE(fs::exists(out)) << e.path();
  }
  EXPECT_GE(n, 10);
  fs::remove_all(dir);
}

TEST(PlyReader, AsciiBinaryLittleAndBigEndianReadAlike) {
  const MeshFile a = readPly(kHeader + kVerts + "3 0 1 2\n3 0 2 3\n", 100);
  ASSERT_EQ(a.mesh.indices.size(), 2u);
  ASSERT_EQ(a.mesh.positions.size(), 4u);
  for (const bool big : {false, true}) {
    std::string h = kHeader;
    h.replace(h.find("ascii"), 5, big ? "binary_big_endian" : "binary_little_endian");
    std::string data;
    auto put = [&](const void* p, size_t n) {
      std::string b(static_cast<const char*>(p), n);
      if (big) std::reverse(b.begin(), b.end());
      data += b;
    };
    for (const auto& p : a.mesh.positions)
      for (int k = 0; k < 3; ++k) {
        const float f = float(p[k]);
        put(&f, 4);
      }
    for (const auto& t : a.mesh.indices) {
      data.push_back(char(3));
      for (uint32_t v : t) {
        const int32_t i = int32_t(v);
        put(&i, 4);
      }
    }
    const MeshFile b = readPly(h + data, 100);
    EXPECT_EQ(b.mesh.positions, a.mesh.positions) << big;
    EXPECT_EQ(b.mesh.indices, a.mesh.indices) << big;
  }
}

TEST(PlyReader, NormalsPolygonsAndOtherElements) {
  const std::string h =
      "ply\r\nformat ascii 1.0\r\ncomment made by hand\r\nelement vertex 4\r\nproperty double x\r\nproperty double y\r\n"
      "property double z\r\nproperty float nx\r\nproperty float ny\r\nproperty float nz\r\nproperty uchar red\r\n"
      "element face 2\r\nproperty list uchar uint vertex_index\r\nproperty int flags\r\n"
      "element edge 1\r\nproperty list int int ends\r\nend_header\r\n";
  const MeshFile m = readPly(h +
                                 "0 0 0 0 0 2 7\r\n1 0 0 0 0 2 7\r\n1 1 0 0 0 2 7\r\n0 1 0 0 0 0 7\r\n"
                                 "4 0 1 2 3 9\r\n2 0 1 9\r\n2 0 1\r\n",
                             100);
  ASSERT_EQ(m.mesh.indices.size(), 2u);  // the quad as a fan, the 2-vertex face dropped
  EXPECT_EQ(m.mesh.indices[0], (std::array<uint32_t, 3>{0, 1, 2}));
  EXPECT_EQ(m.mesh.indices[1], (std::array<uint32_t, 3>{0, 2, 3}));
  EXPECT_EQ(m.droppedFaces, 1u);
  ASSERT_EQ(m.mesh.normals.size(), 4u);
  EXPECT_EQ(m.mesh.normals[0], Vec3(0, 0, 1));  // normalised
  EXPECT_EQ(m.mesh.normals[3], Vec3(0));        // zero stays zero
}

// Each message names the problem; a broken reader that skipped a check would accept these
// files (or read past the buffer: the fuzz build's ASan run catches that).
TEST(PlyReader, DamagedFilesNamed) {
  const std::string good = kHeader + kVerts + "3 0 1 2\n3 0 2 3\n";
  std::string noEnd = good;
  noEnd.replace(noEnd.find("end_header"), 10, "end_headur");
  EXPECT_NE(plyError(noEnd).find("unknown keyword 'end_headur'"), std::string::npos) << plyError(noEnd);
  EXPECT_NE(plyError(good.substr(0, 60)).find("the header ends before 'end_header'"), std::string::npos);
  EXPECT_NE(plyError(kHeader + kVerts + "3 0 -1 2\n3 0 2 3\n").find("a negative vertex index -1"), std::string::npos);
  EXPECT_NE(plyError(kHeader + kVerts + "3 0 1 2\n3 0 2 4\n").find("triangle 1 uses vertex 4, but there are only 4"),
            std::string::npos);
  EXPECT_NE(plyError(kHeader + kVerts + "3 0 1 2\n3 0 2").find("'face' element 1"),
            std::string::npos);
  EXPECT_NE(plyError(kHeader + kVerts + "3 0 1 2\n3 0 2 99999999999\n").find("out of its type's range"), std::string::npos);
  EXPECT_NE(plyError(kHeader + "0 0 nan\n" + kVerts.substr(6) + "3 0 1 2\n3 0 2 3\n").find("not finite"),
            std::string::npos);
  EXPECT_NE(plyError(kHeader + kVerts + "3 0 1.5 2\n3 0 2 3\n").find("'1.5' is not an integer"), std::string::npos);
  std::string noZ = good;
  noZ.replace(noZ.find("property float z"), 16, "property float w");
  EXPECT_NE(plyError(noZ).find("lacks one of the properties x, y, z"), std::string::npos);
  std::string many = good;
  many.replace(many.find("face 2"), 6, "face 20000000000");
  EXPECT_NE(plyError(many).find("declares 20000000000 'face' elements"), std::string::npos) << plyError(many);
  EXPECT_EQ(plyError(good), "");
  // the triangle budget
  std::string big = kHeader;
  big.replace(big.find("face 2"), 6, "face 1");
  std::string fan = "200";
  for (int i = 0; i < 200; ++i) fan += " 0";
  EXPECT_NE([&] {
    try {
      readPly(big + kVerts + fan + "\n", 10);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  }().find("more than 10 triangles"),
            std::string::npos);
}

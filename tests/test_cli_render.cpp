// `tegel render` end to end: runs the built program (TEGEL_BINARY_DIR/tegel) as a user
// would, on scenes/quick.json. Exit codes (0 ok, 2 bad input or usage), the PNG it writes
// (read back at the right size), the --stats JSON (README "Statistics"), --help, and that a failed
// run leaves nothing behind.
// GCC 12's -Wrestrict misfires inside libstdc++ on short `"literal" + std::string` chains
// (GCC bugzilla 105329); the JSON scenes and command lines here are built that way.
#pragma GCC diagnostic ignored "-Wrestrict"

#include "core/image_io.h"

#include "cli_process.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace tegel {
namespace {

namespace fs = std::filesystem;

using tegel::testing::ProcessResult;
ProcessResult tegel(const std::string& args) { return tegel::testing::runTegelProcess(args); }
fs::path freshDir(const std::string& name) { return tegel::testing::freshTempDir("cli_render", name); }

bool isEmptyDir(const fs::path& d) { return fs::is_empty(d); }

const std::string kQuick = std::string("'") + TEGEL_SOURCE_DIR + "/scenes/quick.json'";

TEST(CliRender, RendersQuickSceneWithStats) {
  const fs::path dir = freshDir("ok");
  const fs::path png = dir / "quick.png", stats = dir / "quick_stats.json";
  const ProcessResult r = tegel("render " + kQuick + " -o '" + png.string() + "' --backend reference --threads 2 --tile 16 --stats '" +
                      stats.string() + "'");
  ASSERT_EQ(r.exitCode, 0) << r.output;

  // the image: the scene's size, not blank
  const Image img = readImage(png);
  EXPECT_EQ(img.width, 64);
  EXPECT_EQ(img.height, 36);
  float lo = 1e9f, hi = -1e9f;
  for (float v : img.rgb) lo = std::min(lo, v), hi = std::max(hi, v);
  EXPECT_GT(hi - lo, 0.1f);

  // the stats JSON (README "Statistics")
  std::ifstream f(stats);
  ASSERT_TRUE(f.good());
  const nlohmann::json j = nlohmann::json::parse(f);
  EXPECT_EQ(j.at("backend"), "reference");
  EXPECT_EQ(j.at("threads"), 2);
  EXPECT_EQ(j.at("tile"), 16);
  EXPECT_EQ(j.at("width"), 64);
  EXPECT_EQ(j.at("height"), 36);
  EXPECT_EQ(j.at("triangles"), 2);  // the floor quad; the sphere is analytic
  ASSERT_TRUE(j.at("effects").is_array());
  std::vector<std::string> names;
  for (const auto& e : j.at("effects")) {
    names.push_back(e.at("effect").get<std::string>());
    EXPECT_FALSE(e.at("reason").get<std::string>().empty());
  }
  EXPECT_NE(std::find(names.begin(), names.end(), "shadows"), names.end());
  EXPECT_NE(std::find(names.begin(), names.end(), "specular"), names.end());
  const auto& s = j.at("seconds");
  for (const char* k : {"load", "prepare", "render", "write", "total"}) {
    ASSERT_TRUE(s.contains(k)) << k;
    EXPECT_GE(s.at(k).get<double>(), 0.0) << k;
  }
  EXPECT_GE(s.at("total").get<double>(), s.at("render").get<double>());
  EXPECT_EQ(j.at("rays.primary"), 64 * 36);
  EXPECT_EQ(j.at("rays").at("primary"), 64 * 36);
  EXPECT_GT(j.at("rays.shadow").get<uint64_t>(), 0u);
  EXPECT_GT(j.at("samples_shaded").get<uint64_t>(), 0u);
  EXPECT_LE(j.at("samples_shaded").get<uint64_t>(), uint64_t(64 * 36));
  fs::remove_all(dir);
}

TEST(CliRender, CommandLineOverridesTheScene) {
  const fs::path dir = freshDir("override");
  const fs::path exr = dir / "q.exr", stats = dir / "q.json";
  const ProcessResult r = tegel("render " + kQuick + " -o '" + exr.string() + "' --backend reference --width 40 --height 20 --spp 4 --max-depth 0 --stats '" +
                      stats.string() + "' -q");
  ASSERT_EQ(r.exitCode, 0) << r.output;
  const Image img = readImage(exr);
  EXPECT_EQ(img.width, 40);
  EXPECT_EQ(img.height, 20);
  std::ifstream f(stats);
  const nlohmann::json j = nlohmann::json::parse(f);
  EXPECT_EQ(j.at("rays.primary"), 40 * 20 * 4);
  EXPECT_EQ(j.at("spp"), 4);
  EXPECT_EQ(j.at("max_depth"), 0);
  fs::remove_all(dir);
}

TEST(CliRender, HelpExitsZero) {
  ProcessResult r = tegel("--help");
  EXPECT_EQ(r.exitCode, 0) << r.output;
  EXPECT_NE(r.output.find("render"), std::string::npos);
  r = tegel("render --help");
  EXPECT_EQ(r.exitCode, 0) << r.output;
  EXPECT_NE(r.output.find("--backend"), std::string::npos);
  EXPECT_NE(r.output.find("--stats"), std::string::npos);
}

TEST(CliRender, UsageErrorsExitTwo) {
  const fs::path dir = freshDir("usage");
  const std::string out = "'" + (dir / "x.png").string() + "'";
  EXPECT_EQ(tegel("render " + kQuick + " -o " + out + " --no-such-flag").exitCode, 2);
  EXPECT_EQ(tegel("render " + kQuick + " -o " + out + " --backend nosuch").exitCode, 2);
  EXPECT_EQ(tegel("render " + kQuick + " -o " + out + " --threads -1").exitCode, 2);
  EXPECT_EQ(tegel("render " + kQuick).exitCode, 2);  // -o missing
  EXPECT_EQ(tegel("render '" + (dir / "missing.json").string() + "' -o " + out).exitCode, 2);
  EXPECT_EQ(tegel("render " + kQuick + " -o '" + (dir / "x.bogus").string() + "' --backend reference").exitCode, 2);
  EXPECT_TRUE(isEmptyDir(dir));
  fs::remove_all(dir);
}

TEST(CliRender, UnwritableOutputFolderExitsTwoAndLeavesNothing) {
  const fs::path dir = freshDir("unwritable");
  // a folder that does not exist, and a "folder" that is a regular file
  const fs::path missing = dir / "missing" / "out.png";
  std::ofstream(dir / "file") << "x";
  const fs::path underFile = dir / "file" / "out.png";
  for (const fs::path& out : {missing, underFile}) {
    const ProcessResult r = tegel("render " + kQuick + " -o '" + out.string() + "' --backend reference --stats '" +
                        (dir / "stats.json").string() + "'");
    EXPECT_EQ(r.exitCode, 2) << out << ": " << r.output;
    EXPECT_NE(r.output.find(out.parent_path().filename().string()), std::string::npos) << r.output;
  }
  // nothing but the file we made: no image, no stats, no temporary file
  std::vector<std::string> left;
  for (const auto& e : fs::directory_iterator(dir)) left.push_back(e.path().filename().string());
  EXPECT_EQ(left, std::vector<std::string>{"file"});
  fs::remove_all(dir);
}

}  // namespace
}  // namespace tegel

// The scenes in the documentation render. Every ```json block of docs/scene-format.md and
// docs/architecture.md must be a complete scene (fragments use ```jsonc): each one is
// written to a temporary folder (with `meshes/` linked to scenes/meshes, so the mesh paths
// of the bundled scenes work) and rendered by the built `tegel render` with every backend
// at a small size. A block that does not parse, does not load, fails to render or renders
// a blank image fails the test with the document, line and backend.
// GCC 12's -Wrestrict misfires inside libstdc++ on short `"literal" + std::string` chains
// (GCC bugzilla 105329); the command lines here are built that way.
#pragma GCC diagnostic ignored "-Wrestrict"

#include "core/image_io.h"

#include "cli_process.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace tegel {
namespace {

namespace fs = std::filesystem;

struct Block {
  int line = 0;  // line of the opening fence (1-based)
  std::string text;
};

// The ```json blocks of a Markdown file (info string exactly "json"; ```jsonc and others
// are not scenes). An unterminated block is returned as it is (it will not parse).
std::vector<Block> jsonBlocks(const fs::path& md) {
  std::ifstream f(md);
  std::vector<Block> out;
  std::string line;
  int n = 0;
  bool in = false;
  while (std::getline(f, line)) {
    ++n;
    while (!line.empty() && (line.back() == ' ' || line.back() == '\r')) line.pop_back();
    if (!in) {
      if (line == "```json") {
        in = true;
        out.push_back({n, {}});
      }
    } else if (line == "```") {
      in = false;
    } else {
      out.back().text += line + "\n";
    }
  }
  return out;
}

// Renders every scene block of `doc` with every backend; returns the number of scenes.
int renderDocScenes(const std::string& doc) {
  const fs::path md = fs::path(TEGEL_SOURCE_DIR) / doc;
  EXPECT_TRUE(fs::exists(md)) << md;
  const std::vector<Block> blocks = jsonBlocks(md);
  const std::string stem = fs::path(doc).stem().string();
  const fs::path dir = tegel::testing::freshTempDir("docs", stem);
  fs::create_directory_symlink(fs::path(TEGEL_SOURCE_DIR) / "scenes" / "meshes", dir / "meshes");
  int scenes = 0;
  for (const Block& b : blocks) {
    const std::string where = doc + ":" + std::to_string(b.line);
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(b.text);
    } catch (const nlohmann::json::exception& e) {
      ADD_FAILURE() << where << ": a ```json block must be a complete scene (use ```jsonc for fragments): "
                    << e.what();
      continue;
    }
    if (!j.is_object() || !j.contains("version")) {
      ADD_FAILURE() << where << ": a ```json block must be a complete scene with \"version\" (use ```jsonc for fragments)";
      continue;
    }
    ++scenes;
    const fs::path scene = dir / ("block" + std::to_string(b.line) + ".json");
    std::ofstream(scene) << b.text;
    for (const char* backend : {"raster", "ray", "reference"}) {
      SCOPED_TRACE(where + " --backend " + backend);
      const std::string prefix = "block" + std::to_string(b.line) + "_" + backend;
      const fs::path out = dir / (prefix + "_%04d.png");
      const tegel::testing::ProcessResult r = tegel::testing::runTegelProcess(
          "render '" + scene.string() + "' -o '" + out.string() + "' --backend " + backend +
          " --width 48 --height 27 --threads 2 -q");
      EXPECT_EQ(r.exitCode, 0) << r.output;
      if (r.exitCode != 0) continue;
      const fs::path first = dir / (prefix + "_0000.png");  // a still image is frame 0
      EXPECT_TRUE(fs::exists(first)) << r.output;
      if (!fs::exists(first)) continue;
      const Image img = readImage(first);
      EXPECT_EQ(img.width, 48);
      EXPECT_EQ(img.height, 27);
      // something besides the background is visible
      bool differs = false;
      for (size_t i = 3; i < img.rgb.size() && !differs; ++i) differs = img.rgb[i] != img.rgb[i % 3];
      EXPECT_TRUE(differs) << first << " is one flat colour";
    }
  }
  fs::remove_all(dir);
  return scenes;
}

TEST(Docs, SceneFormatExamplesRender) {
  // the first example, the complete one, and whatever else the page shows
  EXPECT_GE(renderDocScenes("docs/scene-format.md"), 2);
}

TEST(Docs, ArchitectureExamplesRender) { EXPECT_GE(renderDocScenes("docs/architecture.md"), 1); }

}  // namespace
}  // namespace tegel

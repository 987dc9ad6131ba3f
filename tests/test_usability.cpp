// What a new user tripped over (issue 23, part 5): every warning in the stats, the
// rasterizer's warning for an object it culls whole, non-planar quads, one list of output
// formats, compare's advice on EXR against PNG, --threads 0 and the scene conventions in the
// documentation.
#include "cli/backends.h"
#include "core/image_io.h"
#include "core/render.h"

#include "cli_process.h"
#include "cli_run.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <fstream>
#include <sstream>

namespace tegel {
namespace {

namespace fs = std::filesystem;

std::string readFile(const fs::path& p) {
  std::ifstream f(p);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

size_t count(const std::string& text, const std::string& what) {
  size_t n = 0;
  for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

// A sphere over a floor, lit with shadows: the rasterizer drops the shadows. objects[2] is a
// quad wound clockwise as the camera sees it (it faces away).
std::string scene(const std::string& cull, int frames) {
  std::string s = R"({ "version": 1,
  "camera": { "eye": [0, 1.5, 5], "target": [0, 0.5, 0] },
  "image": { "width": 48, "height": 32 },
  "render": { "cull_backfaces": )" + cull + R"( },
  "lights": [ { "type": "point", "position": [2, 4, 3] } ],
  "objects": [
    { "type": "sphere", "center": [0, 0.6, 0], "radius": 0.6 },
    { "type": "quad", "corners": [[-3, 0, -3], [-3, 0, 3], [3, 0, 3], [3, 0, -3]] },
    { "type": "quad", "corners": [[-1, 0.2, 1], [-1, 1.2, 1], [-0.2, 1.2, 1], [-0.2, 0.2, 1]] } ])";
  if (frames > 0)
    s += R"(, "animation": { "frames": )" + std::to_string(frames) +
         R"(, "keys": [ { "frame": 0, "eye": [0, 1.5, 5], "target": [0, 0.5, 0] },
                        { "frame": 2, "eye": [0.3, 1.5, 5], "target": [0, 0.5, 0] } ] })";
  return s + " }";
}

TEST(Warnings, DroppedEffectsAreInTheStatsWarnings) {
  const Scene sc = loadSceneFromString(scene("\"auto\"", 0), "s.json");
  RenderOptions opt = optionsFromScene(sc);
  opt.backend = "raster";
  Renderer r(sc, opt, createBackend("raster", {}));
  Framebuffer fb;
  RenderStats stats;
  r.renderFrame(sc.camera, fb, stats);
  const std::string w = stats.toJson()["warnings"].dump();
  EXPECT_NE(w.find("shadows not simulated: the z-buffer does local lighting only"), std::string::npos) << w;
}

TEST(Warnings, RasterWarnsOnceForAnObjectItCullsWhole) {
  const fs::path dir = testing::freshTempDir("usability", "cull");
  testing::writeFile(dir / "s.json", scene("true", 3));
  const std::string base = "render '" + (dir / "s.json").string() + "' -o '" + (dir / "f_%d.png").string() + "'";
  auto r = testing::runTegelProcess(base + " --backend raster --stats '" + (dir / "st.json").string() + "'");
  ASSERT_EQ(r.exitCode, 0) << r.output;
  const std::string what = "objects[2] (quad): every triangle faces away from the camera";
  EXPECT_EQ(count(r.output, what), 1u) << r.output;  // three frames, one warning
  const nlohmann::json st = nlohmann::json::parse(readFile(dir / "st.json"));
  EXPECT_EQ(count(st["warnings"].dump(), what), 1u) << st["warnings"].dump();
  EXPECT_EQ(count(r.output, "objects[1]"), 0u) << r.output;  // the floor faces the camera
  // the ray tracers see both sides: nothing to warn about
  r = testing::runTegelProcess(base + " --backend ray");
  ASSERT_EQ(r.exitCode, 0) << r.output;
  EXPECT_EQ(count(r.output, "faces away"), 0u) << r.output;
  // auto culls only closed meshes seen from outside: no object vanishes
  testing::writeFile(dir / "a.json", scene("\"auto\"", 0));
  r = testing::runTegelProcess("render '" + (dir / "a.json").string() + "' -o '" + (dir / "a.png").string() +
                               "' --backend raster");
  EXPECT_EQ(count(r.output, "faces away"), 0u) << r.output;
  fs::remove_all(dir);
}

TEST(Warnings, NonPlanarQuadNamesItsPlace) {
  auto quad = [](double y3) {
    return std::string(R"({ "version": 1, "camera": { "eye": [0, 2, 5], "target": [0, 0, 0] },
      "lights": [ { "type": "point", "position": [0, 5, 0] } ],
      "objects": [ { "type": "sphere", "center": [0, 1, 0], "radius": 0.5 },
                   { "type": "quad", "corners": [[-1, 0, -1], [-1, 0, 1], [1, 0, 1], [1, )") +
           std::to_string(y3) + R"(, -1]] } ] })";
  };
  EXPECT_TRUE(loadSceneFromString(quad(0.0), "flat.json").warnings.empty());
  const Scene bent = loadSceneFromString(quad(0.25), "bent.json");
  ASSERT_EQ(bent.warnings.size(), 1u);
  EXPECT_NE(bent.warnings[0].find("bent.json: objects[1].corners: the 4 corners are not in one plane (corner 3 is"),
            std::string::npos)
      << bent.warnings[0];
}

TEST(OutputFormats, OneListForHelpErrorAndReadme) {
  const std::string list = imageFormatList();
  EXPECT_NE(list.find(".bmp"), std::string::npos);
  for (const ImageFormat& f : imageFormats()) EXPECT_NE(list.find(f.ext), std::string::npos) << f.ext;
  try {
    checkOutputPath("out.gif");
    FAIL() << "accepted .gif";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(list), std::string::npos) << e.what();
  }
  const auto help = testing::runTegelProcess("render --help");
  EXPECT_NE(help.output.find(list), std::string::npos) << help.output;
  EXPECT_NE(readFile(fs::path(TEGEL_SOURCE_DIR) / "README.md").find(list), std::string::npos)
      << "README.md must list the formats as imageFormatList() does: " << list;
  // every listed format is written and read back
  const fs::path dir = testing::freshTempDir("usability", "formats");
  Image img;
  img.width = 4;
  img.height = 2;
  img.rgb.assign(24, 0.25f);
  for (const ImageFormat& f : imageFormats()) {
    const fs::path p = dir / (std::string("x") + f.ext);
    writeImage(p, img);
    const Image back = readImage(p);
    EXPECT_EQ(back.width, 4) << f.ext;
    EXPECT_NEAR(back.rgb[0], 0.25f, f.linear ? 1e-6 : 0.02) << f.ext;
  }
  fs::remove_all(dir);
}

TEST(Docs, CompareAdvisesExrOnBothSides) {
  const auto help = testing::runTegelProcess("compare --help");
  EXPECT_NE(help.output.find("Compare EXR with EXR"), std::string::npos) << help.output;
  EXPECT_NE(help.output.find("FLIP of about 0.01"), std::string::npos) << help.output;
  const std::string acc = readFile(fs::path(TEGEL_SOURCE_DIR) / "docs/accuracy.md");
  EXPECT_NE(acc.find("**Compare EXR with EXR.**"), std::string::npos);
}

TEST(Docs, ThreadsZeroAndTheConventions) {
  const auto help = testing::runTegelProcess("render --help");
  EXPECT_NE(help.output.find("0 = one per hardware thread"), std::string::npos) << help.output;
  const std::string readme = readFile(fs::path(TEGEL_SOURCE_DIR) / "README.md");
  EXPECT_NE(readme.find("`--threads 0`"), std::string::npos);
  const std::string fmt = readFile(fs::path(TEGEL_SOURCE_DIR) / "docs/scene-format.md");
  for (const char* s : {"## Conventions", "`\"version\": 1` is required", "full vertical angle of view, in degrees",
                        "Colours are linear RGB", "Point lights do not fall off with distance",
                        "counter-clockwise seen from the side they face", "non-planar quad"})
    EXPECT_NE(fmt.find(s), std::string::npos) << s;
  for (const char* s : {"`\"version\": 1` is required", "full vertical angle", "linear RGB", "do not fall off",
                        "counter-clockwise"})
    EXPECT_NE(readme.find(s), std::string::npos) << s;
}

// The conventions as the renderer applies them: fov_y the full vertical angle (a sphere that
// just fills the view vertically touches the top and bottom rows), no distance falloff.
TEST(Conventions, FovIsTheFullVerticalAngleAndLightsDoNotFallOff) {
  auto render = [](const std::string& json) {
    const Scene sc = loadSceneFromString(json, "c.json");
    RenderOptions opt = optionsFromScene(sc);
    opt.backend = "reference";
    Renderer r(sc, opt, createBackend("reference", {}));
    Framebuffer fb;
    RenderStats st;
    r.renderFrame(sc.camera, fb, st);
    return fb;
  };
  // a plane at distance 10 facing the camera, fov_y 90: the view spans 20 units vertically;
  // a sphere of radius 1 at height 9 shows in the top rows
  const std::string base = R"({ "version": 1, "camera": { "eye": [0, 0, 10], "target": [0, 0, 0], "fov_y": 90 },
    "image": { "width": 41, "height": 21, "background": [0, 0, 0] }, "ambient": 0,
    "lights": [ { "type": "directional", "direction": [0, 0, -1], "shadows": false } ],
    "objects": [ { "type": "sphere", "center": [0, 9, 0], "radius": 1 } ] })";
  const Framebuffer fb = render(base);
  // (a horizontal angle would show only |y| < 5.1 in this 41x21 image)
  EXPECT_GT(fb.pixel(20, 1)[0], 0.1f);   // y = 8.6, one pixel below the top row: the sphere
  EXPECT_EQ(fb.pixel(20, 5)[0], 0.0f);   // y = 4.8: nothing
  // a point light at distance 1 and at distance 100 straight above the centre pixel: the same colour
  auto lit = [&](double h) {
    const std::string s = R"({ "version": 1, "camera": { "eye": [0, 0, 5], "target": [0, 0, 0] },
      "image": { "width": 9, "height": 9 }, "ambient": 0,
      "lights": [ { "type": "point", "position": [0, 0, )" + std::to_string(h) + R"(], "shadows": false } ],
      "objects": [ { "type": "quad", "corners": [[-9, -9, 0], [9, -9, 0], [9, 9, 0], [-9, 9, 0]] } ] })";
    return render(s).pixel(4, 4)[0];
  };
  EXPECT_NEAR(lit(1.0), lit(100.0), 1e-3);
}

}  // namespace
}  // namespace tegel

// Batch rendering: output naming for several scenes and animation frames, `--frames A-B`
// (a sub-range equals the same frames of a full run, pixel for pixel), errors before any
// output is written, and a call's outputs appearing together or not at all.
#include "cli_run.h"

#include "cli/batch.h"
#include "core/files.h"
#include "core/image_io.h"

#include <nlohmann/json.hpp>

#include <csignal>

namespace tegel {
namespace {

namespace fs = std::filesystem;
using testing::freshDir;
using testing::listDir;
using testing::runTegel;
using testing::tinyScene;
using testing::writeFile;

TEST(BatchNames, FramePatterns) {
  EXPECT_EQ(countFramePatterns("out_%04d.png"), 1);
  EXPECT_EQ(countFramePatterns("out_%d.png"), 1);
  EXPECT_EQ(countFramePatterns("out.png"), 0);
  EXPECT_EQ(countFramePatterns("%d_%d.png"), 2);
  EXPECT_EQ(substituteFrame("out/orbit_%04d.png", 7), "out/orbit_0007.png");
  EXPECT_EQ(substituteFrame("f%d.exr", 12), "f12.exr");
  EXPECT_EQ(substituteFrame("still.png", 3), "still.png");
  EXPECT_EQ(insertBeforeExtension("a/b.c/out.png", "_x"), "a/b.c/out_x.png");
  EXPECT_EQ(insertBeforeExtension("noext", "_x"), "noext_x");
  EXPECT_EQ(substituteScene("{scene}/{scene}.png", "orbit"), "orbit/orbit.png");
}

// %099d (the widest pattern the rule takes) was printed into 64 bytes: cut to 63 zeros, so
// every frame got the same name and the render failed with "ambiguous outputs".
TEST(BatchNames, WidestFramePatternNotTruncated) {
  const std::string a = substituteFrame("f%099d.png", 1), b = substituteFrame("f%099d.png", 2);
  EXPECT_EQ(a, "f" + std::string(98, '0') + "1.png");
  EXPECT_NE(a, b);
}

TEST(BatchNames, OutputPatternRules) {
  // one still scene: unchanged
  EXPECT_EQ(outputPattern("out.png", "quick", false, false, true, "-o"), "out.png");
  // several scenes: _<stem> inserted, unless {scene} is there
  EXPECT_EQ(outputPattern("out.png", "quick", true, false, true, "-o"), "out_quick.png");
  EXPECT_EQ(outputPattern("r/{scene}.png", "quick", true, false, true, "-o"), "r/quick.png");
  // animated: _%04d inserted, unless a frame pattern is there
  EXPECT_EQ(outputPattern("out.png", "orbit", false, true, true, "-o"), "out_%04d.png");
  EXPECT_EQ(outputPattern("o_%03d.png", "orbit", false, true, true, "-o"), "o_%03d.png");
  EXPECT_EQ(outputPattern("out.png", "orbit", true, true, true, "-o"), "out_orbit_%04d.png");
  // per-scene outputs take no frame pattern
  EXPECT_EQ(outputPattern("s.json", "orbit", false, true, false, "--stats"), "s.json");
  EXPECT_THROW(outputPattern("s_%d.json", "orbit", false, true, false, "--stats"), InputError);
  EXPECT_THROW(outputPattern("o_%d_%d.png", "orbit", false, true, true, "-o"), InputError);
}

TEST(BatchNames, FrameRangeParsing) {
  EXPECT_EQ(parseFrameRange("3-5", "--frames").first, 3);
  EXPECT_EQ(parseFrameRange("3-5", "--frames").last, 5);
  EXPECT_EQ(parseFrameRange("4", "--frames").first, 4);
  EXPECT_EQ(parseFrameRange("4", "--frames").last, 4);
  for (const char* bad : {"5-3", "", "a-b", "3-", "-3", "3--5", "1.5-2", "3-5x"}) {
    try {
      parseFrameRange(bad, "--frames");
      ADD_FAILURE() << "accepted '" << bad << "'";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("--frames"), std::string::npos) << e.what();
    }
  }
}

// Every test runs through every backend.
class BatchRender : public ::testing::TestWithParam<std::string> {
 protected:
  void SetUp() override {
    backend_ = GetParam();
    dir_ = freshDir("batch");
  }
  void TearDown() override {
    if (!dir_.empty() && !HasFailure()) fs::remove_all(dir_);
  }
  std::vector<std::string> common() const { return {"--backend", backend_, "--threads", "2", "--tile", "16", "-q"}; }
  testing::CliResult render(std::vector<std::string> args) const {
    auto c = common();
    args.insert(args.end(), c.begin(), c.end());
    return runTegel(args);
  }
  std::string backend_;
  fs::path dir_;
};

TEST_P(BatchRender, FrameSubRangeEqualsFullSequence) {
  const fs::path scene = dir_ / "orbit.json";
  writeFile(scene, tinyScene(40, 24, 8));
  fs::create_directories(dir_ / "full");
  fs::create_directories(dir_ / "sub");
  auto r = render({"render", scene.string(), "-o", (dir_ / "full" / "o_%04d.png").string()});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  ASSERT_EQ(listDir(dir_ / "full").size(), 8u);
  r = render({"render", scene.string(), "-o", (dir_ / "sub" / "o_%04d.png").string(), "--frames", "3-5"});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_EQ(listDir(dir_ / "sub"), (std::vector<std::string>{"o_0003.png", "o_0004.png", "o_0005.png"}));
  for (int f = 3; f <= 5; ++f) {
    const std::string name = "o_000" + std::to_string(f) + ".png";
    const Image a = readImage(dir_ / "full" / name), b = readImage(dir_ / "sub" / name);
    ASSERT_EQ(a.width, 40);
    ASSERT_EQ(a.height, 24);
    EXPECT_EQ(a.rgb, b.rgb) << "frame " << f << " differs between the full run and --frames 3-5";
  }
  // the frames really differ (the camera moves), so a mislabelled frame would be caught
  EXPECT_NE(readImage(dir_ / "full" / "o_0003.png").rgb, readImage(dir_ / "full" / "o_0004.png").rgb);
}

TEST_P(BatchRender, AnimatedSceneWithoutPatternGetsFrameNumbers) {
  const fs::path scene = dir_ / "orbit.json";
  writeFile(scene, tinyScene(32, 18, 4));
  fs::create_directories(dir_ / "out");
  const fs::path stats = dir_ / "out" / "stats.json";
  auto r = render({"render", scene.string(), "-o", (dir_ / "out" / "anim.png").string(), "--frames", "1-2",
                   "--stats", stats.string()});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_EQ(listDir(dir_ / "out"), (std::vector<std::string>{"anim_0001.png", "anim_0002.png", "stats.json"}));
  const auto j = nlohmann::json::parse(testing::readAll(stats));
  ASSERT_TRUE(j.contains("frames"));
  ASSERT_EQ(j["frames"].size(), 2u);
  EXPECT_EQ(j["frames"][0]["frame"], 1);
  EXPECT_EQ(j["frames"][1]["frame"], 2);
  EXPECT_EQ(j["frame_range"], nlohmann::json::array({1, 2}));
  EXPECT_TRUE(j["seconds"].contains("render"));
}

TEST_P(BatchRender, BadFrameRangesExitTwoAndWriteNothing) {
  const fs::path scene = dir_ / "orbit.json";
  const fs::path still = dir_ / "still.json";
  writeFile(scene, tinyScene(32, 18, 6));
  writeFile(still, tinyScene(32, 18));
  fs::create_directories(dir_ / "out");
  const std::string out = (dir_ / "out" / "o_%04d.png").string();
  for (const char* bad : {"4-2", "0-6", "6", "x", "1-2-3"}) {
    const auto r = render({"render", scene.string(), "-o", out, "--frames", bad});
    EXPECT_EQ(r.exitCode, 2) << bad;
    EXPECT_NE(r.err.find("--frames"), std::string::npos) << r.err;
  }
  const auto r = render({"render", still.string(), "-o", out, "--frames", "0-0"});
  EXPECT_EQ(r.exitCode, 2);
  EXPECT_NE(r.err.find("no animation"), std::string::npos) << r.err;
  EXPECT_TRUE(listDir(dir_ / "out").empty());
}

TEST_P(BatchRender, SeveralScenesInOneCall) {
  writeFile(dir_ / "a.json", tinyScene(32, 18));
  writeFile(dir_ / "b.json", tinyScene(24, 16));
  fs::create_directories(dir_ / "out");
  auto r = render({"render", (dir_ / "a.json").string(), (dir_ / "b.json").string(), "-o",
                   (dir_ / "out" / "img.png").string()});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_EQ(listDir(dir_ / "out"), (std::vector<std::string>{"img_a.png", "img_b.png"}));
  EXPECT_EQ(readImage(dir_ / "out" / "img_b.png").width, 24);
  fs::create_directories(dir_ / "out2");
  r = render({"render", (dir_ / "a.json").string(), (dir_ / "b.json").string(), "-o",
              (dir_ / "out2" / "{scene}-render.png").string()});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_EQ(listDir(dir_ / "out2"), (std::vector<std::string>{"a-render.png", "b-render.png"}));
  // per-scene outputs follow the same rule
  fs::create_directories(dir_ / "out3");
  r = render({"render", (dir_ / "a.json").string(), (dir_ / "b.json").string(), "-o",
              (dir_ / "out3" / "{scene}.png").string(), "--stats", (dir_ / "out3" / "stats.json").string(), "--trace",
              (dir_ / "out3" / "{scene}-trace.json").string()});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_EQ(listDir(dir_ / "out3"), (std::vector<std::string>{"a-trace.json", "a.png", "b-trace.json", "b.png",
                                                               "stats_a.json", "stats_b.json"}));
  EXPECT_EQ(nlohmann::json::parse(testing::readAll(dir_ / "out3" / "stats_b.json"))["width"], 24);
}

// A write that failed part way (a full disk; here frame 2's name is a folder, which the
// check before rendering, made for the first frame's name only, does not see) left frames 0
// and 1 and their heatmaps behind, exit 2: a folder that looked like a finished shorter
// run. A call's outputs appear together or not at all, also across scenes.
TEST_P(BatchRender, WriteFailurePartWayLeavesNoFrames) {
  writeFile(dir_ / "orbit.json", tinyScene(32, 18, 4));
  writeFile(dir_ / "still.json", tinyScene(32, 18));
  fs::create_directories(dir_ / "out" / "orbit_0002.png");
  auto r = render({"render", (dir_ / "still.json").string(), (dir_ / "orbit.json").string(), "-o",
                   (dir_ / "out" / "{scene}_%04d.png").string(), "--heatmap", (dir_ / "out" / "heat.png").string(),
                   "--stats", (dir_ / "out" / "stats.json").string(), "--trace", (dir_ / "out" / "trace.json").string()});
  EXPECT_EQ(r.exitCode, 2) << r.err;
  EXPECT_NE(r.err.find("orbit.json frame 2: " + (dir_ / "out" / "orbit_0002.png").string() + ": is a folder"),
            std::string::npos)
      << r.err;
  // no frame, heatmap, stats or trace of either scene, and no temporary file
  EXPECT_EQ(listDir(dir_ / "out"), std::vector<std::string>{"orbit_0002.png"});
  // the same call into a folder that takes every file writes them all
  fs::remove(dir_ / "out" / "orbit_0002.png");
  r = render({"render", (dir_ / "still.json").string(), (dir_ / "orbit.json").string(), "-o",
              (dir_ / "out" / "{scene}_%04d.png").string(), "--stats", (dir_ / "out" / "stats.json").string()});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_EQ(listDir(dir_ / "out"),
            (std::vector<std::string>{"orbit_0000.png", "orbit_0001.png", "orbit_0002.png", "orbit_0003.png",
                                      "stats_orbit.json", "stats_still.json", "still_0000.png"}));
}

// StagedOutputs: nothing appears before commit(); without it every temporary goes.
TEST(StagedOutputs, CommitRenamesAllElseNothingIsLeft) {
  const fs::path dir = freshDir("staged");
  const fs::path a = dir / "a.json", b = dir / "b.png";
  {
    StagedOutputs staged({a, b});
    writeTextAtomic(a, "{}\n", &staged);
    Image img;
    img.width = img.height = 2;
    img.rgb.assign(12, 0.5f);
    writeImage(b, img, &staged);
    EXPECT_EQ(listDir(dir).size(), 2u);  // the two temporaries
    EXPECT_FALSE(fs::exists(a));
    EXPECT_FALSE(fs::exists(b));
  }
  EXPECT_TRUE(listDir(dir).empty());
  {
    StagedOutputs staged({a, b});
    writeTextAtomic(a, "{}\n", &staged);
    staged.commit();  // b was never written: only a is renamed
  }
  EXPECT_EQ(listDir(dir), std::vector<std::string>{"a.json"});
  EXPECT_EQ(testing::readAll(a), "{}\n");
  fs::remove_all(dir);
}

// Interrupted (Ctrl-C, a batch system's SIGTERM at its time limit), a long animation would
// leave every finished frame's temporary behind: the signal handler removes them.
TEST(StagedOutputs, SignalRemovesTheTemporaries) {
  // the default death-test style (fork): the child writes into this test's folder (with
  // "threadsafe" the re-executed child would name its own)
  const fs::path dir = freshDir("staged_signal");
  for (int sig : {SIGINT, SIGTERM, SIGHUP}) {
    EXPECT_EXIT(
        {
          StagedOutputs staged({dir / "a.json", dir / "b.json"});
          writeTextAtomic(dir / "a.json", "{}\n", &staged);
          writeTextAtomic(dir / "b.json", "{}\n", &staged);
          std::raise(sig);
        },
        ::testing::KilledBySignal(sig), "")
        << sig;
    EXPECT_TRUE(listDir(dir).empty()) << sig;
  }
  fs::remove_all(dir);
}

TEST_P(BatchRender, CollidingOutputsAreAnErrorBeforeRendering) {
  fs::create_directories(dir_ / "x");
  fs::create_directories(dir_ / "y");
  writeFile(dir_ / "x" / "s.json", tinyScene(32, 18));
  writeFile(dir_ / "y" / "s.json", tinyScene(32, 18));
  fs::create_directories(dir_ / "out");
  // same stem in two folders
  auto r = render({"render", (dir_ / "x" / "s.json").string(), (dir_ / "y" / "s.json").string(), "-o",
                   (dir_ / "out" / "img.png").string()});
  EXPECT_EQ(r.exitCode, 2);
  EXPECT_NE(r.err.find("ambiguous"), std::string::npos) << r.err;
  // the heatmap onto the image
  r = render({"render", (dir_ / "x" / "s.json").string(), "-o", (dir_ / "out" / "img.png").string(), "--heatmap",
              (dir_ / "out" / "img.png").string()});
  EXPECT_EQ(r.exitCode, 2);
  // a bad second scene stops the call before the first renders
  writeFile(dir_ / "bad.json", "{ \"version\": 1 }");
  r = render({"render", (dir_ / "x" / "s.json").string(), (dir_ / "bad.json").string(), "-o",
              (dir_ / "out" / "{scene}.png").string()});
  EXPECT_EQ(r.exitCode, 2);
  EXPECT_TRUE(listDir(dir_ / "out").empty());
}

INSTANTIATE_TEST_SUITE_P(Backends, BatchRender, ::testing::ValuesIn(testing::kBackends), testing::backendParamName);

}  // namespace
}  // namespace tegel

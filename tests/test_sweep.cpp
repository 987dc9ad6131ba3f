// Tests for `tegel sweep` and `tegel compare` (cli/sweep.h): run the real binary on a tiny
// inline mirror scene (64x36) with the reference backend and check the promised
// properties: truth vs itself is zero error, 64 spp beats 1 spp, max_depth 0 on a mirror
// scene is worse than max_depth 5, every CSV row has a time and every metric, and bad
// axes or values exit 2 with a message naming them.
#include "cli/sweep.h"

#include "core/image_io.h"
#include "core/image_metrics.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <sys/wait.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <set>
#include <sstream>

namespace tegel {
namespace {
namespace fs = std::filesystem;

// A mirror sphere over a checker floor: its reflection is all that max_depth changes.
const char* kMirrorScene = R"({
  "version": 1,
  "camera": { "eye": [0, 1.2, 4], "target": [0, 0.7, 0], "up": [0, 1, 0], "fov_y": 40 },
  "image": { "width": 64, "height": 36, "background": [0.3, 0.5, 0.8] },
  "render": { "backend": "ray", "shading": "phong", "specular": "blinn", "max_depth": 3, "spp": 1 },
  "ambient": 0.15,
  "lights": [ { "type": "point", "position": [2, 5, 4], "intensity": 1.0, "shadows": true } ],
  "materials": {
    "mirror": { "diffuse": [0.05, 0.05, 0.05], "specular": 0.8, "shininess": 200, "reflect": 0.9 },
    "floor":  { "diffuse": { "checker": { "a": [0.9, 0.85, 0.2], "b": [0.7, 0.1, 0.1], "scale": 0.5 } } }
  },
  "objects": [
    { "type": "sphere", "center": [-0.5, 0.7, 0], "radius": 0.7, "material": "mirror" },
    { "type": "sphere", "center": [0.9, 0.4, 0.6], "radius": 0.4, "material": "mirror" },
    { "type": "quad", "corners": [[-4, 0, -4], [-4, 0, 4], [4, 0, 4], [4, 0, -4]], "material": "floor" }
  ]
})";

struct RunResult {
  int exitCode;
  std::string err;
};

RunResult runTegel(const std::string& args, const fs::path& dir) {
  const fs::path errFile = dir / "stderr.txt";
  const std::string cmd = std::string(TEGEL_BINARY_DIR "/tegel ") + args + " > " + (dir / "stdout.txt").string() +
                          " 2> " + errFile.string();
  const int status = std::system(cmd.c_str());
  std::ifstream f(errFile);
  std::stringstream ss;
  ss << f.rdbuf();
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, ss.str()};
}

std::vector<std::map<std::string, std::string>> readCsv(const fs::path& p) {
  std::ifstream f(p);
  std::string line;
  std::vector<std::string> header;
  std::vector<std::map<std::string, std::string>> rows;
  auto split = [](const std::string& s) {
    std::vector<std::string> out;
    std::stringstream ss(s);
    std::string cell;
    while (std::getline(ss, cell, ',')) out.push_back(cell);
    if (!s.empty() && s.back() == ',') out.push_back("");
    return out;
  };
  if (std::getline(f, line)) header = split(line);
  while (std::getline(f, line)) {
    const auto cells = split(line);
    EXPECT_EQ(cells.size(), header.size()) << line;
    std::map<std::string, std::string> row;
    for (size_t i = 0; i < header.size() && i < cells.size(); ++i) row[header[i]] = cells[i];
    rows.push_back(row);
  }
  return rows;
}

// One sweep shared by the tests below (rendered once: truth at 256 spp, depth 16).
class MirrorSweep : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(fs::temp_directory_path() / ("tegel_test_sweep_" + std::to_string(::getpid())));
    fs::create_directories(*dir_);
    std::ofstream(*dir_ / "mirror.json") << kMirrorScene;
    const RunResult r = runTegel("sweep " + (*dir_ / "mirror.json").string() + " --out " + (*dir_ / "out").string() +
                                     " --backend reference --axis spp=1,64 --axis max_depth=0,5 --axis tile=8,32"
                                     " --reps 1 --no-plot --threads 2",
                                 *dir_);
    exit_ = r.exitCode;
    err_ = new std::string(r.err);
    rows_ = new std::vector<std::map<std::string, std::string>>(readCsv(*dir_ / "out/results.csv"));
  }
  static void TearDownTestSuite() {
    std::error_code ec;
    fs::remove_all(*dir_, ec);
    delete dir_; delete err_; delete rows_;
  }
  static const std::map<std::string, std::string>& row(const std::string& label) {
    for (const auto& r : *rows_)
      if (r.at("label") == label) return r;
    static const std::map<std::string, std::string> none;
    ADD_FAILURE() << "no CSV row " << label;
    return none;
  }
  static double flipOf(const std::string& label) {
    const auto& r = row(label);
    return r.count("flip_mean") ? std::stod(r.at("flip_mean")) : NAN;
  }
  static fs::path* dir_;
  static int exit_;
  static std::string* err_;
  static std::vector<std::map<std::string, std::string>>* rows_;
};
fs::path* MirrorSweep::dir_ = nullptr;
int MirrorSweep::exit_ = -1;
std::string* MirrorSweep::err_ = nullptr;
std::vector<std::map<std::string, std::string>>* MirrorSweep::rows_ = nullptr;

TEST_F(MirrorSweep, Succeeds) {
  EXPECT_EQ(exit_, 0) << *err_;
  for (const char* f : {"results.csv", "results.json", "results.md", "maps/spp-64.png"})
    EXPECT_TRUE(fs::exists(*dir_ / "out" / f)) << f;
}

TEST_F(MirrorSweep, TruthIsCachedWithItsSettingsInTheName) {
  bool found = false;
  for (const auto& e : fs::directory_iterator(*dir_ / "out")) {
    const std::string n = e.path().filename().string();
    if (n.rfind("truth_mirror_64x36_spp256_d16_w0_", 0) == 0 && e.path().extension() == ".exr") found = true;
  }
  EXPECT_TRUE(found);
  // a second run (into another folder holding a copy of the truth) reads the cached truth
  fs::create_directories(*dir_ / "out2");
  for (const auto& e : fs::directory_iterator(*dir_ / "out"))
    if (e.path().extension() == ".exr") fs::copy_file(e.path(), *dir_ / "out2" / e.path().filename());
  const RunResult r = runTegel("sweep " + (*dir_ / "mirror.json").string() + " --out " + (*dir_ / "out2").string() +
                                   " --backend reference --axis spp=1 --reps 1 --no-plot --no-maps",
                               *dir_);
  EXPECT_EQ(r.exitCode, 0) << r.err;
  EXPECT_NE(r.err.find("from the cache"), std::string::npos) << r.err;
}

TEST_F(MirrorSweep, GridIsTheCrossProduct) {
  fs::create_directories(*dir_ / "grid");
  for (const auto& e : fs::directory_iterator(*dir_ / "out"))
    if (e.path().extension() == ".exr") fs::copy_file(e.path(), *dir_ / "grid" / e.path().filename());
  const RunResult r = runTegel("sweep " + (*dir_ / "mirror.json").string() + " --out " + (*dir_ / "grid").string() +
                                   " --backend reference --grid --axis spp=1,4 --axis max_depth=0,2,5 --reps 1"
                                   " --no-plot --no-maps",
                               *dir_);
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const auto rows = readCsv(*dir_ / "grid/results.csv");
  ASSERT_EQ(rows.size(), 7u);  // base (max_depth 3 is not in the grid: a row of its own) + 2 x 3
  std::map<std::string, int> perSeries;
  for (const auto& row : rows) perSeries[row.at("series")]++;
  EXPECT_EQ(perSeries["spp=1"], 3);
  EXPECT_EQ(perSeries["spp=4"], 3);
  // each row carries the settings of its grid cell
  for (const auto& row : rows)
    if (row.at("series") == "spp=4" && row.at("label") == "max_depth=0") {
      EXPECT_EQ(row.at("spp"), "4");
      EXPECT_EQ(row.at("max_depth"), "0");
    }
}

TEST_F(MirrorSweep, TruthAgainstItselfIsZero) {
  fs::path truth;
  for (const auto& e : fs::directory_iterator(*dir_ / "out"))
    if (e.path().extension() == ".exr") truth = e.path();
  ASSERT_FALSE(truth.empty());
  const Image t = readImage(truth);
  const ImageMetrics m = compareImages(t, t);
  EXPECT_EQ(m.flipMean, 0.0);
  EXPECT_TRUE(std::isinf(m.simple.psnr));
  EXPECT_EQ(m.simple.mre, 0.0);
  EXPECT_EQ(m.simple.maxError, 0.0);
  EXPECT_EQ(m.simple.diff2, 0.0);
  // and through the command line
  const RunResult r = runTegel("compare " + truth.string() + " " + truth.string() + " --json", *dir_);
  ASSERT_EQ(r.exitCode, 0) << r.err;
  std::ifstream f(*dir_ / "stdout.txt");
  const nlohmann::json j = nlohmann::json::parse(f);
  EXPECT_EQ(j["flip"]["mean"].get<double>(), 0.0);
  EXPECT_TRUE(j["psnr_db"].is_null());  // +inf
  EXPECT_EQ(j["diff2_fraction"].get<double>(), 0.0);
}

TEST_F(MirrorSweep, MoreSamplesLessError) {
  const double e1 = flipOf("spp=1"), e64 = flipOf("spp=64");
  EXPECT_LT(e64, e1);
  EXPECT_LT(e64, 0.5 * e1);
  EXPECT_GT(std::stod(row("spp=1").at("psnr_db")), 0.0);
  EXPECT_GT(std::stod(row("spp=64").at("psnr_db")), std::stod(row("spp=1").at("psnr_db")));
}

TEST_F(MirrorSweep, RayCastingMissesTheReflections) {
  const double e0 = flipOf("max_depth=0"), e5 = flipOf("max_depth=5");
  EXPECT_GT(e0, e5);
  EXPECT_GT(e0, 2.0 * e5);
}

TEST_F(MirrorSweep, TileSizeIsAPureTimeAxis) {
  // images are bit-identical for any tile size, so the error is too
  EXPECT_EQ(row("tile=8").at("flip_mean"), row("tile=32").at("flip_mean"));
  EXPECT_EQ(row("tile=8").at("psnr_db"), row("tile=32").at("psnr_db"));
}

TEST_F(MirrorSweep, EveryRowHasATimeAndEveryMetric) {
  ASSERT_EQ(rows_->size(), 6u);  // 2 + 2 + 2 (the base settings are spp=1 and tile=32)
  for (const auto& r : *rows_) {
    for (const char* k : {"prepare_s", "render_s", "total_s", "flip_mean", "psnr_db", "mre", "max_error", "diff2"}) {
      ASSERT_TRUE(r.count(k)) << k;
      ASSERT_FALSE(r.at(k).empty()) << r.at("label") << " " << k;
      const double v = std::stod(r.at(k));  // "inf" parses as infinity (PSNR of equal images)
      EXPECT_FALSE(std::isnan(v)) << r.at("label") << " " << k;
      EXPECT_GE(v, 0.0) << r.at("label") << " " << k;
    }
    EXPECT_GT(std::stod(r.at("render_s")), 0.0) << r.at("label");
    EXPECT_FALSE(r.at("map").empty());
  }
  // at least one point is on the Pareto front
  int front = 0;
  for (const auto& r : *rows_) front += r.at("pareto") == "1";
  EXPECT_GE(front, 1);
}

TEST_F(MirrorSweep, JsonAndMarkdownListThePoints) {
  std::ifstream f(*dir_ / "out/results.json");
  const nlohmann::json j = nlohmann::json::parse(f);
  EXPECT_EQ(j["points"].size(), 6u);
  EXPECT_EQ(j["width"], 64);
  EXPECT_NE(j["truth"]["settings"].get<std::string>().find("256 spp"), std::string::npos);
  std::ifstream m(*dir_ / "out/results.md");
  std::stringstream ss;
  ss << m.rdbuf();
  EXPECT_NE(ss.str().find("| spp | spp=64 |"), std::string::npos);
}

// The base settings (spp 1, max_depth 3, tile 32) are those of the spp=1 and tile=32 points:
// no separate "base" row repeats their render, the points are marked instead.
TEST_F(MirrorSweep, BaseSettingsAreNotARowOfTheirOwnWhenAPointHasThem) {
  for (const auto& r : *rows_) EXPECT_NE(r.at("series"), "base");
  std::ifstream f(*dir_ / "out/results.json");
  const nlohmann::json j = nlohmann::json::parse(f);
  std::set<std::string> based;
  for (const auto& p : j["points"])
    if (p["base"].get<bool>()) based.insert(p["label"].get<std::string>());
  EXPECT_EQ(based, (std::set<std::string>{"spp=1", "tile=32"}));
  std::ifstream m(*dir_ / "out/results.md");
  std::stringstream ss;
  ss << m.rdbuf();
  EXPECT_NE(ss.str().find("| spp | spp=1 (= base settings) |"), std::string::npos) << ss.str();
  EXPECT_EQ(ss.str().find("| base | base settings |"), std::string::npos) << ss.str();
}

// (no fixture: nothing is rendered, so it does not need the shared sweep)
TEST(SweepCli, BadAxesExitTwoWithAMessage) {
  const fs::path dir = fs::temp_directory_path() / ("tegel_test_sweep_bad_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  std::ofstream(dir / "mirror.json") << kMirrorScene;
  const std::string base = "sweep " + (dir / "mirror.json").string() + " --out " + (dir / "bad").string() +
                           " --reps 1 --no-plot ";
  struct Case {
    const char* axis;
    const char* message;
  };
  for (const Case& c : {Case{"--axis colour=1,2", "unknown axis 'colour'"},
                        Case{"--axis shading=shiny", "shiny"},
                        Case{"--axis spp=abc", "'abc' is not an integer"},
                        Case{"--axis spp=0", "spp"},
                        Case{"--axis backend=gpu", "gpu"},
                        Case{"--axis tessellation=12", "tessellation"},
                        Case{"--axis min_weight=x", "not a number"},
                        Case{"--axis spp=", "no values"},
                        Case{"--grid", "--grid"}}) {
    const RunResult r = runTegel(base + c.axis, dir);
    EXPECT_EQ(r.exitCode, 2) << c.axis << ": " << r.err;
    EXPECT_NE(r.err.find(c.message), std::string::npos) << c.axis << ": " << r.err;
  }
  // nothing was rendered for a bad sweep
  EXPECT_FALSE(fs::exists(dir / "bad/results.csv"));
  std::error_code ec;
  fs::remove_all(dir, ec);
}

// A file named maps (or images) in the sweep folder, or a folder named results.csv, used to
// fail only after the ground truth and every point had rendered; now before anything renders
// (no truth file is written). A scene named results.json in the output folder was
// overwritten by the results. A corrupt cached truth says how to recover.
TEST(SweepCli, UnwritableOutputsExitTwoBeforeRendering) {
  const fs::path dir = fs::temp_directory_path() / ("tegel_test_sweep_outputs_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  std::ofstream(dir / "mirror.json") << kMirrorScene;
  const std::string base = "sweep " + (dir / "mirror.json").string() + " --reps 1 --no-plot --truth-spp 1 --axis spp=1 ";
  auto truthFiles = [](const fs::path& d) {
    int n = 0;
    for (const auto& e : fs::directory_iterator(d)) n += e.path().filename().string().rfind("truth_", 0) == 0;
    return n;
  };
  struct Case {
    std::string folder, flags, message;
    bool file;  // a file (else a folder) in the way
    std::string blocker;
  };
  for (const Case& c : {Case{"a", "", "cannot create the folder", true, "maps"},
                        Case{"b", "--images --no-maps", "cannot create the folder", true, "images"},
                        Case{"c", "--no-maps", "results.csv: is a folder", false, "results.csv"}}) {
    const fs::path out = dir / c.folder;
    fs::create_directories(out);
    if (c.file) std::ofstream(out / c.blocker) << "x";
    else fs::create_directories(out / c.blocker);
    const RunResult r = runTegel(base + "--out " + out.string() + " " + c.flags, dir);
    EXPECT_EQ(r.exitCode, 2) << c.blocker << ": " << r.err;
    EXPECT_NE(r.err.find(c.message), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(c.blocker), std::string::npos) << r.err;
    EXPECT_EQ(truthFiles(out), 0) << c.blocker;
  }
  // a scene named like an output in the output folder (it used to be overwritten)
  std::ofstream(dir / "results.json") << kMirrorScene;
  const RunResult over = runTegel("sweep " + (dir / "results.json").string() + " --reps 1 --no-plot --truth-spp 1 --axis spp=1 --out " +
                                      dir.string() + " --no-maps",
                                  dir);
  EXPECT_EQ(over.exitCode, 2) << over.err;
  EXPECT_NE(over.err.find("is the input scene file"), std::string::npos) << over.err;
  std::ifstream kept(dir / "results.json");
  EXPECT_EQ(std::string(std::istreambuf_iterator<char>(kept), {}), kMirrorScene);
  EXPECT_EQ(truthFiles(dir), 0);
  // a corrupt cached truth
  const fs::path out = dir / "d";
  ASSERT_EQ(runTegel(base + "--out " + out.string() + " --no-maps", dir).exitCode, 0);
  for (const auto& e : fs::directory_iterator(out))
    if (e.path().extension() == ".exr") std::ofstream(e.path()) << "not an exr";
  const RunResult r = runTegel(base + "--out " + out.string() + " --no-maps", dir);
  EXPECT_EQ(r.exitCode, 2) << r.err;
  EXPECT_NE(r.err.find("the cached ground truth: delete it to render it again"), std::string::npos) << r.err;
  std::error_code ec;
  fs::remove_all(dir, ec);
}

// --grid over three axes of 100 values (10^6 points) used to build every point's options and
// start rendering them; the count is checked first.
TEST(SweepCli, TooManyPointsExitTwo) {
  const fs::path dir = fs::temp_directory_path() / ("tegel_test_sweep_many_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  std::ofstream(dir / "mirror.json") << kMirrorScene;
  std::string values;
  for (int i = 1; i <= 100; ++i) values += (i > 1 ? "," : "") + std::to_string(i);
  const std::string base = "sweep " + (dir / "mirror.json").string() + " --out " + (dir / "out").string() + " --no-plot ";
  RunResult r = runTegel(base + "--grid --axis spp=" + values + " --axis tile=" + values + " --axis sah_bins=" + values, dir);
  EXPECT_EQ(r.exitCode, 2) << r.err;
  EXPECT_NE(r.err.find("--grid: more than 10000 points"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "out"));
  std::error_code ec;
  fs::remove_all(dir, ec);
}

TEST(Compare, MissingFileAndSizeMismatchExitTwo) {
  const fs::path dir = fs::temp_directory_path() / ("tegel_test_compare_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  Image a, b;
  a.width = 8; a.height = 4; a.rgb.assign(8 * 4 * 3, 0.5f);
  b.width = 4; b.height = 8; b.rgb.assign(4 * 8 * 3, 0.5f);
  writeImage(dir / "a.png", a);
  writeImage(dir / "b.png", b);
  RunResult r = runTegel("compare " + (dir / "a.png").string() + " " + (dir / "b.png").string(), dir);
  EXPECT_EQ(r.exitCode, 2);
  EXPECT_NE(r.err.find("sizes differ"), std::string::npos) << r.err;
  r = runTegel("compare " + (dir / "a.png").string() + " " + (dir / "missing.png").string(), dir);
  EXPECT_EQ(r.exitCode, 2);
  EXPECT_NE(r.err.find("missing.png"), std::string::npos) << r.err;
  r = runTegel("compare " + (dir / "a.png").string() + " " + (dir / "a.png").string() + " --metric snr", dir);
  EXPECT_EQ(r.exitCode, 2);
  r = runTegel("compare " + (dir / "a.png").string() + " " + (dir / "a.png").string() + " --map " +
                   (dir / "map.png").string(),
               dir);
  EXPECT_EQ(r.exitCode, 0) << r.err;
  EXPECT_TRUE(fs::exists(dir / "map.png"));
  std::error_code ec;
  fs::remove_all(dir, ec);
}

TEST(Sweep, ParetoFront) {
  // (time, error): b dominates c; a and b trade off; d equals b (neither dominates)
  const std::vector<std::pair<double, double>> te = {{1, 0.5}, {2, 0.1}, {3, 0.2}, {2, 0.1}, {10, 0.05}};
  const std::vector<bool> f = paretoFront(te);
  EXPECT_EQ(f, (std::vector<bool>{true, true, false, true, true}));
}

TEST(Sweep, AxisSpecs) {
  const SweepAxis a = parseAxisSpec("max-depth=0,1,5");
  EXPECT_EQ(a.name, "max_depth");
  EXPECT_EQ(a.values, (std::vector<std::string>{"0", "1", "5"}));
  EXPECT_EQ(parseAxisSpec("spp").values, defaultAxisValues("spp"));
  EXPECT_THROW(parseAxisSpec("colour=1"), InputError);
  EXPECT_THROW(parseAxisSpec("spp=1,,2"), InputError);
  for (const std::string& n : sweepAxisNames()) EXPECT_FALSE(defaultAxisValues(n).empty()) << n;
  // every axis value is a real render flag: resolving the default values never throws
  const Scene scene = loadSceneFromString(kMirrorScene, "mirror.json");
  for (const std::string& n : sweepAxisNames())
    for (const std::string& v : defaultAxisValues(n)) {
      CliRenderFlags f;
      applyAxisValue(f, n, v);
      EXPECT_NO_THROW(f.resolve(scene)) << n << "=" << v;
    }
}

}  // namespace
}  // namespace tegel

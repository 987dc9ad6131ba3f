// `tegel bench`: the --json object parses and holds every documented field with consistent
// values (min <= median <= max, throughput from the median render time), --scaling gives
// one row per thread count with speed-up 1 at one thread, and bad flags exit 2.
#include "cli_run.h"

#include <nlohmann/json.hpp>

namespace tegel {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// Every test runs through every backend.
class BenchCmd : public ::testing::TestWithParam<std::string> {
 protected:
  void SetUp() override {
    backend_ = GetParam();
    dir_ = testing::freshDir("bench");
    scene_ = (dir_ / "s.json").string();
    testing::writeFile(scene_, testing::tinyScene(32, 18));
  }
  void TearDown() override {
    if (!dir_.empty() && !HasFailure()) fs::remove_all(dir_);
  }
  std::string backend_, scene_;
  fs::path dir_;
};

void expectSummary(const json& s, const std::string& what) {
  ASSERT_TRUE(s.is_object()) << what;
  for (const char* k : {"median", "min", "max"}) ASSERT_TRUE(s.contains(k) && s[k].is_number()) << what << "." << k;
  EXPECT_LE(s["min"].get<double>(), s["median"].get<double>()) << what;
  EXPECT_LE(s["median"].get<double>(), s["max"].get<double>()) << what;
  EXPECT_GT(s["min"].get<double>(), 0.0) << what;
}

TEST_P(BenchCmd, JsonOutputParsesAndHoldsItsFields) {
  const auto r = testing::runTegel(
      {"bench", scene_, "--backend", backend_, "--reps", "3", "--warmup", "1", "--json", "--threads", "2"});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const json j = json::parse(r.out);  // stdout is exactly one JSON object
  ASSERT_TRUE(j.is_object());
  EXPECT_EQ(j["reps"], 3);
  EXPECT_EQ(j["warmup"], 1);
  EXPECT_GE(j["hardware_threads"].get<int>(), 1);
  ASSERT_EQ(j["results"].size(), 1u);
  const json& res = j["results"][0];
  EXPECT_EQ(res["backend"], backend_);
  EXPECT_EQ(res["scene"], scene_);
  EXPECT_EQ(res["threads"], 2);
  EXPECT_EQ(res["width"], 32);
  EXPECT_EQ(res["height"], 18);
  EXPECT_GT(res["triangles"].get<uint64_t>(), 0u);  // box and quad are meshes in every backend
  for (const char* ph : {"prepare", "render", "total"}) expectSummary(res["seconds"][ph], ph);
  ASSERT_TRUE(res.contains("cpu_seconds"));
  expectSummary(res["cpu_seconds"]["render"], "cpu_seconds.render");
  EXPECT_LE(res["seconds"]["render"]["median"].get<double>(), res["seconds"]["total"]["max"].get<double>());
  const json& t = res["throughput"];
  for (const char* k : {"mrays_per_s", "mtriangles_per_s", "mpixels_per_s"})
    ASSERT_TRUE(t.contains(k) && t[k].is_number()) << k;
  const double render = res["seconds"]["render"]["median"];
  EXPECT_NEAR(t["mpixels_per_s"].get<double>(), 32.0 * 18.0 / render * 1e-6, 1e-9 + 1e-9 * t["mpixels_per_s"].get<double>());
  EXPECT_NEAR(t["mrays_per_s"].get<double>(), res["rays"].get<double>() / render * 1e-6, 1e-9 + 1e-9 * t["mrays_per_s"].get<double>());
  if (backend_ != "raster") {
    EXPECT_GE(res["rays"].get<uint64_t>(), 32u * 18u);  // at least one primary ray per pixel
  }
  EXPECT_TRUE(res["tiles"].contains("load_imbalance"));
  EXPECT_FALSE(res.contains("scaling"));
}

TEST_P(BenchCmd, ScalingHasOneRowPerThreadCount) {
  const auto r = testing::runTegel({"bench", scene_, "--backend", backend_, "--reps", "1", "--warmup", "0", "--json",
                                    "--scaling", "--width", "16", "--height", "16"});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const json j = json::parse(r.out);
  const json& sc = j["results"][0]["scaling"];
  ASSERT_TRUE(sc.is_array());
  const int hw = j["hardware_threads"];
  ASSERT_EQ(int(sc.size()), hw <= 16 ? hw : int(sc.size()));
  EXPECT_EQ(sc[0]["threads"], 1);
  EXPECT_DOUBLE_EQ(sc[0]["speedup"].get<double>(), 1.0);
  for (const json& row : sc) {
    const double s = row["speedup"], e = row["efficiency"];
    EXPECT_NEAR(e, s / row["threads"].get<double>(), 1e-12);
    EXPECT_GT(row["render_median"].get<double>(), 0.0);
  }
  EXPECT_EQ(sc.back()["threads"], hw);
}

TEST_P(BenchCmd, TableOutputNamesPhasesAndThroughput) {
  const auto r = testing::runTegel({"bench", scene_, "--backend", backend_, "--reps", "1", "--warmup", "0"});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  for (const char* s : {"prepare", "render", "total", "Mrays/s", "Mtriangles/s", "Mpixels/s"})
    EXPECT_NE(r.out.find(s), std::string::npos) << s << " missing in:\n" << r.out;
}

// `--backend all` runs every backend once (none is skipped).
TEST(BenchCmdAll, RunsEveryBackend) {
  const fs::path dir = testing::freshDir("bench_all");
  const std::string scene = (dir / "s.json").string();
  testing::writeFile(scene, testing::tinyScene(32, 18));
  const auto r = testing::runTegel({"bench", scene, "--backend", "all", "--reps", "1", "--warmup", "0", "--json",
                                    "--width", "16", "--height", "16"});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const json j = json::parse(r.out);
  EXPECT_TRUE(j["skipped"].empty()) << j["skipped"].dump();
  std::vector<std::string> ran;
  for (const json& res : j["results"]) ran.push_back(res["backend"]);
  std::sort(ran.begin(), ran.end());
  std::vector<std::string> all = testing::kBackends;
  std::sort(all.begin(), all.end());
  EXPECT_EQ(ran, all);
  if (!HasFailure()) fs::remove_all(dir);
}

TEST_P(BenchCmd, BadFlagsExitTwo) {
  EXPECT_EQ(testing::runTegel({"bench", scene_, "--reps", "0"}).exitCode, 2);
  EXPECT_EQ(testing::runTegel({"bench", scene_, "--warmup", "-1"}).exitCode, 2);
  EXPECT_EQ(testing::runTegel({"bench", scene_, "--backend", "bogus"}).exitCode, 2);
  EXPECT_EQ(testing::runTegel({"bench", (dir_ / "missing.json").string()}).exitCode, 2);
}

INSTANTIATE_TEST_SUITE_P(Backends, BenchCmd, ::testing::ValuesIn(testing::kBackends), testing::backendParamName);

}  // namespace
}  // namespace tegel

// Chrome trace output (`tegel render --trace`): valid JSON in the trace-event object form,
// exactly one complete event per tile on its worker's track, phase events, counters as args.
#include "cli_run.h"

#include "core/render.h"
#include "core/trace.h"

#include <nlohmann/json.hpp>

#include <map>
#include <set>

namespace tegel {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// Paints a gradient, counts one primary ray per pixel and writes a per-pixel cost.
class FakeBackend : public Backend {
 public:
  const char* name() const override { return "fake"; }
  void prepare(const Scene&, const RenderOptions&, EffectSet&, RenderStats& stats) override {
    stats.extra["fake"] = true;
  }
  void renderTile(const Tile& t, Framebuffer& fb, Counters& c) override {
    for (int y = t.y0; y < t.y1; ++y)
      for (int x = t.x0; x < t.x1; ++x) {
        fb.set(x, y, Vec3f(float(x) / fb.width, float(y) / fb.height, 0.5f));
        fb.cost[size_t(y) * fb.width + x] = 1 + uint32_t(x % 5);
        ++c.raysPrimary;
        ++c.samplesShaded;
      }
  }
};

std::vector<json> eventsOf(const json& trace, const std::string& cat) {
  std::vector<json> out;
  for (const json& e : trace["traceEvents"])
    if (e.value("cat", "") == cat) out.push_back(e);
  return out;
}

TEST(Trace, OneEventPerTileOnItsWorkersTrack) {
  Scene scene;
  RenderOptions opt;
  opt.width = 70;
  opt.height = 37;  // partial tiles at the right and bottom edges
  opt.tile = 16;
  opt.threads = 2;
  auto prof = std::make_unique<ProfilingBackend>(std::make_unique<FakeBackend>());
  ProfilingBackend* p = prof.get();
  Renderer renderer(scene, opt, std::move(prof));
  TraceRecorder trace;
  Framebuffer fb;
  RenderStats stats;
  renderer.renderFrame(scene.camera, fb, stats);
  ASSERT_EQ(stats.tiles.size(), 5u * 3u);
  trace.tiles(stats.tiles, trace.micros(p->schedulerStart(stats.tiles)), 0, p->tileCounters());
  trace.nameThreads(renderer.scheduler().threads(), "test");
  const json j = json::parse(trace.toJson().dump());  // round trip through text
  ASSERT_TRUE(j["traceEvents"].is_array());
  const auto tiles = eventsOf(j, "tile");
  ASSERT_EQ(tiles.size(), stats.tiles.size());
  std::set<int> seen;
  for (const json& e : tiles) {
    EXPECT_EQ(e["ph"], "X");
    EXPECT_GE(e["dur"].get<double>(), 0.0);
    EXPECT_GE(e["ts"].get<double>(), 0.0);
    const int idx = e["args"]["tile"];
    EXPECT_TRUE(seen.insert(idx).second) << "tile " << idx << " twice";
    const TileRecord& r = stats.tiles[idx];
    EXPECT_EQ(e["tid"].get<int>(), 1 + r.thread);
    EXPECT_EQ(e["args"]["x0"], r.x0);
    EXPECT_EQ(e["args"]["y1"], r.y1);
    // the tile's own counters: one primary ray per pixel of the tile
    EXPECT_EQ(e["args"]["counters"]["rays_primary"].get<uint64_t>(), uint64_t(r.x1 - r.x0) * (r.y1 - r.y0));
  }
  // every worker track that appears is named
  std::set<int> named;
  for (const json& e : j["traceEvents"])
    if (e["ph"] == "M" && e["name"] == "thread_name") named.insert(e["tid"].get<int>());
  for (const json& e : tiles) EXPECT_TRUE(named.count(e["tid"].get<int>()));
}

TEST(Trace, CountersToJsonKeepsNonZeroOnly) {
  Counters c;
  c.raysShadow = 3;
  c.backend[1] = 9;  // a backend's own slot, named by its counter group
  const CounterGroup group{"g", {"unused", "fragments"}, {}};
  const json j = countersToJson(c, &group);
  EXPECT_EQ(j.size(), 2u);
  EXPECT_EQ(j["rays_shadow"], 3);
  EXPECT_EQ(j["fragments"], 9);
}

class TraceRender : public ::testing::TestWithParam<std::string> {};

TEST_P(TraceRender, RenderCommandWritesPhasesAndTiles) {
  const std::string backend = GetParam();
  const fs::path dir = testing::freshDir("trace");
  testing::writeFile(dir / "orbit.json", testing::tinyScene(48, 27, 3));
  const fs::path tracePath = dir / "trace.json";
  const auto r = testing::runTegel({"render", (dir / "orbit.json").string(), "-o", (dir / "o_%04d.png").string(),
                                    "--frames", "0-1", "--trace", tracePath.string(), "--backend", backend,
                                    "--threads", "2", "--tile", "16", "-q"});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const json j = json::parse(testing::readAll(tracePath));
  // 48x27 in 16-pixel tiles: 3 x 2 tiles per frame, two frames
  const auto tiles = eventsOf(j, "tile");
  ASSERT_EQ(tiles.size(), 2u * 6u);
  std::map<std::pair<int, int>, int> perFrameTile;
  for (const json& e : tiles) ++perFrameTile[{e["args"]["frame"].get<int>(), e["args"]["tile"].get<int>()}];
  EXPECT_EQ(perFrameTile.size(), 12u);
  for (const auto& [key, n] : perFrameTile) EXPECT_EQ(n, 1) << "frame " << key.first << " tile " << key.second;
  std::map<std::string, int> phases;
  for (const json& e : eventsOf(j, "phase")) ++phases[e["name"].get<std::string>()];
  EXPECT_EQ(phases["load"], 1);
  EXPECT_EQ(phases["prepare"], 1);
  EXPECT_EQ(phases["setup"], 2);
  EXPECT_EQ(phases["render"], 2);
  EXPECT_EQ(phases["write"], 2);
  // tiles lie inside their frame's render phase (same clock, microseconds)
  std::map<int, std::pair<double, double>> renderSpan;
  for (const json& e : eventsOf(j, "phase"))
    if (e["name"] == "render")
      renderSpan[e["args"]["frame"].get<int>()] = {e["ts"].get<double>(), e["ts"].get<double>() + e["dur"].get<double>()};
  for (const json& e : tiles) {
    const auto [a, b] = renderSpan.at(e["args"]["frame"].get<int>());
    EXPECT_GE(e["ts"].get<double>(), a - 1.0);
    EXPECT_LE(e["ts"].get<double>() + e["dur"].get<double>(), b + 1.0);
  }
  for (const json& e : tiles) {
    ASSERT_TRUE(e["args"].contains("cpu_ms"));
    EXPECT_GE(e["args"]["cpu_ms"].get<double>(), 0.0);
  }
  EXPECT_EQ(j["otherData"]["backend"], backend);
  fs::remove_all(dir);
}

INSTANTIATE_TEST_SUITE_P(Backends, TraceRender, ::testing::ValuesIn(testing::kBackends), testing::backendParamName);

}  // namespace
}  // namespace tegel

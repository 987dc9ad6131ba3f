// Cost heatmaps: colours follow the per-tile time (or per-pixel cost) on a linear 0..max
// scale, the legend is drawn into the image, the file has the frame's size, and a cost map
// from a backend without cost data is an input error that writes nothing.
#include "cli_run.h"

#include "core/heatmap.h"
#include "core/image_io.h"

namespace tegel {
namespace {

namespace fs = std::filesystem;

std::array<uint8_t, 3> px(const HeatmapImage& img, int x, int y) {
  const uint8_t* p = img.at(x, y);
  return {p[0], p[1], p[2]};
}

std::vector<TileRecord> twoTiles() {
  // left tile 2 ms, right tile 8 ms (the maximum)
  return {TileRecord{0, 0, 0, 16, 16, 0, 0.0, 0.002}, TileRecord{1, 16, 0, 32, 16, 1, 0.0, 0.008}};
}

TEST(Heatmap, TurboEnds) {
  const auto lo = turboColor(0), blue = turboColor(0.15), hi = turboColor(1), mid = turboColor(0.5);
  // Turbo runs from near-black through blue, green-yellow and orange to dark red
  EXPECT_LT(lo[0] + lo[1] + lo[2], 100);
  EXPECT_GT(blue[2], blue[0]);
  EXPECT_GT(hi[0], hi[2]);
  EXPECT_GT(mid[1], mid[0] / 2);
  EXPECT_EQ(turboColor(-1), lo);  // clamped
  EXPECT_EQ(turboColor(2), hi);
  EXPECT_EQ(turboColor(std::nan("")), lo);
}

TEST(Heatmap, TileColoursFollowTimeOnALinearScale) {
  HeatmapOptions o;
  o.legend = false;
  o.tileLabels = false;
  o.underlay = false;
  const HeatmapImage img = makeTileHeatmap(32, 16, twoTiles(), nullptr, o);
  ASSERT_EQ(img.width, 32);
  ASSERT_EQ(img.height, 16);
  ASSERT_EQ(img.rgb.size(), 32u * 16u * 3u);
  EXPECT_DOUBLE_EQ(img.maxValue, 8.0);
  EXPECT_EQ(img.unit, "ms/tile");
  // interior pixels (away from the outline)
  EXPECT_EQ(px(img, 8, 8), turboColor(0.25));
  EXPECT_EQ(px(img, 24, 8), turboColor(1.0));
}

TEST(Heatmap, OneOutlierTileDoesNotFlattenTheScale) {
  // 20 tiles of 1 ms and one of 100 ms (a preempted worker)
  std::vector<TileRecord> tiles;
  for (int i = 0; i < 21; ++i) tiles.push_back(TileRecord{i, i * 8, 0, i * 8 + 8, 8, 0, 0.0, i == 20 ? 0.1 : 0.001});
  HeatmapOptions o;
  o.legend = false;
  o.tileLabels = false;
  o.underlay = false;
  const HeatmapImage plain = makeTileHeatmap(168, 8, tiles, nullptr, o);
  EXPECT_DOUBLE_EQ(plain.scaleMax, 100.0);
  EXPECT_EQ(px(plain, 4, 4), turboColor(0.01));
  o.scale = HeatmapScale::P95;
  const HeatmapImage robust = makeTileHeatmap(168, 8, tiles, nullptr, o);
  EXPECT_DOUBLE_EQ(robust.maxValue, 100.0);
  EXPECT_DOUBLE_EQ(robust.scaleMax, 1.0);
  EXPECT_EQ(px(robust, 4, 4), turboColor(1.0));
  EXPECT_EQ(px(robust, 164, 4), turboColor(1.0));  // saturated
  o.scale = HeatmapScale::Log;
  const HeatmapImage logScale = makeTileHeatmap(168, 8, tiles, nullptr, o);
  EXPECT_DOUBLE_EQ(logScale.minValue, 1.0);
  EXPECT_EQ(px(logScale, 4, 4), turboColor(0.0));
  EXPECT_EQ(px(logScale, 164, 4), turboColor(1.0));
  std::vector<TileRecord> three = {TileRecord{0, 0, 0, 8, 8, 0, 0.0, 0.001}, TileRecord{1, 8, 0, 16, 8, 0, 0.0, 0.01},
                                   TileRecord{2, 16, 0, 24, 8, 0, 0.0, 0.1}};
  EXPECT_EQ(px(makeTileHeatmap(24, 8, three, nullptr, o), 12, 4), turboColor(0.5));  // a decade of two
  EXPECT_EQ(parseHeatmapScale("log", "x"), HeatmapScale::Log);
  EXPECT_THROW(parseHeatmapScale("cubic", "x"), InputError);
}

TEST(Heatmap, LegendAndLabelsAreDrawnIntoTheImage) {
  HeatmapOptions plain;
  plain.legend = false;
  plain.tileLabels = false;
  plain.underlay = false;
  std::vector<TileRecord> tiles;
  for (int ty = 0; ty < 3; ++ty)
    for (int tx = 0; tx < 5; ++tx)
      tiles.push_back(TileRecord{ty * 5 + tx, tx * 32, ty * 32, tx * 32 + 32, std::min(90, ty * 32 + 32), 0, 0.0,
                                 0.001 * (1 + tx + ty)});
  const HeatmapImage a = makeTileHeatmap(160, 90, tiles, nullptr, plain);
  HeatmapOptions full = plain;
  full.legend = true;
  full.tileLabels = true;
  const HeatmapImage b = makeTileHeatmap(160, 90, tiles, nullptr, full);
  ASSERT_EQ(a.rgb.size(), b.rgb.size());
  // the legend strip along the bottom changes the bottom rows but not the top rows' colours
  // except where tile labels are
  int bottomDiff = 0;
  for (int x = 0; x < 160; ++x) bottomDiff += px(a, x, 86) != px(b, x, 86);
  EXPECT_GT(bottomDiff, 100);
  // the bar shows both ends of the scale
  bool hasLow = false, hasHigh = false;
  for (int y = 80; y < 90; ++y)
    for (int x = 0; x < 160; ++x) {
      hasLow |= px(b, x, y) == turboColor(0);
      hasHigh |= px(b, x, y) == turboColor(1);
    }
  EXPECT_TRUE(hasLow);
  EXPECT_TRUE(hasHigh);
  // a tile label changes pixels near the tile's top-left corner only
  int labelDiff = 0;
  for (int y = 1; y < 9; ++y)
    for (int x = 1; x < 30; ++x) labelDiff += px(a, x, y) != px(b, x, y);
  EXPECT_GT(labelDiff, 5);
  EXPECT_EQ(px(a, 20, 20), px(b, 20, 20));
}

TEST(Heatmap, CostMapUsesTheCostChannel) {
  Framebuffer fb(20, 10);
  EXPECT_THROW(makeCostHeatmap(fb, "rays", "--heatmap-mode cost"), InputError);
  for (int x = 0; x < 20; ++x)
    for (int y = 0; y < 10; ++y) fb.cost[size_t(y) * 20 + x] = uint32_t(x);
  HeatmapOptions o;
  o.legend = false;
  const HeatmapImage img = makeCostHeatmap(fb, "rays", "--heatmap-mode cost", o);
  EXPECT_EQ(img.unit, "rays/px");
  EXPECT_DOUBLE_EQ(img.maxValue, 19.0);
  EXPECT_EQ(px(img, 19, 3), turboColor(1.0));
  EXPECT_EQ(px(img, 0, 3), turboColor(0.0));
}

TEST(Heatmap, ValueFormatting) {
  EXPECT_EQ(formatValue(0), "0");
  EXPECT_EQ(formatValue(0.1234), "0.123");
  EXPECT_EQ(formatValue(1.234), "1.23");
  EXPECT_EQ(formatValue(12.34), "12.3");
  EXPECT_EQ(formatValue(1234), "1234");
  EXPECT_EQ(formatValue(123456), "123k");
  EXPECT_EQ(formatValue(2.5e6), "2.5M");
  EXPECT_EQ(textWidth("12", 1), 7);
  EXPECT_EQ(textWidth("", 3), 0);
}

// The render command's heatmaps, through every backend.
class HeatmapRender : public ::testing::TestWithParam<std::string> {};

TEST_P(HeatmapRender, RenderCommandWritesFrameSizedHeatmap) {
  const std::string backend = GetParam();
  const fs::path dir = testing::freshDir("heatmap");
  testing::writeFile(dir / "s.json", testing::tinyScene(64, 36));
  const auto r = testing::runTegel({"render", (dir / "s.json").string(), "-o", (dir / "img.png").string(),
                                    "--heatmap", (dir / "heat.png").string(), "--width", "80", "--height", "45",
                                    "--heatmap-scale", "log",
                                    "--backend", backend, "--tile", "16", "-q"});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const Image heat = readImage(dir / "heat.png");
  EXPECT_EQ(heat.width, 80);
  EXPECT_EQ(heat.height, 45);
  // not a flat image: tiles, outlines and legend
  EXPECT_NE(std::adjacent_find(heat.rgb.begin(), heat.rgb.end(), std::not_equal_to<>()), heat.rgb.end());
  // the CPU-time variant: same size
  const auto c = testing::runTegel({"render", (dir / "s.json").string(), "-o", (dir / "img.png").string(),
                                    "--heatmap", (dir / "cpu.png").string(), "--heatmap-mode", "tile-cpu",
                                    "--width", "80", "--height", "45", "--backend", backend, "-q"});
  ASSERT_EQ(c.exitCode, 0) << c.err;
  const Image cpu = readImage(dir / "cpu.png");
  EXPECT_EQ(cpu.width, 80);
  EXPECT_EQ(cpu.height, 45);
  fs::remove_all(dir);
}

// The ray tracers count the rays of every pixel; the rasterizer records per-pixel cost only
// with --coverage-debug (coverage counts), so without it a cost map is an input error that
// writes nothing (not the image either).
TEST_P(HeatmapRender, CostModeWithoutCostDataWritesNothing) {
  const std::string backend = GetParam();
  const bool hasCost = backend != "raster";
  const fs::path dir = testing::freshDir("heatmap_cost");
  testing::writeFile(dir / "s.json", testing::tinyScene(32, 18));
  fs::create_directories(dir / "out");
  auto costRun = [&](std::vector<std::string> extra) {
    std::vector<std::string> args = {"render", (dir / "s.json").string(), "-o", (dir / "out" / "img.png").string(),
                                     "--heatmap", (dir / "out" / "heat.png").string(), "--heatmap-mode", "cost",
                                     "--backend", backend, "-q"};
    args.insert(args.end(), extra.begin(), extra.end());
    return testing::runTegel(args);
  };
  const auto r = costRun({});
  if (hasCost) {
    ASSERT_EQ(r.exitCode, 0) << r.err;
    EXPECT_EQ(readImage(dir / "out" / "heat.png").width, 32);
    EXPECT_EQ(readImage(dir / "out" / "heat.png").height, 18);
  } else {
    EXPECT_EQ(r.exitCode, 2) << r.err;
    EXPECT_NE(r.err.find("per-pixel cost"), std::string::npos) << r.err;
    EXPECT_TRUE(testing::listDir(dir / "out").empty());
    // with its coverage counts as the cost, the rasterizer has a cost map
    const auto c = costRun({"--coverage-debug"});
    ASSERT_EQ(c.exitCode, 0) << c.err;
    EXPECT_EQ(readImage(dir / "out" / "heat.png").width, 32);
  }
  const auto bad = testing::runTegel({"render", (dir / "s.json").string(), "-o", (dir / "out" / "i.png").string(),
                                      "--heatmap", (dir / "out" / "h.png").string(), "--heatmap-mode", "bogus"});
  EXPECT_EQ(bad.exitCode, 2);
  const auto badScale = testing::runTegel({"render", (dir / "s.json").string(), "-o", (dir / "out" / "i.png").string(),
                                           "--heatmap", (dir / "out" / "h.png").string(), "--heatmap-scale", "cubic"});
  EXPECT_EQ(badScale.exitCode, 2);
  EXPECT_NE(badScale.err.find("--heatmap-scale"), std::string::npos) << badScale.err;
  fs::remove_all(dir);
}

INSTANTIATE_TEST_SUITE_P(Backends, HeatmapRender, ::testing::ValuesIn(testing::kBackends), testing::backendParamName);

}  // namespace
}  // namespace tegel

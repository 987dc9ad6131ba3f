// Command-line option parsing: the input is an argument list, one argument per line. Parsed
// as `tegel render` parses its flags (CLI11 with the shared CliRenderFlags, -o, --frames,
// --heatmap-mode, --heatmap-scale), then resolved and validated against a small fixed scene
// as render does before its first frame: output patterns, frame range, option overrides.
// Every input ends in a parse error, an InputError or valid options.
#include "cli/batch.h"
#include "cli/options.h"
#include "core/heatmap.h"
#include "core/scene.h"

#include <CLI/CLI.hpp>

#include <algorithm>
#include <string>
#include <vector>

namespace {
const tegel::Scene& fixedScene() {
  static const tegel::Scene s = tegel::loadSceneFromString(
      R"({"version":1,"camera":{"eye":[0,0,3],"target":[0,0,0],"up":[0,1,0],"fov_y":40},
          "image":{"width":16,"height":16},"lights":[{"type":"point","position":[2,2,2],"intensity":1}],
          "materials":{"m":{"diffuse":[1,1,1]}},"objects":[{"type":"sphere","center":[0,0,0],"radius":1,"material":"m"}],
          "animation":{"frames":10,"keys":[{"frame":0,"eye":[0,0,3],"target":[0,0,0]},
                                           {"frame":9,"eye":[3,0,0],"target":[0,0,0]}]}})",
      "fuzz.json");
  return s;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size > 4096) return 0;
  std::vector<std::string> args;
  std::string cur;
  for (size_t i = 0; i < size; ++i) {
    if (data[i] == '\n') {
      args.push_back(cur);
      cur.clear();
    } else {
      cur.push_back(char(data[i]));
    }
  }
  args.push_back(cur);
  std::reverse(args.begin(), args.end());  // CLI11's parse(vector) takes the arguments reversed

  CLI::App app{"fuzz"};
  tegel::CliRenderFlags flags;
  std::string output = "out.png", frames, heatmapMode = "tile", heatmapScale = "linear", stats;
  std::vector<std::string> scenes;
  app.add_option("scene", scenes);
  app.add_option("-o,--output", output)->check(tegel::nonEmpty());
  app.add_option("--frames", frames);
  app.add_option("--stats", stats);
  app.add_option("--heatmap-mode", heatmapMode);
  app.add_option("--heatmap-scale", heatmapScale);
  flags.add(app);
  try {
    app.parse(args);
  } catch (const CLI::ParseError&) {
    return 0;
  }
  try {
    (void)tegel::parseHeatmapMode(heatmapMode, "--heatmap-mode");
    (void)tegel::parseHeatmapScale(heatmapScale, "--heatmap-scale");
    const tegel::Scene& s = fixedScene();
    const tegel::RenderOptions o = flags.resolve(s);
    if (o.width < 1 || o.height < 1) __builtin_trap();  // resolve validates every override
    if (!frames.empty()) {
      const tegel::FrameRange r = tegel::parseFrameRange(frames, "--frames");
      if (r.last < r.first) __builtin_trap();
    }
    const std::string pattern = tegel::outputPattern(output, "fuzz", scenes.size() > 1, true, true, "-o");
    (void)tegel::substituteFrame(pattern, 7);
    if (!stats.empty()) (void)tegel::outputPattern(stats, "fuzz", scenes.size() > 1, true, false, "--stats");
  } catch (const tegel::InputError&) {
  }
  return 0;
}

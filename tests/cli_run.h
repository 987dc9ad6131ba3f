// Test helpers for the instrument tests (trace, heatmap, batch, bench): run a `tegel`
// subcommand in-process with captured stdout/stderr, the list of backends to run them
// through, and tiny scene files in a fresh temporary folder.
#pragma once

#include "cli/backends.h"
#include "cli/commands.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

namespace tegel::testing {

struct CliResult {
  int exitCode = -1;
  std::string out, err;
};

// Runs `tegel <args...>` in this process (the same registration as main.cpp).
inline CliResult runTegel(const std::vector<std::string>& args) {
  CLI::App app{"tegel"};
  app.require_subcommand(1);
  int exitCode = 0;
  registerRenderCommand(app, exitCode);
  registerBenchCommand(app, exitCode);
  std::vector<std::string> argv = {"tegel"};
  argv.insert(argv.end(), args.begin(), args.end());
  std::vector<char*> ptrs;
  for (std::string& s : argv) ptrs.push_back(s.data());
  std::ostringstream out, err;
  auto* oldOut = std::cout.rdbuf(out.rdbuf());
  auto* oldErr = std::cerr.rdbuf(err.rdbuf());
  CliResult r;
  try {
    app.parse(int(ptrs.size()), ptrs.data());
    r.exitCode = exitCode;
  } catch (const CLI::ParseError& e) {
    r.exitCode = app.exit(e) == 0 ? 0 : 2;
  }
  std::cout.rdbuf(oldOut);
  std::cerr.rdbuf(oldErr);
  r.out = out.str();
  r.err = err.str();
  return r;
}

// Every backend. The instruments under test are backend-agnostic, so their tests run through
// each one (TEST_P over kBackends): a backend whose factory throws fails them, never skips.
inline const std::vector<std::string> kBackends = {"reference", "ray", "raster"};

// gtest parameter names: the backend's name.
inline std::string backendParamName(const ::testing::TestParamInfo<std::string>& info) { return info.param; }

// A fresh, empty folder under the system temp dir (removed by the caller or left for debugging).
inline std::filesystem::path freshDir(const std::string& name) {
  std::string test = ::testing::UnitTest::GetInstance()->current_test_info()->name();
  std::replace(test.begin(), test.end(), '/', '_');  // parameterized: "Name/raster"
  const auto d = std::filesystem::temp_directory_path() /
                 ("tegel_" + name + "_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
                  "_" + test);
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}

inline void writeFile(const std::filesystem::path& p, const std::string& text) {
  std::ofstream f(p);
  f << text;
}

// A small scene: a sphere on a floor, one point light. `animationFrames` > 0 adds an
// animation block whose camera orbits a quarter turn over the frames.
inline std::string tinyScene(int width, int height, int animationFrames = 0) {
  std::string s = R"({
  "version": 1,
  "camera": { "eye": [0, 1.2, 4], "target": [0, 0.6, 0], "up": [0, 1, 0], "fov_y": 40 },
  "image": { "width": )" + std::to_string(width) +
                  R"(, "height": )" + std::to_string(height) + R"( },
  "render": { "shading": "phong", "max_depth": 1 },
  "lights": [ { "type": "point", "position": [2, 4, 3], "intensity": 1.0 } ],
  "materials": { "red": { "diffuse": [0.8, 0.2, 0.2], "specular": 0.4, "shininess": 40 },
                 "floor": { "diffuse": [0.7, 0.7, 0.7] } },
  "objects": [
    { "type": "sphere", "center": [0, 0.6, 0], "radius": 0.6, "material": "red" },
    { "type": "box", "min": [0.8, 0, -0.5], "max": [1.4, 0.8, 0.1], "material": "red" },
    { "type": "quad", "corners": [[-3, 0, -3], [-3, 0, 3], [3, 0, 3], [3, 0, -3]], "material": "floor" }
  ])";
  if (animationFrames > 0)
    s += R"(,
  "animation": { "frames": )" +
         std::to_string(animationFrames) + R"(, "keys": [
    { "frame": 0, "eye": [0, 1.2, 4], "target": [0, 0.6, 0] },
    { "frame": )" +
         std::to_string(animationFrames - 1) + R"(, "eye": [4, 1.6, 0], "target": [0, 0.6, 0] } ] })";
  s += "\n}\n";
  return s;
}

inline std::string readAll(const std::filesystem::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::ostringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

inline std::vector<std::string> listDir(const std::filesystem::path& d) {
  std::vector<std::string> names;
  for (const auto& e : std::filesystem::directory_iterator(d)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

}  // namespace tegel::testing

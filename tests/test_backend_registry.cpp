// The backend registry (cli/backends.h): a backend added in its own file only. This file
// defines a trivial backend ("constant": every pixel one grey level, set by its own knob
// --constant-level) and registers it with a static BackendRegistrar; nothing else in the
// repository names it. It then renders through `tegel render --backend constant`, shows up
// in --help, in the unknown-backend message and the sweep axes, reports its own counter
// group in --stats, and its knob is range-checked like the built-in ones.
#include "cli/backends.h"
#include "cli/sweep.h"
#include "cli_run.h"

#include "core/image_io.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <fstream>

namespace tegel {
namespace {

using namespace tegel::testing;
namespace fs = std::filesystem;

const CounterGroup& constantCounters() {
  static const CounterGroup group{"constant", {"pixels_filled"}, {}};
  return group;
}

class ConstantBackend final : public Backend {
 public:
  explicit ConstantBackend(int level) : grey_(float(level) / 255.0f) {}
  const char* name() const override { return "constant"; }
  void prepare(const Scene&, const RenderOptions&, EffectSet& effects, RenderStats& stats) override {
    for (Effect e : {kShadows, kReflection, kRefraction, kSpecular, kChecker})
      if (effects.mask & e) effects.drop(e, "the constant backend fills one colour");
    stats.counterGroup = &constantCounters();
  }
  void renderTile(const Tile& t, Framebuffer& fb, Counters& counters) override {
    for (int y = t.y0; y < t.y1; ++y)
      for (int x = t.x0; x < t.x1; ++x) {
        float* p = &fb.rgb[3 * (size_t(y) * fb.width + x)];
        p[0] = p[1] = p[2] = grey_;
        ++counters.backend[0];
      }
  }
  bool writesCost() const override { return false; }

 private:
  float grey_;
};

const BackendRegistrar kRegisterConstant{[] {
  BackendEntry e;
  e.name = "constant";
  e.description = "test backend: every pixel one grey level";
  e.prepareWhat = "nothing";
  e.knobs = {{"constant_level", "--constant-level", BackendKnob::Kind::Int, "grey level 0..255 of every pixel",
              0, 255, 128, "128", {"0", "255"}}};
  e.ignores = {"math", "max_depth", "min_weight"};
  e.counters = &constantCounters();
  e.create = [](const BackendKnobs& k) {
    return std::make_unique<ConstantBackend>(findBackend("constant")->knobValue(k, "constant_level"));
  };
  return e;
}()};

struct Folder {
  fs::path dir = freshDir("registry");
  fs::path scene = dir / "tiny.json";
  Folder() { writeFile(scene, tinyScene(40, 24)); }
  ~Folder() { fs::remove_all(dir); }
};

TEST(BackendRegistry, TestBackendRendersThroughTegelRender) {
  Folder f;
  const fs::path out = f.dir / "c.exr", stats = f.dir / "c.json";
  const CliResult r = runTegel({"render", f.scene.string(), "-q", "--backend", "constant", "--constant-level", "51",
                                "-o", out.string(), "--stats", stats.string()});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const Image img = readImage(out);
  ASSERT_EQ(img.width, 40);
  ASSERT_EQ(img.height, 24);
  for (float v : img.rgb) ASSERT_NEAR(v, 51.0f / 255.0f, 1e-3f);  // EXR may store half floats
  std::ifstream in(stats);
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j["backend"], "constant");
  EXPECT_EQ(j["constant"]["pixels_filled"], 40 * 24);
  EXPECT_FALSE(j.contains("raster"));  // another backend's group is not reported
}

TEST(BackendRegistry, TheKnobsDefaultAndRangeComeFromTheEntry) {
  Folder f;
  const fs::path out = f.dir / "d.exr";
  CliResult r = runTegel({"render", f.scene.string(), "-q", "--backend", "constant", "-o", out.string()});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_NEAR(readImage(out).rgb[0], 128.0f / 255.0f, 1e-3f);
  fs::remove(out);
  r = runTegel({"render", f.scene.string(), "-q", "--backend", "constant", "--constant-level", "256", "-o",
                out.string()});
  EXPECT_EQ(r.exitCode, 2);
  EXPECT_NE(r.err.find("--constant-level: must be in 0..255, got 256"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out));
  // a knob of another backend is checked too, and ignored by this one
  r = runTegel({"render", f.scene.string(), "-q", "--backend", "constant", "--sah-bins", "8", "-o", out.string()});
  EXPECT_EQ(r.exitCode, 0) << r.err;
}

TEST(BackendRegistry, HelpErrorsAndSweepAxesListTheTestBackend) {
  const CliResult help = runTegel({"render", "--help"});
  EXPECT_NE(help.out.find("constant: test backend: every pixel one grey level"), std::string::npos) << help.out;
  EXPECT_NE(help.out.find("--constant-level"), std::string::npos);
  EXPECT_NE(help.out.find("grey level 0..255 of every pixel (constant)"), std::string::npos);
  EXPECT_NE(help.out.find("disable the shadow-terminator fix (ray, reference)"), std::string::npos);
  try {
    (void)parseBackend("gpu", "--backend");
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "--backend: unknown backend 'gpu' (raster, ray, reference, constant)");
  }
  const auto& axes = sweepAxisNames();
  EXPECT_NE(std::find(axes.begin(), axes.end(), "constant_level"), axes.end());
  EXPECT_EQ(defaultAxisValues("constant_level"), (std::vector<std::string>{"0", "255"}));
  EXPECT_EQ(defaultAxisValues("backend"), (std::vector<std::string>{"raster", "ray", "reference", "constant"}));
  // the factory refuses a knob that is not the backend's
  EXPECT_THROW((void)createBackend("constant", BackendKnobs{{"sah_bins", 8}}), InputError);
}

}  // namespace
}  // namespace tegel

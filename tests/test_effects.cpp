// Effect analysis (core/effects.cpp): from the scene alone, which effects a render must
// simulate. Scenes with and without each effect; every entry carries a reason; the mask and
// the entries agree; `--effects all` forces everything on and says so.
#include "core/effects.h"

#include <gtest/gtest.h>

#include <string>

namespace tegel {
namespace {

const Effect kEvery[] = {kSpecular, kShadows, kReflection, kRefraction, kChecker, kAntiAlias};

struct SceneText {
  std::string lights = R"([ { "type": "point", "position": [0, 5, 0] } ])";
  std::string materials = R"({ "m": { "diffuse": [0.5, 0.5, 0.5] } })";
  std::string objects = R"([ { "type": "sphere", "center": [0, 1, 0], "radius": 1, "material": "m" },
                            { "type": "quad", "corners": [[-5, 0, -5], [-5, 0, 5], [5, 0, 5], [5, 0, -5]], "material": "m" } ])";
  std::string json() const {
    return R"({ "version": 1, "camera": { "eye": [0, 2, 6], "target": [0, 1, 0], "up": [0, 1, 0], "fov_y": 45 },
      "lights": )" + lights + R"(, "materials": )" + materials +
           R"(, "objects": )" + objects + "}";
  }
};

EffectSet analyze(const SceneText& t, int maxDepth = 3, int spp = 1, bool all = false) {
  return analyzeEffects(loadSceneFromString(t.json(), "effects.json"), maxDepth, spp, all);
}

const EffectSet::Entry& entry(const EffectSet& s, Effect e) {
  for (const auto& en : s.entries)
    if (en.effect == e) return en;
  throw std::runtime_error(std::string("no entry for ") + effectName(e));
}

// Structural invariants of every analysis: one entry per effect, a reason each, mask == entries.
void expectWellFormed(const EffectSet& s) {
  ASSERT_EQ(s.entries.size(), 6u);
  for (Effect e : kEvery) {
    int n = 0;
    for (const auto& en : s.entries) n += en.effect == e;
    EXPECT_EQ(n, 1) << effectName(e);
    const auto& en = entry(s, e);
    EXPECT_FALSE(en.reason.empty()) << effectName(e);
    EXPECT_EQ(en.on, s.has(e)) << effectName(e);
  }
  EXPECT_EQ(s.mask & ~uint32_t(kAllEffects), 0u);
}

TEST(Effects, PlainMatteSceneNeedsOnlyShadows) {
  const EffectSet s = analyze(SceneText{});
  expectWellFormed(s);
  EXPECT_EQ(s.mask, uint32_t(kShadows));
  EXPECT_NE(entry(s, kSpecular).reason.find("no material"), std::string::npos);
  EXPECT_NE(entry(s, kAntiAlias).reason.find("spp = 1"), std::string::npos);
  ASSERT_EQ(s.lightShadows.size(), 1u);
  EXPECT_TRUE(s.lightShadows[0]);
  EXPECT_EQ(s.names(), std::vector<std::string>{"shadows"});
}

TEST(Effects, Specular) {
  SceneText t;
  t.materials = R"({ "m": { "diffuse": [0.5, 0.5, 0.5] }, "shiny": { "specular": [0, 0.2, 0], "shininess": 30 } })";
  const EffectSet s = analyze(t);
  expectWellFormed(s);
  EXPECT_TRUE(s.has(kSpecular));
  EXPECT_NE(entry(s, kSpecular).reason.find("shiny"), std::string::npos);
}

TEST(Effects, ShadowsNeedAnOccluderAndAShadowLight) {
  // a single convex object cannot shadow itself
  SceneText one;
  one.objects = R"([ { "type": "sphere", "center": [0, 1, 0], "radius": 1, "material": "m" } ])";
  EffectSet s = analyze(one);
  expectWellFormed(s);
  EXPECT_FALSE(s.has(kShadows));
  EXPECT_NE(entry(s, kShadows).reason.find("convex"), std::string::npos);
  EXPECT_FALSE(s.lightShadows[0]);
  one.objects = R"([ { "type": "box", "min": [0, 0, 0], "max": [1, 1, 1], "material": "m" } ])";
  EXPECT_FALSE(analyze(one).has(kShadows));
  one.objects = R"([ { "type": "icosphere", "center": [0, 0, 0], "radius": 1, "subdivisions": 2, "material": "m" } ])";
  EXPECT_FALSE(analyze(one).has(kShadows));

  // a single non-convex mesh can (inline triangles are not known to be convex)
  SceneText tri;
  tri.objects = R"([ { "type": "triangles", "positions": [[0,0,0], [1,0,0], [0,1,0], [0,0,1]],
                       "indices": [[0, 1, 2], [0, 2, 3]], "material": "m" } ])";
  EXPECT_TRUE(analyze(tri).has(kShadows));

  // every light has "shadows": false
  SceneText off;
  off.lights = R"([ { "type": "point", "position": [0, 5, 0], "shadows": false },
                    { "type": "directional", "direction": [0, -1, 0], "shadows": false } ])";
  s = analyze(off);
  expectWellFormed(s);
  EXPECT_FALSE(s.has(kShadows));
  EXPECT_NE(entry(s, kShadows).reason.find("shadows"), std::string::npos);
  EXPECT_EQ(s.lightShadows, (std::vector<bool>{false, false}));

  // no lights at all
  SceneText dark;
  dark.lights = "[]";
  s = analyze(dark);
  expectWellFormed(s);
  EXPECT_FALSE(s.has(kShadows));
  EXPECT_NE(entry(s, kShadows).reason.find("no lights"), std::string::npos);

  // mixed: only the lights that cast shadows get shadow rays
  SceneText mixed;
  mixed.lights = R"([ { "type": "point", "position": [0, 5, 0], "shadows": false },
                      { "type": "directional", "direction": [0, -1, 0] } ])";
  s = analyze(mixed);
  EXPECT_TRUE(s.has(kShadows));
  EXPECT_EQ(s.lightShadows, (std::vector<bool>{false, true}));
  EXPECT_NE(entry(s, kShadows).reason.find("1 of 2"), std::string::npos);
}

TEST(Effects, ReflectionAndRefractionNeedMaterialsAndDepth) {
  SceneText t;
  t.materials = R"({ "m": {}, "mirror": { "reflect": 0.8 }, "glass": { "transmit": 0.9, "ior": 1.5 } })";
  EffectSet s = analyze(t, 3);
  expectWellFormed(s);
  EXPECT_TRUE(s.has(kReflection));
  EXPECT_TRUE(s.has(kRefraction));
  EXPECT_NE(entry(s, kReflection).reason.find("mirror"), std::string::npos);
  EXPECT_NE(entry(s, kRefraction).reason.find("glass"), std::string::npos);

  // max_depth 0 is ray casting: both off, and the reason says why
  s = analyze(t, 0);
  expectWellFormed(s);
  EXPECT_FALSE(s.has(kReflection));
  EXPECT_FALSE(s.has(kRefraction));
  EXPECT_NE(entry(s, kReflection).reason.find("max_depth"), std::string::npos);
  EXPECT_NE(entry(s, kRefraction).reason.find("max_depth"), std::string::npos);

  // without such materials: off at any depth
  s = analyze(SceneText{}, 10);
  EXPECT_FALSE(s.has(kReflection));
  EXPECT_FALSE(s.has(kRefraction));
  EXPECT_NE(entry(s, kReflection).reason.find("no material"), std::string::npos);
}

TEST(Effects, CheckerAndAntiAlias) {
  SceneText t;
  t.materials = R"({ "m": {}, "floor": { "diffuse": { "checker": { "a": [1, 1, 1], "b": [0, 0, 0], "scale": 2 } } } })";
  EffectSet s = analyze(t, 3, 4);
  expectWellFormed(s);
  EXPECT_TRUE(s.has(kChecker));
  EXPECT_NE(entry(s, kChecker).reason.find("floor"), std::string::npos);
  EXPECT_TRUE(s.has(kAntiAlias));
  EXPECT_NE(entry(s, kAntiAlias).reason.find("spp = 4"), std::string::npos);
  s = analyze(SceneText{}, 3, 1);
  EXPECT_FALSE(s.has(kChecker));
  EXPECT_FALSE(s.has(kAntiAlias));
}

TEST(Effects, ForceAllTurnsEverythingOnAndSaysSo) {
  SceneText one;
  one.objects = R"([ { "type": "sphere", "center": [0, 1, 0], "radius": 1, "material": "m" } ])";
  const EffectSet s = analyze(one, 0, 1, true);
  expectWellFormed(s);
  EXPECT_EQ(s.mask, uint32_t(kAllEffects));
  EXPECT_TRUE(s.forcedAll);
  // the per-light shadow decisions stay the scene's: a single convex object casts none
  EXPECT_FALSE(s.lightShadows[0]);
  for (Effect e : kEvery) {
    const auto& en = entry(s, e);
    EXPECT_TRUE(en.on);
    EXPECT_NE(en.reason.find("forced"), std::string::npos) << effectName(e);
  }
  EXPECT_FALSE(analyze(one, 0, 1, false).forcedAll);
}

// --effects all forces the shadow path into the kernel, never shadows for a light marked
// "shadows": false (that changed the image and doubled bunny.json's shadow rays).
TEST(Effects, ForceAllKeepsEveryLightsShadowDecision) {
  SceneText two;
  two.lights = R"([ { "type": "point", "position": [0, 5, 0] },
                   { "type": "point", "position": [3, 5, 0], "shadows": false } ])";
  for (const bool all : {false, true}) {
    const EffectSet s = analyze(two, 3, 1, all);
    ASSERT_EQ(s.lightShadows.size(), 2u);
    EXPECT_TRUE(s.has(kShadows));
    EXPECT_TRUE(s.lightShadows[0]) << all;
    EXPECT_FALSE(s.lightShadows[1]) << all;
  }
  two.lights = R"([ { "type": "point", "position": [0, 5, 0], "shadows": false } ])";
  const EffectSet s = analyze(two, 3, 1, true);
  EXPECT_TRUE(s.has(kShadows));  // the path is in the kernel
  EXPECT_FALSE(s.lightShadows[0]);
}

TEST(Effects, DropKeepsTheEntryWithTheReason) {
  EffectSet s = analyze(SceneText{});
  ASSERT_TRUE(s.has(kShadows));
  s.drop(kShadows, "rasterizer has no shadow rays");
  EXPECT_FALSE(s.has(kShadows));
  const auto& en = entry(s, kShadows);
  EXPECT_FALSE(en.on);
  EXPECT_NE(en.reason.find("rasterizer has no shadow rays"), std::string::npos);
  ASSERT_EQ(s.dropped.size(), 1u);
  EXPECT_EQ(s.dropped[0].first, kShadows);
  // dropping an effect that is off changes nothing
  s.drop(kReflection, "x");
  EXPECT_EQ(s.dropped.size(), 1u);
}

}  // namespace
}  // namespace tegel

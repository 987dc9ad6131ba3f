// Bad input to the `tegel` program, end to end (the built binary, as a user runs it): each
// case is one found by the bad-input audit, with the input that used to slip through. The
// rule (docs/scene-format.md "Errors and limits"): a message naming the file, flag or JSON path, exit code 2, and no output
// file (or temporary file) left behind; never an overwritten input.
// GCC 12's -Wrestrict misfires inside libstdc++ on short `"literal" + std::string` chains
// (GCC bugzilla 105329); the command lines here are built that way.
#pragma GCC diagnostic ignored "-Wrestrict"

#include "cli/options.h"
#include "core/files.h"
#include "core/image_io.h"
#include "core/scene.h"

#include "cli_process.h"

#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

namespace tegel {
namespace {

namespace fs = std::filesystem;

using tegel::testing::ProcessResult;
ProcessResult tegel(const std::string& args) { return tegel::testing::runTegelProcess(args); }
fs::path freshDir(const std::string& name) { return tegel::testing::freshTempDir("bad_input", name); }

std::string q(const fs::path& p) { return "'" + p.string() + "'"; }

std::string readAll(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::ostringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

std::vector<std::string> listDir(const fs::path& d) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(d)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

// A 32x18 scene: one sphere, one light (renders in milliseconds on any backend).
const char* kTinyScene = R"({ "version": 1,
  "camera": { "eye": [0, 1, 4], "target": [0, 0.5, 0] },
  "image": { "width": 32, "height": 18 },
  "render": { "backend": "reference", "max_depth": 0 },
  "lights": [ { "type": "point", "position": [2, 4, 3] } ],
  "objects": [ { "type": "sphere", "center": [0, 0.5, 0], "radius": 0.5 } ] }
)";

fs::path writeScene(const fs::path& dir, const std::string& text = kTinyScene) {
  const fs::path p = dir / "scene.json";
  std::ofstream(p) << text;
  return p;
}

// Used to fail only after the image was written (the stats or trace write failed at the
// end, leaving the image behind), with "cannot rename temporary file: Success" (the error
// code was read after fs::remove had reset it); -o or --heatmap naming a folder failed the
// same way after the render.
TEST(BadInput, OutputPathThatIsAFolderExitsTwoBeforeRendering) {
  const fs::path dir = freshDir("folder");
  const fs::path scene = writeScene(dir);
  const fs::path out = dir / "out";
  fs::create_directories(out);
  fs::create_directories(out / "taken.png");
  fs::create_directories(out / "taken.json");
  const std::string png = q(out / "a.png");
  for (const std::string& flags :
       {"-o " + q(out / "taken.png"), "-o " + png + " --stats " + q(out / "taken.json"),
        "-o " + png + " --trace " + q(out / "taken.json"), "-o " + png + " --heatmap " + q(out / "taken.png")}) {
    const ProcessResult r = tegel("render " + q(scene) + " " + flags + " -q");
    EXPECT_EQ(r.exitCode, 2) << flags << ": " << r.output;
    EXPECT_NE(r.output.find("taken."), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("is a folder"), std::string::npos) << r.output;
    EXPECT_EQ(r.output.find("Success"), std::string::npos) << r.output;
    EXPECT_EQ(listDir(out), (std::vector<std::string>{"taken.json", "taken.png"})) << flags;
  }
  fs::remove_all(dir);
}

// A folder that exists but takes no new file (/proc; a read-only folder works the same way
// for a normal user, but not for root): --stats used to fail after the image was written.
TEST(BadInput, OutputFolderThatTakesNoFileExitsTwoBeforeRendering) {
  const fs::path dir = freshDir("nofile");
  const fs::path scene = writeScene(dir);
  const ProcessResult r = tegel("render " + q(scene) + " -o " + q(dir / "a.png") + " --stats /proc/tegel_stats.json -q");
  EXPECT_EQ(r.exitCode, 2) << r.output;
  EXPECT_NE(r.output.find("--stats: /proc/tegel_stats.json: cannot create a file in /proc"), std::string::npos)
      << r.output;
  EXPECT_EQ(listDir(dir), std::vector<std::string>{"scene.json"});
  fs::remove_all(dir);
}

// `--stats scene.json` (or --trace) used to overwrite the input scene with the statistics.
TEST(BadInput, StatsOrTraceNamingTheSceneFileExitsTwoAndKeepsIt) {
  const fs::path dir = freshDir("overwrite");
  const fs::path scene = writeScene(dir);
  for (const std::string flag : {"--stats", "--trace"}) {
    // the same file spelled differently
    const fs::path other = dir / ".." / dir.filename() / "scene.json";
    const ProcessResult r = tegel("render " + q(scene) + " -o " + q(dir / "a.png") + " " + flag + " " + q(other) + " -q");
    EXPECT_EQ(r.exitCode, 2) << flag << ": " << r.output;
    EXPECT_NE(r.output.find(flag + ": "), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("is the input scene file"), std::string::npos) << r.output;
    EXPECT_EQ(readAll(scene), kTinyScene) << flag;
    EXPECT_EQ(listDir(dir), std::vector<std::string>{"scene.json"});
  }
  fs::remove_all(dir);
}

// `--stats quad.obj` (or --trace) overwrote a mesh the scene reads, and `--stats quad.mtl`
// the material file assimp reads with it: only the scene files themselves were checked, not
// what they read (in a batch, what another scene reads either). The output image spelled
// through a symlinked folder was not the same file either (the names were compared as text).
TEST(BadInput, StatsOrTraceNamingAMeshOrTheImageExitsTwoAndKeepsThem) {
  const fs::path dir = freshDir("overwrite_inputs");
  const std::string obj = "mtllib quad.mtl\nv -1 0 -1\nv 1 0 -1\nv 1 0 1\nv -1 0 1\nusemtl grey\nf 1 2 3 4\n";
  const std::string mtl = "newmtl grey\nKd 0.5 0.5 0.5\n";
  std::ofstream(dir / "quad.obj") << obj;
  std::ofstream(dir / "quad.mtl") << mtl;
  const fs::path scene = writeScene(dir, R"({ "version": 1,
    "camera": { "eye": [0, 1, 4], "target": [0, 0, 0] },
    "image": { "width": 32, "height": 18 },
    "render": { "backend": "reference", "max_depth": 0 },
    "lights": [ { "type": "point", "position": [2, 4, 3] } ],
    "objects": [ { "type": "mesh", "file": "quad.obj" } ] }
)");
  std::ofstream(dir / "quad.json") << kTinyScene;  // a second scene, named like the mesh
  fs::create_directories(dir / "out");
  fs::create_directory_symlink(dir / "out", dir / "link");
  const std::vector<std::string> files = {"link", "out", "quad.json", "quad.mtl", "quad.obj", "scene.json"};
  const std::string render = "render " + q(scene) + " -o " + q(dir / "out" / "a.png") + " -q ";
  for (const std::string flag : {"--stats", "--trace"}) {
    // the mesh spelled differently, and the file assimp opens with it
    for (const fs::path& input : {dir / ".." / dir.filename() / "quad.obj", dir / "quad.mtl"}) {
      const ProcessResult r = tegel(render + flag + " " + q(input));
      EXPECT_EQ(r.exitCode, 2) << flag << " " << input << ": " << r.output;
      EXPECT_NE(r.output.find(flag + ": " + input.string() + " is the input file "), std::string::npos) << r.output;
      EXPECT_NE(r.output.find("it would be overwritten"), std::string::npos) << r.output;
    }
    // the second scene's per-scene output is the first scene's mesh
    ProcessResult r = tegel("render " + q(scene) + " " + q(dir / "quad.json") + " -o " +
                            q(dir / "out" / "{scene}.png") + " -q " + flag + " " + q(dir / "{scene}.obj"));
    EXPECT_EQ(r.exitCode, 2) << flag << ": " << r.output;
    EXPECT_NE(r.output.find(flag + ": " + (dir / "quad.obj").string() + " is the input file "), std::string::npos)
        << r.output;
    // the image through a symlinked folder
    r = tegel(render + flag + " " + q(dir / "link" / "a.png"));
    EXPECT_EQ(r.exitCode, 2) << flag << ": " << r.output;
    EXPECT_NE(r.output.find((dir / "link" / "a.png").string()), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("(" + flag + ")"), std::string::npos) << r.output;
    EXPECT_EQ(readAll(dir / "quad.obj"), obj) << flag;
    EXPECT_EQ(readAll(dir / "quad.mtl"), mtl) << flag;
    EXPECT_EQ(listDir(dir), files) << flag;
    EXPECT_TRUE(listDir(dir / "out").empty()) << flag;
  }
  fs::remove_all(dir);
}

// x + w of two large ints overflowed int, wrapped negative and passed the inside-the-image
// test: `--pixel 2147483647,2147483647` rendered an empty crop and exited 0. std::stoi also
// took " 1" and "+1". (In-process: CliRenderFlags::resolve is what every command uses.)
TEST(BadInput, CropOrPixelOutsideTheImageOrMalformedIsAnError) {
  const Scene scene = loadSceneFromString(kTinyScene, "tiny.json");
  auto errorOf = [&](const std::optional<std::string>& crop, const std::optional<std::string>& pixel) {
    CliRenderFlags f;
    f.crop = crop;
    f.pixel = pixel;
    try {
      (void)f.resolve(scene);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  struct Case {
    std::optional<std::string> crop, pixel;
    std::string message;
  };
  for (const Case& c : {Case{{}, "2147483647,2147483647", "--pixel: 2147483647,2147483647 is not inside the 32x18 image"},
                        Case{"2147483647,0,1,1", {}, "--crop: 2147483647,0,1,1 is not inside the 32x18 image"},
                        Case{"1,0,2147483647,1", {}, "--crop: 1,0,2147483647,1 is not inside the 32x18 image"},
                        Case{"0,17,1,2", {}, "--crop: 0,17,1,2 is not inside the 32x18 image"},
                        Case{" 1,2,3,4", {}, "--crop: ' 1,2,3,4' is not 4 comma-separated integers"},
                        Case{"+1,2,3,4", {}, "--crop: '+1,2,3,4' is not 4 comma-separated integers"},
                        Case{{}, "1,99999999999", "--pixel: '1,99999999999' is not 2 comma-separated integers"}})
    EXPECT_EQ(errorOf(c.crop, c.pixel), c.message);
  // the last pixel and a full-width crop are inside
  EXPECT_EQ(errorOf({}, "31,17"), "(no error)");
  EXPECT_EQ(errorOf("1,0,31,18", {}), "(no error)");
}

// A 100-byte image whose header claims 100000x100000 pixels made readImage allocate the
// whole buffer first: std::bad_alloc, "internal error", exit 1 (or 120 GB where memory is
// overcommitted). A truncated PPM gave "cannot read pixels: " with an empty reason.
TEST(BadInput, CompareImageWithAbsurdHeaderOrTruncatedExitsTwo) {
  const fs::path dir = freshDir("compare");
  Image img;
  img.width = 4;
  img.height = 2;
  img.rgb.assign(4 * 2 * 3, 0.5f);
  writeImage(dir / "ref.png", img);
  std::ofstream(dir / "huge.ppm", std::ios::binary) << "P6\n60000 60000\n255\n" << std::string(100, '\0');
  std::ofstream(dir / "short.ppm", std::ios::binary) << "P6\n4 2\n255\n" << std::string(5, '\0');
  ProcessResult r = tegel("compare " + q(dir / "ref.png") + " " + q(dir / "huge.ppm"));
  EXPECT_EQ(r.exitCode, 2) << r.output;
  EXPECT_NE(r.output.find("huge.ppm: cannot read image: its header says 60000x60000 pixels"), std::string::npos)
      << r.output;
  r = tegel("compare " + q(dir / "ref.png") + " " + q(dir / "short.ppm"));
  EXPECT_EQ(r.exitCode, 2) << r.output;
  EXPECT_NE(r.output.find("short.ppm: cannot read pixels: truncated or corrupt file"), std::string::npos) << r.output;
  fs::remove_all(dir);
}

// `compare A B --map A` used to overwrite the reference image with the error map.
TEST(BadInput, CompareMapNamingAnInputExitsTwoAndKeepsIt) {
  const fs::path dir = freshDir("map");
  Image img;
  img.width = 4;
  img.height = 2;
  img.rgb.assign(4 * 2 * 3, 0.25f);
  writeImage(dir / "ref.png", img);
  writeImage(dir / "test.png", img);
  const std::string before = readAll(dir / "ref.png");
  ProcessResult r = tegel("compare " + q(dir / "ref.png") + " " + q(dir / "test.png") + " --map " +
                          q(dir / "." / "ref.png"));
  EXPECT_EQ(r.exitCode, 2) << r.output;
  EXPECT_NE(r.output.find("--map: "), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("is the input image"), std::string::npos) << r.output;
  EXPECT_EQ(readAll(dir / "ref.png"), before);
  fs::create_directories(dir / "map.png");
  r = tegel("compare " + q(dir / "ref.png") + " " + q(dir / "test.png") + " --map " + q(dir / "map.png"));
  EXPECT_EQ(r.exitCode, 2) << r.output;
  EXPECT_NE(r.output.find("is a folder"), std::string::npos) << r.output;
  EXPECT_EQ(listDir(dir), (std::vector<std::string>{"map.png", "ref.png", "test.png"}));
  fs::remove_all(dir);
}

// An empty flag value was taken as "not given": `--stats "$STATS"` with STATS unset wrote
// no statistics and exited 0, `--frames ""` rendered every frame, `--map ""` no map.
TEST(BadInput, EmptyFlagValuesExitTwo) {
  const fs::path dir = freshDir("empty");
  const fs::path scene = writeScene(dir);
  const std::string render = "render " + q(scene) + " -o " + q(dir / "a.png") + " -q ";
  for (const std::string& c : {render + "--stats ''", render + "--frames ''", render + "--heatmap ''",
                               "compare " + q(scene) + " " + q(scene) + " --map ''",
                               "sweep " + q(scene) + " --out '' --no-plot"}) {
    const ProcessResult r = tegel(c);
    EXPECT_EQ(r.exitCode, 2) << c << ": " << r.output;
    EXPECT_NE(r.output.find(": must not be empty"), std::string::npos) << c << ": " << r.output;
    EXPECT_EQ(listDir(dir), std::vector<std::string>{"scene.json"}) << c;
  }
  fs::remove_all(dir);
}

// --tile 1 on a 16384x16384 image is 268M tiles: the tile grid and per-tile records alone
// were ~800 GB (1024x1024 at --tile 1: gigabytes, hundreds of times the frame). At most 2^20.
TEST(BadInput, TileCountAboveTheLimitIsAnError) {
  const Scene scene = loadSceneFromString(kTinyScene, "tiny.json");
  CliRenderFlags f;
  f.tile = 1;
  f.width = 16384;
  f.height = 16384;
  std::string msg;
  try {
    (void)f.resolve(scene);
  } catch (const InputError& e) {
    msg = e.what();
  }
  EXPECT_EQ(msg, "--tile: 1 cuts the 16384x16384 image into 268435456 tiles, more than 1048576 (use a larger tile)");
  f.width = f.height = 1024;  // exactly 2^20 tiles
  EXPECT_NO_THROW((void)f.resolve(scene));
  f.tile = 16;  // the default tile at the largest size
  f.width = f.height = 16384;
  EXPECT_NO_THROW((void)f.resolve(scene));
}

// checkWritable probes the folder with ".<name>.probe<pid>": one left behind (a process
// killed between create and unlink) must not make the folder look unwritable.
TEST(BadInput, CheckWritableToleratesALeftoverProbe) {
  const fs::path dir = freshDir("probe");
  std::ofstream(dir / (".x.png.probe" + std::to_string(::getpid()))) << "";
  EXPECT_NO_THROW(checkWritable(dir / "x.png"));
  EXPECT_THROW(checkWritable(dir / "missing" / "x.png"), InputError);
  fs::remove_all(dir);
}

// The rasterizer tessellates spheres (the ray tracers do not): 60 spheres at level 8 are 79M
// triangles, 1000 of them 1.3 billion (out of memory). Checked with the backend known.
TEST(BadInput, RasterSphereTessellationAboveTheTriangleLimitIsAnError) {
  std::string objects;
  for (int i = 0; i < 60; ++i)
    objects += std::string(i ? ", " : "") + R"({ "type": "sphere", "center": [0, 0, 0], "radius": 1, "tessellation": 8 })";
  const Scene scene = loadSceneFromString(R"({ "version": 1, "camera": { "eye": [0, 0, 5], "target": [0, 0, 0] },
    "objects": [ )" + objects + " ] }",
                                          "spheres.json");
  CliRenderFlags f;
  f.backend = "raster";
  std::string msg;
  try {
    (void)f.resolve(scene);
  } catch (const InputError& e) {
    msg = e.what();
  }
  EXPECT_NE(msg.find("spheres.json: the raster backend would tessellate its 60 spheres to 78643200 triangles"),
            std::string::npos)
      << msg;
  f.knobs["tessellation"] = 2;
  EXPECT_NO_THROW((void)f.resolve(scene));
  f.knobs.erase("tessellation");
  f.backend = "ray";
  EXPECT_NO_THROW((void)f.resolve(scene));
}

// A PNG written by hand, so the bytes in the file are known exactly (no writer's alpha
// convention in between): 8 bits, one row, colour type 4 (grey + alpha) or 6 (RGBA), one
// stored (uncompressed) zlib block, with the CRC-32 and Adler-32 the format requires.
std::string rowPng(uint8_t colourType, const std::vector<uint8_t>& samples) {
  auto crc32 = [](const std::string& d) {
    uint32_t c = 0xffffffffu;
    for (unsigned char b : d) {
      c ^= b;
      for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xedb88320u & (0u - (c & 1u)));
    }
    return c ^ 0xffffffffu;
  };
  auto be32 = [](uint32_t v) {
    return std::string{char(v >> 24), char(v >> 16), char(v >> 8), char(v)};
  };
  auto chunk = [&](const std::string& type, const std::string& data) {
    return be32(uint32_t(data.size())) + type + data + be32(crc32(type + data));
  };
  const uint32_t w = uint32_t(samples.size() / (colourType == 6 ? 4 : 2));
  std::string raw(1, '\0');  // filter type 0
  raw.append(samples.begin(), samples.end());
  uint32_t a = 1, b = 0;
  for (unsigned char c : raw) a = (a + c) % 65521, b = (b + a) % 65521;
  const uint16_t len = uint16_t(raw.size());
  std::string z = {char(0x78), char(0x01), char(0x01), char(len & 0xff), char(len >> 8), char(~len & 0xff),
                   char((~len >> 8) & 0xff)};
  z += raw + be32((b << 16) | a);
  std::string ihdr = be32(w) + be32(1);
  ihdr += std::string{char(8), char(colourType), char(0), char(0), char(0)};
  return std::string("\x89PNG\r\n\x1a\n", 8) + chunk("IHDR", ihdr) + chunk("IDAT", z) + chunk("IEND", "");
}

// A grey + alpha image (a mask, a greyscale render) was read with alpha as G and B: an
// opaque mid-grey pixel became (0.22, 1, 1), and compare against the same grey in RGB gave a
// max error of 0.78.
TEST(BadInput, GreyAlphaImageReadsAsGrey) {
  const fs::path dir = freshDir("greyalpha");
  std::ofstream(dir / "ga.png", std::ios::binary) << rowPng(4, {128, 255, 0, 255, 255, 255});
  const Image img = readImage(dir / "ga.png");
  ASSERT_EQ(img.width, 3);
  ASSERT_EQ(img.height, 1);
  for (int x = 0; x < 3; ++x)
    for (int c = 1; c < 3; ++c) EXPECT_EQ(img.at(x, 0)[c], img.at(x, 0)[0]) << x << "," << c;
  EXPECT_NEAR(img.at(0, 0)[0], srgbDecode(128.f / 255.f), 1e-6);
  EXPECT_EQ(img.at(1, 0)[0], 0.f);
  EXPECT_NEAR(img.at(2, 0)[0], 1.f, 1e-6);
  fs::remove_all(dir);
}

// PNG stores colour unassociated with alpha, and OIIO premultiplies it on read by default:
// a pixel (200, 100, 50) at alpha 0.5 read back as (100, 50, 25) (and at alpha 0 as
// black), so `tegel compare` of a render against an RGBA reference measured the reference's
// alpha, not its colour. The colour reads back as stored, for every alpha.
TEST(BadInput, RgbaImageReadsItsStoredColourNotPremultiplied) {
  const fs::path dir = freshDir("rgba");
  const std::vector<uint8_t> rgba = {200, 100, 50, 128, 255, 0, 128, 0, 10, 20, 30, 255, 255, 255, 255, 1};
  std::ofstream(dir / "rgba.png", std::ios::binary) << rowPng(6, rgba);
  const Image img = readImage(dir / "rgba.png");
  ASSERT_EQ(img.width, 4);
  ASSERT_EQ(img.height, 1);
  for (int x = 0; x < 4; ++x)
    for (int c = 0; c < 3; ++c)
      EXPECT_EQ(int(toSrgb8(img.at(x, 0)[c])), int(rgba[4 * x + c])) << "pixel " << x << " channel " << c;
  fs::remove_all(dir);
}

}  // namespace
}  // namespace tegel

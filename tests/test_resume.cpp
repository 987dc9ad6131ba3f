// `tegel render --resume` (cli/batch.h, docs/reliability.md): a batch SIGKILLed at random
// points and rerun ends with every frame bit-identical to an uninterrupted run and nothing
// else in the folder; damaged frames are rendered again; a changed scene is refused.
#include "cli_process.h"

#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <random>
#include <set>
#include <sstream>
#include <thread>

namespace fs = std::filesystem;
using tegel::testing::freshTempDir;
using tegel::testing::runTegelProcess;

namespace {

constexpr int kFrames = 40;

std::string animScene(double radius = 1.0) {
  std::ostringstream s;
  s << R"({"version":1,"camera":{"eye":[0,0,3],"target":[0,0,0],"up":[0,1,0],"fov_y":40},)"
    << R"("image":{"width":96,"height":72},"render":{"backend":"ray","spp":4,"max_depth":2},)"
    << R"("lights":[{"type":"point","position":[2,2,2],"intensity":1,"shadows":true}],)"
    << R"("materials":{"m":{"diffuse":[1,0.5,0.2],"reflect":0.3},"f":{"diffuse":[0.5,0.5,0.5]}},)"
    << R"("objects":[{"type":"sphere","center":[0,0,0],"radius":)" << radius << R"(,"material":"m"},)"
    << R"({"type":"quad","material":"f","corners":[[-5,-1,-5],[-5,-1,5],[5,-1,5],[5,-1,-5]]}],)"
    << R"("animation":{"frames":)" << kFrames
    << R"(,"keys":[{"frame":0,"eye":[0,0.5,3],"target":[0,0,0]},{"frame":39,"eye":[3,0.5,0],"target":[0,0,0]}]}})";
  return s.str();
}

std::string read(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}

size_t lines(const fs::path& p) {
  std::ifstream f(p);
  size_t n = 0;
  for (std::string l; std::getline(f, l);) ++n;
  return n;
}

// Starts `tegel render --resume` and SIGKILLs it once the manifest has `killAt` frame records
// (or after `delayUs` when killAt < 0). Returns whether it was killed (false: it finished).
bool renderAndKill(const fs::path& scene, const fs::path& out, const fs::path& manifest, int killAt, int delayUs) {
  const std::string bin = std::string(TEGEL_BINARY_DIR) + "/tegel";
  const std::string o = (out / "f_%04d.png").string();
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::execl(bin.c_str(), bin.c_str(), "render", "-q", scene.c_str(), "-o", o.c_str(), "--resume", "--threads", "2",
            static_cast<char*>(nullptr));
    ::_exit(127);
  }
  const auto start = std::chrono::steady_clock::now();
  int status = 0;
  for (;;) {
    if (::waitpid(pid, &status, WNOHANG) == pid) return false;
    const bool due = killAt >= 0 ? lines(manifest) >= size_t(killAt) + 1  // + the header line
                                 : std::chrono::steady_clock::now() - start > std::chrono::microseconds(delayUs);
    if (due) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, &status, 0);
      return WIFSIGNALED(status);
    }
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
}

}  // namespace

TEST(Resume, KilledAtRandomFramesThenCompletedIsBitIdentical) {
  const fs::path dir = freshTempDir("resume", "kill"), ref = dir / "ref", out = dir / "out";
  fs::create_directories(ref);
  fs::create_directories(out);
  const fs::path scene = dir / "anim.json";
  std::ofstream(scene) << animScene();
  auto r = runTegelProcess("render -q '" + scene.string() + "' -o '" + (ref / "f_%04d.png").string() + "'");
  ASSERT_EQ(r.exitCode, 0) << r.output;

  const fs::path manifest = out / ".f_#.png.tegel-resume";
  std::mt19937 rng(std::random_device{}());
  int kills = 0;
  // four kills once a random number of frames is recorded, two after a random delay (those
  // land anywhere: in the render, in a temporary's write, between the rename and the record)
  for (int round = 0; round < 6; ++round) {
    const int done = fs::exists(manifest) ? int(lines(manifest)) - 1 : 0;
    const int killAt = round < 4 ? done + 1 + int(rng() % 8) : -1;
    const bool killed = renderAndKill(scene, out, manifest, killAt, 20000 + int(rng() % 200000));
    kills += killed;
    SCOPED_TRACE("round " + std::to_string(round) + " killAt " + std::to_string(killAt));
  }
  EXPECT_GE(kills, 3);  // the test kills mid-run, not only finished runs
  r = runTegelProcess("render '" + scene.string() + "' -o '" + (out / "f_%04d.png").string() + "' --resume");
  ASSERT_EQ(r.exitCode, 0) << r.output;
  EXPECT_NE(r.output.find("frames of " + scene.string() + " already done"), std::string::npos) << r.output;

  std::set<std::string> names;
  for (const auto& e : fs::directory_iterator(out)) names.insert(e.path().filename().string());
  for (int f = 0; f < kFrames; ++f) {
    char name[32];
    std::snprintf(name, sizeof name, "f_%04d.png", f);
    ASSERT_TRUE(names.count(name)) << name;
    EXPECT_EQ(read(out / name), read(ref / name)) << name << " differs from the uninterrupted run";
    names.erase(name);
  }
  // nothing else: no temporary of a killed run, only the manifest
  EXPECT_EQ(names, (std::set<std::string>{".f_#.png.tegel-resume"}));
  fs::remove_all(dir);
}

TEST(Resume, DamagedFramesRenderedAgainChangedSceneRefused) {
  const fs::path dir = freshTempDir("resume", "damaged");
  const fs::path scene = dir / "anim.json";
  std::ofstream(scene) << animScene();
  const std::string cmd = "render -q '" + scene.string() + "' -o '" + (dir / "f_%04d.png").string() + "' --resume";
  auto r = runTegelProcess(cmd + " --threads 1");
  ASSERT_EQ(r.exitCode, 0) << r.output;
  const std::string f3 = read(dir / "f_0003.png"), f7 = read(dir / "f_0007.png"), f9 = read(dir / "f_0009.png");
  fs::remove(dir / "f_0003.png");                                     // missing
  std::ofstream(dir / "f_0007.png", std::ios::binary) << f7.substr(0, f7.size() / 2);  // truncated
  std::string changed = f9;
  changed[changed.size() / 2] ^= 1;
  std::ofstream(dir / "f_0009.png", std::ios::binary) << changed;  // same size, one bit changed
  const auto untouched = fs::last_write_time(dir / "f_0005.png");
  r = runTegelProcess("render '" + scene.string() + "' -o '" + (dir / "f_%04d.png").string() + "' --resume --threads 2");
  ASSERT_EQ(r.exitCode, 0) << r.output;
  EXPECT_NE(r.output.find("37 of 40 frames"), std::string::npos) << r.output;
  EXPECT_EQ(read(dir / "f_0003.png"), f3);
  EXPECT_EQ(read(dir / "f_0007.png"), f7);
  EXPECT_EQ(read(dir / "f_0009.png"), f9);
  EXPECT_EQ(fs::last_write_time(dir / "f_0005.png"), untouched);  // skipped, not rewritten

  // a changed scene, and a changed option, are refused before anything renders
  std::ofstream(scene) << animScene(1.1);
  r = runTegelProcess(cmd);
  EXPECT_EQ(r.exitCode, 2) << r.output;
  EXPECT_NE(r.output.find("records frames of another scene or options"), std::string::npos) << r.output;
  EXPECT_EQ(read(dir / "f_0003.png"), f3);
  std::ofstream(scene) << animScene();
  r = runTegelProcess(cmd + " --spp 2");
  EXPECT_EQ(r.exitCode, 2) << r.output;
  // --resume=force keeps the recorded frames; --threads and --tile are not part of the check
  r = runTegelProcess(cmd + " --tile 16 --threads 1");
  EXPECT_EQ(r.exitCode, 0) << r.output;
  std::ofstream(scene) << animScene(1.1);
  r = runTegelProcess("render '" + scene.string() + "' -o '" + (dir / "f_%04d.png").string() + "' --resume=force");
  EXPECT_EQ(r.exitCode, 0) << r.output;
  EXPECT_NE(r.output.find("nothing rendered"), std::string::npos) << r.output;
  r = runTegelProcess(cmd + "=bogus");
  EXPECT_EQ(r.exitCode, 2) << r.output;
  fs::remove_all(dir);
}

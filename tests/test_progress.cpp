// Progress reporting: the bar line's numbers, one line per frame when not on a terminal,
// nothing when quiet, and concurrent tileDone() calls lose no count.
#include "core/progress.h"

#include <gtest/gtest.h>

#include <thread>
#include <vector>

namespace tegel {
namespace {

std::string readBack(std::FILE* f) {
  std::fflush(f);
  std::rewind(f);
  std::string s;
  char buf[512];
  while (size_t n = std::fread(buf, 1, sizeof buf, f)) s.append(buf, n);
  return s;
}

TEST(Progress, BarLine) {
  const std::string l = formatProgress(50, 200, 2.0, 0, 1, 20);
  EXPECT_EQ(l.substr(0, 22), "[#####...............]");
  EXPECT_NE(l.find(" 25%"), std::string::npos) << l;
  EXPECT_NE(l.find("50/200 tiles"), std::string::npos) << l;
  EXPECT_NE(l.find("25 tiles/s"), std::string::npos) << l;
  EXPECT_NE(l.find("ETA 6.0 s"), std::string::npos) << l;  // 150 tiles left at 25/s
  EXPECT_EQ(l.find("frame"), std::string::npos) << l;
  const std::string a = formatProgress(30, 40, 3.0, 3, 4, 10);
  EXPECT_NE(a.find("frame 4/4"), std::string::npos) << a;
  EXPECT_NE(a.find("1.00 frames/s"), std::string::npos) << a;
}

TEST(Progress, Durations) {
  EXPECT_EQ(formatDuration(1.25), "1.2 s");
  EXPECT_EQ(formatDuration(125), "2 min 05 s");
  EXPECT_EQ(formatDuration(3720), "1 h 02 min");
  EXPECT_EQ(formatDuration(-1), "?");
}

TEST(Progress, OneLinePerFrameWhenNotATerminal) {
  std::FILE* f = std::tmpfile();
  ASSERT_NE(f, nullptr);
  {
    ProgressConfig c;
    c.terminal = false;
    Progress p(f, c);
    p.start(3, 4, "tegel render:");
    for (int frame = 0; frame < 3; ++frame) {
      for (int t = 0; t < 4; ++t) p.tileDone();
      p.frameDone(10 + frame, "o_" + std::to_string(10 + frame) + ".png", 0.5);
    }
    EXPECT_EQ(p.tilesDone(), 12);
    EXPECT_FALSE(p.barShown());
  }
  const std::string s = readBack(f);
  std::fclose(f);
  EXPECT_EQ(std::count(s.begin(), s.end(), '\n'), 3) << s;
  EXPECT_NE(s.find("frame 12 (3/3) o_12.png"), std::string::npos) << s;
  EXPECT_EQ(s.find('\r'), std::string::npos);
}

TEST(Progress, QuietWritesNothingAndBarWaitsForTheDelay) {
  std::FILE* f = std::tmpfile();
  ASSERT_NE(f, nullptr);
  {
    ProgressConfig c;
    c.quiet = true;
    c.terminal = true;
    Progress p(f, c);
    p.start(2, 10, "x");
    for (int t = 0; t < 20; ++t) p.tileDone();
    p.frameDone(0, "a.png", 0.1);
  }
  {
    ProgressConfig c;
    c.terminal = true;
    c.delaySeconds = 3600;  // a short render never shows the bar
    Progress p(f, c);
    p.start(1, 10, "x");
    for (int t = 0; t < 10; ++t) p.tileDone();
    p.frameDone(0, "a.png", 0.1);
  }
  EXPECT_EQ(readBack(f), "");
  std::fclose(f);
}

TEST(Progress, TerminalBarIsDrawnAndErased) {
  std::FILE* f = std::tmpfile();
  ASSERT_NE(f, nullptr);
  ProgressConfig c;
  c.terminal = true;
  c.delaySeconds = 0;
  c.intervalSeconds = 0;
  Progress p(f, c);
  p.start(1, 8, "tegel render:");
  std::vector<std::thread> workers;
  for (int w = 0; w < 4; ++w)
    workers.emplace_back([&p] {
      for (int t = 0; t < 2; ++t) p.tileDone();
    });
  for (auto& w : workers) w.join();
  EXPECT_EQ(p.tilesDone(), 8);
  EXPECT_TRUE(p.barShown());
  p.finish();
  const std::string s = readBack(f);
  std::fclose(f);
  EXPECT_NE(s.find("\rtegel render: ["), std::string::npos) << s;
  EXPECT_NE(s.find("/8 tiles"), std::string::npos) << s;
  EXPECT_EQ(s.substr(s.size() - 4), "\r\x1b[K");
  EXPECT_EQ(s.find('\n'), std::string::npos);
}

}  // namespace
}  // namespace tegel

// Resource limits of `tegel render` (docs/reliability.md): a render that cannot fit in the
// machine's memory is refused before anything is allocated, with the estimate (exit 2).
#include "cli_process.h"

#include <gtest/gtest.h>

#include <cstdlib>

namespace fs = std::filesystem;
using tegel::testing::freshTempDir;
using tegel::testing::runTegelProcess;

// TEGEL_MEMORY_LIMIT models a machine of 1 GiB: the largest image (16384x16384, 64 B a pixel
// at the peak: 16 GiB) with spp 4096 is refused up front, a small one is not.
TEST(Limits, RenderLargerThanMemoryRefusedWithTheEstimate) {
  const fs::path dir = freshTempDir("limits", "memory");
  const std::string scene = std::string(TEGEL_SOURCE_DIR) + "/scenes/quick.json";
  ::setenv("TEGEL_MEMORY_LIMIT", "1G", 1);
  auto r = runTegelProcess("render '" + scene + "' -o '" + (dir / "big.png").string() +
                           "' --width 16384 --height 16384 --spp 4096");
  EXPECT_EQ(r.exitCode, 2) << r.output;
  EXPECT_NE(r.output.find("quick.json: the render would need about 16.1 GiB of memory (16384x16384 pixels: 16.0 GiB"),
            std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("more than the 1.0 GiB available"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "big.png"));
  r = runTegelProcess("render -q '" + scene + "' -o '" + (dir / "small.png").string() + "' --width 64 --height 48");
  EXPECT_EQ(r.exitCode, 0) << r.output;
  ::unsetenv("TEGEL_MEMORY_LIMIT");
  fs::remove_all(dir);
}

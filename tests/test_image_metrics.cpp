// Tests for core/image_metrics: LDR-FLIP against the official FLIP's values on the tree
// pair (tests/data/flip, see CREDITS.md there), symmetry and identity, the magma map, and
// PSNR / MRE / max error / diff2 on synthetic images with known answers.
#include "core/image_metrics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

namespace tegel {
namespace {

const std::filesystem::path kData = std::filesystem::path(TEGEL_SOURCE_DIR) / "tests/data/flip";

Image constantImage(int w, int h, float r, float g, float b) {
  Image img;
  img.width = w;
  img.height = h;
  img.rgb.resize(size_t(w) * h * 3);
  for (size_t i = 0; i < size_t(w) * h; ++i) {
    img.rgb[3 * i] = r; img.rgb[3 * i + 1] = g; img.rgb[3 * i + 2] = b;
  }
  return img;
}

// Linear value whose sRGB 8-bit encoding is exactly `level`.
float linearOfLevel(int level) { return srgbDecode(float(level) / 255.0f); }

class TreePair : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    ref_ = new Image(readImage(kData / "nv-flip-rs_tree-ref.png"));
    test_ = new Image(readImage(kData / "nv-flip-rs_tree-test.png"));
    flip_ = new FlipResult(computeFlip(*ref_, *test_, 67.0));
  }
  static void TearDownTestSuite() {
    delete ref_; delete test_; delete flip_;
  }
  static Image* ref_;
  static Image* test_;
  static FlipResult* flip_;
};
Image* TreePair::ref_ = nullptr;
Image* TreePair::test_ = nullptr;
FlipResult* TreePair::flip_ = nullptr;

// Expected values: gfx-rs/nv-flip-rs end_to_end test (pulled from the FLIP tool at PPD 67.0),
// confirmed with NVlabs/flip v1.6 (tests/data/flip/CREDITS.md).
TEST_F(TreePair, PooledValuesMatchOfficialFlip) {
  ASSERT_EQ(flip_->width, 640);
  ASSERT_EQ(flip_->height, 960);
  std::cout << "mean " << flip_->mean << ", weighted quartiles " << flip_->weightedQ1 << " / "
            << flip_->weightedMedian << " / " << flip_->weightedQ3 << ", min " << flip_->minimum
            << ", max " << flip_->maximum << "\n";
  EXPECT_NEAR(flip_->mean, 0.133285, 1e-4);
  EXPECT_NEAR(flip_->mean, 0.1332863, 1e-5);  // the official map's mean with a double sum
  EXPECT_NEAR(flip_->weightedQ1, 0.184924, 1e-4);
  EXPECT_NEAR(flip_->weightedMedian, 0.333241, 1e-4);
  EXPECT_NEAR(flip_->weightedQ3, 0.503441, 1e-4);
  EXPECT_NEAR(flip_->minimum, 0.0, 1e-4);
  EXPECT_NEAR(flip_->maximum, 0.983044, 1e-4);
}

// The official float map (PFM; OpenImageIO returns its rows top first).
TEST_F(TreePair, PerPixelMatchesOfficialMap) {
  const Image official = readImage(kData / "generated_tree_ldrflip_ppd67.0_v1.6.pfm");
  ASSERT_EQ(official.width, 640);
  ASSERT_EQ(official.height, 960);
  double maxDiff = 0;
  size_t above1e3 = 0;
  for (int y = 0; y < official.height; ++y)
    for (int x = 0; x < official.width; ++x) {
      const double d = std::abs(double(flip_->map[size_t(y) * 640 + x]) - official.at(x, y)[0]);
      maxDiff = std::max(maxDiff, d);
      above1e3 += d > 1e-3;
    }
  std::cout << "max |ours - official| = " << maxDiff << ", pixels above 1e-3: " << above1e3 << "\n";
  EXPECT_LT(maxDiff, 5e-4);
}

// The magma PNG against the FLIP tool's own map: within 3 levels per channel (as
// nv-flip-rs asserts), and nearly every pixel exact.
TEST_F(TreePair, MagmaMapMatchesToolOutput) {
  const Image cli = readImage(kData / "nv-flip-rs_tree-comparison-cli.png");
  const std::vector<uint8_t> ours = flipMagma(*flip_);
  ASSERT_EQ(ours.size(), cli.rgb.size());
  int worst = 0;
  size_t differing = 0;
  for (size_t i = 0; i < ours.size(); i += 3) {
    int d = 0;
    for (int c = 0; c < 3; ++c)
      d = std::max(d, std::abs(int(ours[i + c]) - int(std::lround(srgbEncode(cli.rgb[i + c]) * 255.0f))));
    worst = std::max(worst, d);
    differing += d > 0;
  }
  std::cout << "magma pixels differing from the tool: " << differing << ", worst " << worst << " levels\n";
  EXPECT_LE(worst, 3);
  EXPECT_LT(differing, ours.size() / 3 / 1000);
}

TEST_F(TreePair, WeightedPercentileHelperAgreesWithThePooledValues) {
  EXPECT_EQ(flipWeightedPercentile(flip_->map, 0.5), flip_->weightedMedian);
  EXPECT_EQ(flipWeightedPercentile(flip_->map, 0.25), flip_->weightedQ1);
  EXPECT_EQ(flipWeightedPercentile(flip_->map, 1.0), flip_->maximum);
}

TEST_F(TreePair, Symmetric) {
  const FlipResult swapped = computeFlip(*test_, *ref_, 67.0);
  EXPECT_NEAR(swapped.mean, flip_->mean, 1e-6);
  EXPECT_NEAR(swapped.maximum, flip_->maximum, 1e-6);
}

TEST_F(TreePair, OtherViewingDistances) {
  // NVlabs/flip v1.6 (tests/data/flip/CREDITS.md): ppd 30 -> 0.153698, ppd 100 -> 0.119002,
  // the tool default 67.0206 -> 0.1332773 (double sum).
  EXPECT_NEAR(computeFlip(*ref_, *test_, 30.0).mean, 0.153698, 1e-4);
  EXPECT_NEAR(computeFlip(*ref_, *test_, 100.0).mean, 0.119002, 1e-4);
  EXPECT_NEAR(computeFlip(*ref_, *test_).mean, 0.1332773, 1e-4);
  EXPECT_NEAR(kFlipDefaultPpd, 67.0206, 1e-4);
}

TEST_F(TreePair, ImageAgainstItselfIsZero) {
  const FlipResult same = computeFlip(*ref_, *ref_, 67.0);
  EXPECT_EQ(same.mean, 0.0);
  EXPECT_EQ(same.maximum, 0.0);
  const SimpleMetrics s = computeSimpleMetrics(*ref_, *ref_);
  EXPECT_TRUE(std::isinf(s.psnr));
  EXPECT_EQ(s.mre, 0.0);
  EXPECT_EQ(s.maxError, 0.0);
  EXPECT_EQ(s.diff2, 0.0);
}

TEST(ImageMetrics, FlipOfBlackAgainstWhiteIsLarge) {
  const Image black = constantImage(32, 32, 0, 0, 0), white = constantImage(32, 32, 1, 1, 1);
  const FlipResult f = computeFlip(black, white);
  // flat images have no features: FLIP is the remapped colour difference, the same everywhere
  EXPECT_GT(f.mean, 0.9);
  EXPECT_LE(f.maximum, 1.0);
  EXPECT_NEAR(f.minimum, f.maximum, 1e-6);
}

TEST(ImageMetrics, FlipRejectsSizeMismatch) {
  EXPECT_THROW(computeFlip(constantImage(4, 4, 0, 0, 0), constantImage(4, 5, 0, 0, 0)), InputError);
  EXPECT_THROW(computeSimpleMetrics(constantImage(4, 4, 0, 0, 0), constantImage(5, 4, 0, 0, 0)), InputError);
}

TEST(ImageMetrics, PsnrOnEightBitValues) {
  // every channel of every pixel differs by 10 levels: MSE = 100, PSNR = 10 log10(255^2/100)
  const Image a = constantImage(16, 8, linearOfLevel(100), linearOfLevel(50), linearOfLevel(200));
  const Image b = constantImage(16, 8, linearOfLevel(110), linearOfLevel(60), linearOfLevel(210));
  const SimpleMetrics m = computeSimpleMetrics(a, b);
  EXPECT_NEAR(m.psnr, 10.0 * std::log10(255.0 * 255.0 / 100.0), 1e-3);
  EXPECT_EQ(m.diff2, 1.0);
}

TEST(ImageMetrics, Diff2CountsPixelsNotChannels) {
  Image a = constantImage(10, 10, linearOfLevel(128), linearOfLevel(128), linearOfLevel(128));
  Image b = a;
  // pixel 0: all channels +3 (counts once); pixel 1: +2 in one channel (does not count);
  // pixel 2: +3 in blue only (counts)
  for (int c = 0; c < 3; ++c) b.at(0, 0)[c] = linearOfLevel(131);
  b.at(1, 0)[0] = linearOfLevel(130);
  b.at(2, 0)[2] = linearOfLevel(131);
  const SimpleMetrics m = computeSimpleMetrics(a, b);
  EXPECT_EQ(m.diff2Pixels, 2u);
  EXPECT_DOUBLE_EQ(m.diff2, 0.02);
  // MSE = (3*9 + 4 + 9) / 300 levels^2
  EXPECT_NEAR(m.psnr, 10.0 * std::log10(255.0 * 255.0 / (40.0 / 300.0)), 1e-3);
}

TEST(ImageMetrics, MeanRelativeAndMaxError) {
  // reference 0.5, test 0.6 everywhere: relative error 0.1 / 0.51; max error 0.1
  const Image a = constantImage(8, 8, 0.5f, 0.5f, 0.5f), b = constantImage(8, 8, 0.6f, 0.6f, 0.6f);
  const SimpleMetrics m = computeSimpleMetrics(a, b);
  EXPECT_NEAR(m.mre, 0.1 / 0.51, 1e-6);
  EXPECT_NEAR(m.maxError, 0.1, 1e-6);
  // values above 1 are clamped first: 1.0 vs 3.0 is no error on the display
  const SimpleMetrics c = computeSimpleMetrics(constantImage(4, 4, 1, 1, 1), constantImage(4, 4, 3, 3, 3));
  EXPECT_EQ(c.maxError, 0.0);
  EXPECT_EQ(c.mre, 0.0);
}

TEST(ImageMetrics, MagmaEnds) {
  // matplotlib magma: first entry (0.001462, 0.000466, 0.013866), last (0.987053, 0.991438, 0.749504)
  EXPECT_EQ(magma(0.0f), (std::array<uint8_t, 3>{0, 0, 4}));
  EXPECT_EQ(magma(1.0f), (std::array<uint8_t, 3>{252, 253, 191}));
  EXPECT_EQ(magma(2.0f), magma(1.0f));
}

}  // namespace
}  // namespace tegel

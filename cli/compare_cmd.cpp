// `tegel compare REFERENCE TEST [--metric flip|psnr|mre|max|diff2|all] [--map MAP.png]
// [--ppd P] [--json]`: error metrics of TEST against REFERENCE (core/image_metrics.h says
// exactly what each one measures). Any format readImage reads; 8-bit files are sRGB-decoded.
// Exit 0 ok, 2 missing/unreadable file, size mismatch or bad flag.
#include "commands.h"
#include "options.h"

#include "core/image_metrics.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>

namespace tegel {
namespace {

struct CompareArgs {
  std::vector<std::string> images;
  std::string metric = "all";
  std::string mapPath;
  double ppd = kFlipDefaultPpd;
  bool json = false;
};

// JSON has no infinity: PSNR of equal images is written as null.
nlohmann::json finiteOrNull(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

int runCompare(const CompareArgs& a) {
  if (a.images.size() != 2) throw InputError("compare: exactly two images expected (REFERENCE TEST)");
  static const std::vector<std::string> kMetrics = {"flip", "psnr", "mre", "max", "diff2", "off", "all"};
  if (std::find(kMetrics.begin(), kMetrics.end(), a.metric) == kMetrics.end())
    throw InputError("--metric: unknown value '" + a.metric + "' (flip, psnr, mre, max, diff2, off, all)");
  if (!(a.ppd > 0 && a.ppd < 1e4)) throw InputError("--ppd: must be in (0, 10000)");
  if (!a.mapPath.empty()) {
    checkOutputPath(a.mapPath);
    std::error_code ec;
    for (const std::string& img : a.images)
      if (std::filesystem::equivalent(a.mapPath, img, ec))
        throw InputError("--map: " + a.mapPath + " is the input image " + img + " (it would be overwritten)");
  }
  const Image ref = readImage(a.images[0]);
  const Image test = readImage(a.images[1]);
  const std::string where = a.images[0] + " vs " + a.images[1];
  const bool all = a.metric == "all";
  const bool wantFlip = all || a.metric == "flip" || !a.mapPath.empty();

  nlohmann::json out = nlohmann::json::object();
  out["reference"] = a.images[0];
  out["test"] = a.images[1];
  out["width"] = ref.width;
  out["height"] = ref.height;
  FlipResult flip;
  if (wantFlip) {
    flip = computeFlip(ref, test, a.ppd, where);
    if (all || a.metric == "flip") {
      out["flip"] = {{"mean", flip.mean}, {"weighted_q1", flip.weightedQ1},
                     {"weighted_median", flip.weightedMedian}, {"weighted_q3", flip.weightedQ3},
                     {"min", flip.minimum}, {"max", flip.maximum}, {"ppd", a.ppd}};
    }
  }
  const SimpleMetrics s = computeSimpleMetrics(ref, test, where);
  if (all || a.metric == "psnr") out["psnr_db"] = finiteOrNull(s.psnr);
  if (all || a.metric == "mre") out["mre"] = s.mre;
  if (all || a.metric == "max") out["max_error"] = s.maxError;
  if (all || a.metric == "diff2") {
    out["diff2_fraction"] = s.diff2;
    out["diff2_pixels"] = s.diff2Pixels;
  }
  if (all || a.metric == "off") {
    out["off_fraction"] = s.off;
    out["off_pixels"] = s.offPixels;
  }
  if (!a.mapPath.empty()) {
    writeFlipMap(a.mapPath, flip);
    out["map"] = a.mapPath;
  }

  if (a.json) {
    std::cout << out.dump(2) << "\n";
    return 0;
  }
  char line[256];
  if (out.contains("flip")) {
    std::snprintf(line, sizeof line,
                  "flip      %.6f   mean LDR-FLIP at %.4f ppd (weighted quartiles %.6f / %.6f / %.6f, max %.6f)\n",
                  flip.mean, a.ppd, flip.weightedQ1, flip.weightedMedian, flip.weightedQ3, flip.maximum);
    std::cout << line;
  }
  if (out.contains("psnr_db")) {
    std::snprintf(line, sizeof line, "psnr      %.4f dB   on sRGB 8-bit values\n", s.psnr);
    std::cout << line;
  }
  if (out.contains("mre")) {
    std::snprintf(line, sizeof line, "mre       %.6f   mean |t-r|/(r+0.01), linear, clamped to [0,1]\n", s.mre);
    std::cout << line;
  }
  if (out.contains("max_error")) {
    std::snprintf(line, sizeof line, "max       %.6f   largest channel difference, linear\n", s.maxError);
    std::cout << line;
  }
  if (out.contains("diff2_fraction")) {
    std::snprintf(line, sizeof line, "diff2     %.6f   fraction of pixels with an 8-bit channel off by > 2 (%zu of %d)\n",
                  s.diff2, s.diff2Pixels, ref.width * ref.height);
    std::cout << line;
  }
  if (out.contains("off_fraction")) {
    std::snprintf(line, sizeof line, "off       %.6f   fraction of pixels with a linear channel off by > %.2f (%zu of %d)\n",
                  s.off, kOffThreshold, s.offPixels, ref.width * ref.height);
    std::cout << line;
  }
  if (!a.mapPath.empty()) std::cout << "map       " << a.mapPath << "\n";
  return 0;
}

}  // namespace

// Shown under `tegel compare --help` (docs/accuracy.md says the same).
const char* const kCompareFormatsNote =
    "Compare EXR with EXR: an 8-bit PNG or JPEG holds its sRGB rounding, so the same render "
    "saved as .exr and as .png compares at a mean FLIP of about 0.01 (0.009 to 0.011 on the "
    "bundled scenes) from the 8-bit rounding alone. Write both images as .exr (linear float) to "
    "see the renderers' difference only.";

void registerCompareCommand(CLI::App& app, int& exitCode) {
  auto args = std::make_shared<CompareArgs>();
  auto* cmd = app.add_subcommand("compare", "error metrics of a test image against a reference (FLIP, PSNR, ...)");
  cmd->add_option("images", args->images, "REFERENCE TEST (png, exr, tif, pfm, ...)")->required()->check(nonEmpty());
  cmd->add_option("--metric", args->metric, "flip | psnr | mre | max | diff2 | off (pixels with a channel off by > 0.05) | all (default all)")->check(nonEmpty());
  cmd->add_option("--map", args->mapPath, "write the FLIP error map as a magma-coloured PNG")->check(nonEmpty());
  cmd->add_option("--ppd", args->ppd, "FLIP pixels per degree (default 67.0206: 0.7 m from a 0.7 m wide 4K screen)");
  cmd->add_flag("--json", args->json, "print the metrics as one JSON object");
  cmd->footer(kCompareFormatsNote);
  cmd->callback([args, &exitCode] { exitCode = runGuarded("compare", [&] { return runCompare(*args); }); });
}

}  // namespace tegel

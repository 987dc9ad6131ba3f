// The engine behind `tegel sweep`: what accuracy costs in time. Each point of the sweep is
// a set of real `tegel render` options (CliRenderFlags overrides of the scene's settings);
// it is prepared N times (median prepare time) and, after an untimed warm-up frame,
// rendered N times (median render time; the reps go round-robin over the points so that
// load from other processes spreads evenly), and compared with a ground
// truth from the reference backend (core/image_metrics.h: mean LDR-FLIP, PSNR, MRE, max
// error, diff>2). Outputs in the sweep folder: results.csv, results.json, results.md,
// maps/<point>.png (FLIP maps) and plot.png (scripts/plot_sweep.py, matplotlib).
//
// Axes (render knobs; each value is the `tegel render` flag of the same name):
//   backend (every registered backend), shading (flat|gouraud|phong), specular (phong|blinn),
//   spp, max_depth, min_weight, then every backend knob with axis values in the registry
//   (cli/backends.h: tessellation for raster, sah_bins for ray), math (exact|fast), tile.
// One axis at a time around the base settings (the scene's, with the sweep's own render
// flags applied), or with grid = true the cross product of the given axes. In the
// one-axis mode an axis that only acts in some backends (a backend's knob; a core option
// that some backends ignore, BackendEntry::ignores: math in the reference, max_depth and
// min_weight in the rasterizer) is swept on the first such backend when the base backend
// ignores it; the point's settings say so.
#pragma once

#include "options.h"

#include "core/image_metrics.h"

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

namespace tegel {

struct SweepAxis {
  std::string name;                 // canonical name (max_depth, not max-depth)
  std::vector<std::string> values;  // as given, validated against the flag's parser
};

// Every axis, in the order of the default sweep.
const std::vector<std::string>& sweepAxisNames();
// The values swept when an axis is named without values or when no axis is given.
std::vector<std::string> defaultAxisValues(const std::string& axis);
// Parses "NAME=V1,V2,..." (or just "NAME" for the defaults). InputError names --axis.
SweepAxis parseAxisSpec(const std::string& spec);
// Sets the render flag of `axis` to `value` (InputError on a malformed number).
void applyAxisValue(CliRenderFlags& flags, const std::string& axis, const std::string& value);

struct SweepConfig {
  std::filesystem::path scene, out;
  CliRenderFlags base;              // render flags given to the sweep itself
  std::vector<SweepAxis> axes;      // empty: every axis with its default values
  bool grid = false;
  int reps = 3;
  int truthSpp = 256, truthDepth = 16;
  double ppd = kFlipDefaultPpd;
  bool plot = true;                 // run scripts/plot_sweep.py
  bool maps = true;                 // write the FLIP map of every point
  bool saveImages = false;          // also write each point's render as PNG (images/)
  bool quiet = false;
};

struct SweepPoint {
  std::string series;  // the axis (one-axis mode) or the fixed axes' values (grid)
  std::string label;   // the varied value, e.g. "spp=4"
  std::vector<std::pair<std::string, std::string>> settings;  // axis=value pairs applied
  std::string note;    // e.g. "on raster (tessellation has no effect in ray)"
  bool base = false;   // the base settings (the "base" row, or an axis point with their options)
  RenderOptions opt;
  bool skipped = false;
  std::string skipReason;
  int reps = 0;
  double prepareSeconds = 0, renderSeconds = 0, totalSeconds = 0;  // medians
  double renderMinSeconds = 0;  // fastest rep (less sensitive to a busy machine)
  ImageMetrics metrics;
  bool pareto = false;
  std::string mapFile;  // relative to the sweep folder
  std::vector<std::string> dropped;  // effects the backend did not simulate
};

struct SweepResult {
  std::string scene;
  int width = 0, height = 0, threads = 0;
  std::string truthFile;           // relative to the sweep folder
  std::string truthSettings;       // human-readable
  double truthSeconds = -1;        // render time of the truth (-1: loaded from the cache)
  double loadStart = -1, loadEnd = -1;  // 1-minute load average (/proc/loadavg) around the sweep
  RenderOptions baseOptions;
  std::vector<SweepPoint> points;  // measured and skipped, in sweep order
};

// Pareto front of (time, error) pairs, both minimised: true where no other point is at
// least as good in both and better in one.
std::vector<bool> paretoFront(const std::vector<std::pair<double, double>>& timeError);

// Runs the whole sweep and writes its outputs. InputError on bad axes, values or scene.
SweepResult runSweep(const SweepConfig& config);

}  // namespace tegel

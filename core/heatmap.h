// Cost heatmaps (`tegel render --heatmap HEAT.png`): per-tile render time or per-pixel work
// (Framebuffer::cost: rays traced or traversal steps, as the backend defines it) as a
// colour map with the same size as the frame, and a legend drawn into the image.
//
// Conventions: the colour map is Turbo (Mikhailov 2019, "Turbo, An Improved Rainbow
// Colormap for Visualization", Google AI blog; polynomial fit by Ruofei Du), whose output
// is display-encoded (sRGB) 8-bit. Scales (HeatmapScale): linear from 0 to the maximum
// (default: colours are proportional to cost within one image; each legend states its own
// maximum), p95 (linear up to the 95th percentile, slower tiles saturate: for a loaded
// machine where a preempted worker makes one tile an outlier), log (from the smallest
// non-zero value to the maximum: structure across several orders of magnitude).
// The legend is a strip along the bottom edge: the lowest and highest value
// and the unit ("ms" per tile, or the cost unit) beside a gradient bar; text uses a
// built-in 3x5 pixel font scaled by an integer factor, so no font files are needed.
// In tile mode each tile is filled with its colour, outlined, tinted by the rendered
// image's luminance (so the scene stays recognisable) and, where it fits, labelled with
// its time in ms.
#pragma once

#include "files.h"
#include "framebuffer.h"
#include "scheduler.h"

#include <array>
#include <filesystem>
#include <string>
#include <vector>

namespace tegel {

// Tile: wall time per tile (the scheduler's records); TileCpu: the worker thread's CPU time
// per tile (immune to preemption by other processes on a shared machine); Cost: per pixel.
enum class HeatmapMode : uint8_t { Tile, TileCpu, Cost };
HeatmapMode parseHeatmapMode(const std::string& s, const std::string& where);
const char* toString(HeatmapMode m);
enum class HeatmapScale : uint8_t { Linear, P95, Log };
HeatmapScale parseHeatmapScale(const std::string& s, const std::string& where);
const char* toString(HeatmapScale s);

struct HeatmapImage {
  int width = 0, height = 0;
  std::vector<uint8_t> rgb;  // 3 * width * height, sRGB 8-bit
  double minValue = 0;   // the value drawn in the bottom colour
  double scaleMax = 0;   // the value drawn in the top colour (< maxValue: slower ones saturate)
  double maxValue = 0;   // the largest value in the data
  HeatmapScale scale = HeatmapScale::Linear;
  std::string unit;
  uint8_t* at(int x, int y) { return &rgb[3 * (size_t(y) * width + x)]; }
  const uint8_t* at(int x, int y) const { return &rgb[3 * (size_t(y) * width + x)]; }
};

struct HeatmapOptions {
  bool legend = true;       // legend strip along the bottom edge
  bool tileLabels = true;   // tile mode: the ms value inside each tile where it fits
  bool underlay = true;     // tile mode: tint by the rendered image's luminance
  HeatmapScale scale = HeatmapScale::Linear;
  std::string tileUnit = "ms/tile";  // legend unit in tile modes
};

// Turbo colour for t in [0, 1] (clamped), 8-bit display values.
std::array<uint8_t, 3> turboColor(double t);

// Per-tile time in milliseconds. `frame` (may be null) supplies the luminance underlay and
// must have the given size.
HeatmapImage makeTileHeatmap(int width, int height, const std::vector<TileRecord>& tiles,
                             const Framebuffer* frame = nullptr, const HeatmapOptions& opt = {});
// Per-pixel cost from fb.cost, in `unit` (e.g. "rays"). InputError when the backend left the
// cost channel empty (all zero), naming `where`.
HeatmapImage makeCostHeatmap(const Framebuffer& fb, const std::string& unit, const std::string& where,
                             const HeatmapOptions& opt = {});

// Text in the built-in 3x5 font (digits, A-Z case-insensitive, space . - : / % ( ) = +;
// other characters draw as a box). Each glyph cell is 4x6 units of `scale` pixels.
int textWidth(const std::string& s, int scale);
void drawText(HeatmapImage& img, int x, int y, const std::string& s, int scale,
              std::array<uint8_t, 3> color);
// Short number for labels: 3 significant digits, k/M suffixes for large counts.
std::string formatValue(double v);

// Writes the heatmap (atomically, through image IO; with `staged`, at staged->commit()).
void writeHeatmap(const std::filesystem::path& p, const HeatmapImage& img, StagedOutputs* staged = nullptr);

}  // namespace tegel

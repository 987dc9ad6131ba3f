#include "heatmap.h"

#include "image_io.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>

namespace tegel {

HeatmapMode parseHeatmapMode(const std::string& s, const std::string& where) {
  if (s == "tile") return HeatmapMode::Tile;
  if (s == "tile-cpu") return HeatmapMode::TileCpu;
  if (s == "cost") return HeatmapMode::Cost;
  throw InputError(where + ": unknown heatmap mode '" + s + "' (tile, tile-cpu, cost)");
}

const char* toString(HeatmapMode m) {
  return m == HeatmapMode::Tile ? "tile" : m == HeatmapMode::TileCpu ? "tile-cpu" : "cost";
}

HeatmapScale parseHeatmapScale(const std::string& s, const std::string& where) {
  if (s == "linear") return HeatmapScale::Linear;
  if (s == "p95") return HeatmapScale::P95;
  if (s == "log") return HeatmapScale::Log;
  throw InputError(where + ": unknown heatmap scale '" + s + "' (linear, p95, log)");
}

const char* toString(HeatmapScale s) {
  return s == HeatmapScale::Linear ? "linear" : s == HeatmapScale::P95 ? "p95" : "log";
}

std::array<uint8_t, 3> turboColor(double t) {
  // Polynomial fit of Turbo (Ruofei Du, Google, Apache-2.0), a degree-5 polynomial per channel.
  t = std::clamp(std::isfinite(t) ? t : 0.0, 0.0, 1.0);
  const double t2 = t * t, t3 = t2 * t, t4 = t2 * t2, t5 = t4 * t;
  const double r = 0.13572138 + 4.61539260 * t - 42.66032258 * t2 + 132.13108234 * t3 -
                   152.94239396 * t4 + 59.28637943 * t5;
  const double g = 0.09140261 + 2.19418839 * t + 4.84296658 * t2 - 14.18503333 * t3 +
                   4.27729857 * t4 + 2.82956604 * t5;
  const double b = 0.10667330 + 12.64194608 * t - 60.58204836 * t2 + 110.36276771 * t3 -
                   89.90310912 * t4 + 27.34824973 * t5;
  auto q = [](double v) { return uint8_t(std::lround(std::clamp(v, 0.0, 1.0) * 255.0)); };
  return {q(r), q(g), q(b)};
}

namespace {

// 3x5 glyphs, one byte per row, bit 2 = left column.
struct Glyph {
  char c;
  uint8_t rows[5];
};
constexpr Glyph kFont[] = {
    {'0', {7, 5, 5, 5, 7}}, {'1', {2, 6, 2, 2, 7}}, {'2', {7, 1, 7, 4, 7}}, {'3', {7, 1, 7, 1, 7}},
    {'4', {5, 5, 7, 1, 1}}, {'5', {7, 4, 7, 1, 7}}, {'6', {7, 4, 7, 5, 7}}, {'7', {7, 1, 1, 1, 1}},
    {'8', {7, 5, 7, 5, 7}}, {'9', {7, 5, 7, 1, 7}}, {'.', {0, 0, 0, 0, 2}}, {'-', {0, 0, 7, 0, 0}},
    {':', {0, 2, 0, 2, 0}}, {'/', {1, 1, 2, 4, 4}}, {' ', {0, 0, 0, 0, 0}}, {'%', {5, 1, 2, 4, 5}},
    {'(', {1, 2, 2, 2, 1}}, {')', {4, 2, 2, 2, 4}}, {'=', {0, 7, 0, 7, 0}}, {'+', {0, 2, 7, 2, 0}},
    {'A', {2, 5, 7, 5, 5}}, {'B', {6, 5, 6, 5, 6}}, {'C', {3, 4, 4, 4, 3}}, {'D', {6, 5, 5, 5, 6}},
    {'E', {7, 4, 6, 4, 7}}, {'F', {7, 4, 6, 4, 4}}, {'G', {3, 4, 5, 5, 3}}, {'H', {5, 5, 7, 5, 5}},
    {'I', {7, 2, 2, 2, 7}}, {'J', {1, 1, 1, 5, 2}}, {'K', {5, 5, 6, 5, 5}}, {'L', {4, 4, 4, 4, 7}},
    {'M', {5, 7, 7, 5, 5}}, {'N', {6, 5, 5, 5, 5}}, {'O', {2, 5, 5, 5, 2}}, {'P', {6, 5, 6, 4, 4}},
    {'Q', {2, 5, 5, 6, 3}}, {'R', {6, 5, 6, 5, 5}}, {'S', {3, 4, 2, 1, 6}}, {'T', {7, 2, 2, 2, 2}},
    {'U', {5, 5, 5, 5, 7}}, {'V', {5, 5, 5, 5, 2}}, {'W', {5, 5, 7, 7, 5}}, {'X', {5, 5, 2, 5, 5}},
    {'Y', {5, 5, 2, 2, 2}}, {'Z', {7, 1, 2, 4, 7}},
};
constexpr uint8_t kBox[5] = {7, 5, 5, 5, 7};

// Sets img.minValue / scaleMax / maxValue for `values` and returns the map value -> [0, 1].
struct ScaleMap {
  HeatmapScale scale = HeatmapScale::Linear;
  double lo = 0, top = 0;
  double operator()(double v) const {
    if (!(top > 0)) return 0.0;
    if (scale == HeatmapScale::Log) {
      if (!(v > lo)) return 0.0;
      return top > lo ? std::min(1.0, std::log(v / lo) / std::log(top / lo)) : 1.0;
    }
    return std::min(1.0, v / top);
  }
};

ScaleMap makeScale(std::vector<double> values, HeatmapScale scale, HeatmapImage& img) {
  std::sort(values.begin(), values.end());
  ScaleMap m;
  m.scale = scale;
  const double dataMax = values.empty() ? 0.0 : values.back();
  m.top = dataMax;
  if (scale == HeatmapScale::P95 && !values.empty()) {
    const size_t n = values.size();
    const double p95 = values[std::min(n - 1, size_t(std::ceil(0.95 * double(n))) - 1)];
    if (p95 > 0) m.top = p95;
  }
  if (scale == HeatmapScale::Log) {
    const auto pos = std::upper_bound(values.begin(), values.end(), 0.0);
    m.lo = pos == values.end() ? 0.0 : *pos;
  }
  img.scale = scale;
  img.minValue = m.lo;
  img.scaleMax = m.top;
  img.maxValue = dataMax;
  return m;
}

const uint8_t* glyphRows(char c) {
  const char u = char(std::toupper(static_cast<unsigned char>(c)));
  for (const Glyph& g : kFont)
    if (g.c == u) return g.rows;
  return kBox;
}

void fillRect(HeatmapImage& img, int x0, int y0, int x1, int y1, std::array<uint8_t, 3> c) {
  x0 = std::max(0, x0);
  y0 = std::max(0, y0);
  x1 = std::min(img.width, x1);
  y1 = std::min(img.height, y1);
  for (int y = y0; y < y1; ++y)
    for (int x = x0; x < x1; ++x) {
      uint8_t* p = img.at(x, y);
      p[0] = c[0];
      p[1] = c[1];
      p[2] = c[2];
    }
}

void darken(HeatmapImage& img, int x0, int y0, int x1, int y1, double keep) {
  x0 = std::max(0, x0);
  y0 = std::max(0, y0);
  x1 = std::min(img.width, x1);
  y1 = std::min(img.height, y1);
  for (int y = y0; y < y1; ++y)
    for (int x = x0; x < x1; ++x) {
      uint8_t* p = img.at(x, y);
      for (int k = 0; k < 3; ++k) p[k] = uint8_t(std::lround(p[k] * keep));
    }
}

std::array<uint8_t, 3> textColorOn(std::array<uint8_t, 3> bg) {
  const double l = (0.2126 * bg[0] + 0.7152 * bg[1] + 0.0722 * bg[2]) / 255.0;
  return l > 0.5 ? std::array<uint8_t, 3>{0, 0, 0} : std::array<uint8_t, 3>{255, 255, 255};
}

// Legend strip along the bottom: "<min> [gradient] <max> <unit>".
int legendScale(int width, int height) { return std::clamp(std::min(height / 120, width / 240), 1, 6); }

void drawLegend(HeatmapImage& img) {
  const int s = legendScale(img.width, img.height);
  const int stripH = 7 * s + 1;
  if (stripH * 3 > img.height || img.width < 16) return;  // too small to carry a legend
  const int y0 = img.height - stripH;
  darken(img, 0, y0, img.width, img.height, 0.2);
  const std::string lo = formatValue(img.minValue);
  const bool clipped = img.scaleMax < img.maxValue;
  std::string hi = formatValue(img.scaleMax) + (clipped ? "+ " : " ") + img.unit;
  if (img.scale == HeatmapScale::Log) hi += " log";
  if (clipped) hi += " max " + formatValue(img.maxValue);
  const int pad = 2 * s;
  const int ty = y0 + s + 1;
  int barX0 = pad + textWidth(lo, s) + pad;
  int barX1 = img.width - pad - textWidth(hi, s) - pad;
  bool labels = true;
  if (barX1 - barX0 < 8) {  // no room for labels: the bar alone
    labels = false;
    barX0 = pad;
    barX1 = img.width - pad;
  }
  const std::array<uint8_t, 3> white{255, 255, 255};
  if (labels) {
    drawText(img, pad, ty, lo, s, white);
    drawText(img, barX1 + pad, ty, hi, s, white);
  }
  const int span = std::max(1, barX1 - barX0 - 1);
  for (int x = barX0; x < barX1; ++x) fillRect(img, x, ty, x + 1, ty + 5 * s, turboColor(double(x - barX0) / span));
}

}  // namespace

int textWidth(const std::string& s, int scale) {
  return s.empty() ? 0 : int(s.size()) * 4 * scale - scale;
}

void drawText(HeatmapImage& img, int x, int y, const std::string& s, int scale, std::array<uint8_t, 3> color) {
  for (size_t i = 0; i < s.size(); ++i) {
    const uint8_t* rows = glyphRows(s[i]);
    const int gx = x + int(i) * 4 * scale;
    for (int r = 0; r < 5; ++r)
      for (int c = 0; c < 3; ++c)
        if (rows[r] & (4 >> c))
          fillRect(img, gx + c * scale, y + r * scale, gx + (c + 1) * scale, y + (r + 1) * scale, color);
  }
}

std::string formatValue(double v) {
  char buf[32];
  const double a = std::fabs(v);
  if (v == 0) return "0";
  if (a >= 1e7) std::snprintf(buf, sizeof buf, "%.0fM", v * 1e-6);
  else if (a >= 1e6) std::snprintf(buf, sizeof buf, "%.1fM", v * 1e-6);
  else if (a >= 1e4) std::snprintf(buf, sizeof buf, "%.0fk", v * 1e-3);
  else if (a >= 100) std::snprintf(buf, sizeof buf, "%.0f", v);
  else if (a >= 10) std::snprintf(buf, sizeof buf, "%.1f", v);
  else if (a >= 1) std::snprintf(buf, sizeof buf, "%.2f", v);
  else std::snprintf(buf, sizeof buf, "%.3f", v);
  return buf;
}

HeatmapImage makeTileHeatmap(int width, int height, const std::vector<TileRecord>& tiles,
                             const Framebuffer* frame, const HeatmapOptions& opt) {
  HeatmapImage img;
  img.width = width;
  img.height = height;
  img.rgb.assign(size_t(3) * width * height, 0);
  img.unit = opt.tileUnit;
  std::vector<double> times;
  for (const TileRecord& r : tiles) times.push_back(r.seconds * 1e3);
  const ScaleMap map = makeScale(std::move(times), opt.scale, img);
  const bool underlay = opt.underlay && frame && frame->width == width && frame->height == height;
  const int labelScale = legendScale(width, height);
  for (const TileRecord& r : tiles) {
    const double ms = r.seconds * 1e3;
    const auto c = turboColor(map(ms));
    for (int y = std::max(0, r.y0); y < std::min(height, r.y1); ++y)
      for (int x = std::max(0, r.x0); x < std::min(width, r.x1); ++x) {
        double f = 1.0;
        if (underlay) {
          const float* p = frame->pixel(x, y);
          const double lum = 0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2];
          f = 0.55 + 0.45 * srgbEncode(float(std::clamp(lum, 0.0, 1.0)));
        }
        uint8_t* q = img.at(x, y);
        for (int k = 0; k < 3; ++k) q[k] = uint8_t(std::lround(c[k] * f));
      }
    // outline (top and left edges; neighbours draw the others)
    darken(img, r.x0, r.y0, r.x1, r.y0 + 1, 0.5);
    darken(img, r.x0, r.y0 + 1, r.x0 + 1, r.y1, 0.5);
    if (opt.tileLabels) {
      const std::string label = formatValue(ms);
      const int w = r.x1 - r.x0, h = r.y1 - r.y0;
      for (int ts = labelScale; ts >= 1; --ts)  // the largest font that fits the tile
        if (textWidth(label, ts) + 3 * ts <= w && 7 * ts <= h) {
          drawText(img, r.x0 + 2 * ts, r.y0 + 2 * ts, label, ts, textColorOn(c));
          break;
        }
    }
  }
  if (opt.legend) drawLegend(img);
  return img;
}

HeatmapImage makeCostHeatmap(const Framebuffer& fb, const std::string& unit, const std::string& where,
                             const HeatmapOptions& opt) {
  uint32_t maxCost = 0;
  for (uint32_t c : fb.cost) maxCost = std::max(maxCost, c);
  if (maxCost == 0)
    throw InputError(where + ": this backend does not record per-pixel cost (use --heatmap-mode tile)");
  HeatmapImage img;
  img.width = fb.width;
  img.height = fb.height;
  img.rgb.assign(size_t(3) * fb.width * fb.height, 0);
  img.unit = unit + "/px";
  const ScaleMap map = makeScale(std::vector<double>(fb.cost.begin(), fb.cost.end()), opt.scale, img);
  for (int y = 0; y < fb.height; ++y)
    for (int x = 0; x < fb.width; ++x) {
      const auto c = turboColor(map(double(fb.cost[size_t(y) * fb.width + x])));
      uint8_t* q = img.at(x, y);
      q[0] = c[0];
      q[1] = c[1];
      q[2] = c[2];
    }
  if (opt.legend) drawLegend(img);
  return img;
}

void writeHeatmap(const std::filesystem::path& p, const HeatmapImage& img, StagedOutputs* staged) {
  writeImage8(p, img.width, img.height, img.rgb, staged);
}

}  // namespace tegel

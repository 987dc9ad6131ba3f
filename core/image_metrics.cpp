#include "image_metrics.h"

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

namespace tegel {
namespace {

// ---- colour spaces (constants as in the sRGB standard and the FLIP paper) ----------------

struct C3 {
  float x, y, z;
};

// Linear sRGB -> CIE XYZ (D65). The rational entries are the exact sRGB matrix, so that
// white (1,1,1) maps onto the reference white below.
C3 linearRgbToXyz(C3 c) {
  constexpr float a11 = 10135552.0f / 24577794.0f, a12 = 8788810.0f / 24577794.0f,
                  a13 = 4435075.0f / 24577794.0f;
  constexpr float a21 = 2613072.0f / 12288897.0f, a22 = 8788810.0f / 12288897.0f,
                  a23 = 887015.0f / 12288897.0f;
  constexpr float a31 = 1425312.0f / 73733382.0f, a32 = 8788810.0f / 73733382.0f,
                  a33 = 70074185.0f / 73733382.0f;
  return {a11 * c.x + a12 * c.y + a13 * c.z, a21 * c.x + a22 * c.y + a23 * c.z,
          a31 * c.x + a32 * c.y + a33 * c.z};
}
C3 xyzToLinearRgb(C3 c) {
  constexpr float a11 = 3.241003275f, a12 = -1.537398934f, a13 = -0.498615861f;
  constexpr float a21 = -0.969224334f, a22 = 1.875930071f, a23 = 0.041554224f;
  constexpr float a31 = 0.055639423f, a32 = -0.204011202f, a33 = 1.057148933f;
  return {a11 * c.x + a12 * c.y + a13 * c.z, a21 * c.x + a22 * c.y + a23 * c.z,
          a31 * c.x + a32 * c.y + a33 * c.z};
}

// D65 reference white and its reciprocal.
constexpr C3 kWhite{0.950428545f, 1.000000000f, 1.088900371f};
constexpr C3 kInvWhite{1.052156925f, 1.000000000f, 0.918357670f};

// YCxCz: the linearised CIELab of Flohr et al. used as FLIP's opponent space.
C3 xyzToYCxCz(C3 c) {
  c = {c.x * kInvWhite.x, c.y * kInvWhite.y, c.z * kInvWhite.z};
  return {116.0f * c.y - 16.0f, 500.0f * (c.x - c.y), 200.0f * (c.y - c.z)};
}
C3 yCxCzToXyz(C3 c) {
  const float y = (c.x + 16.0f) / 116.0f;
  const float cx = c.y / 500.0f;
  const float cz = c.z / 200.0f;
  return {(y + cx) * kWhite.x, y * kWhite.y, (y - cz) * kWhite.z};
}

// CIELab (D65) with the 6/29 linear segment near black.
C3 xyzToLab(C3 c) {
  constexpr float delta = 6.0f / 29.0f;
  constexpr float deltaSquare = delta * delta;
  constexpr float deltaCube = delta * deltaSquare;
  constexpr float factor = 1.0f / (3.0f * deltaSquare);
  constexpr float term = 4.0f / 29.0f;
  c = {c.x * kInvWhite.x, c.y * kInvWhite.y, c.z * kInvWhite.z};
  auto f = [&](float t) { return t > deltaCube ? std::pow(t, 1.0f / 3.0f) : factor * t + term; };
  const float fx = f(c.x), fy = f(c.y), fz = f(c.z);
  return {116.0f * fy - 16.0f, 500.0f * (fx - fy), 200.0f * (fy - fz)};
}

// Hunt adjustment: chroma scaled by 0.01 L (colour differences shrink in the dark).
C3 hunt(C3 lab) { return {lab.x, 0.01f * lab.x * lab.y, 0.01f * lab.x * lab.z}; }

// HyAB distance (Abasi et al. 2020): city-block in L, Euclidean in (a, b).
float hyab(C3 a, C3 b) {
  const float da = a.y - b.y, db = a.z - b.z;
  return std::abs(a.x - b.x) + std::sqrt(da * da + db * db);
}

// ---- FLIP constants (paper, section "Color pipeline" and "Feature pipeline") -------------

constexpr float kQc = 0.7f;   // exponent on the HyAB colour distance
constexpr float kPc = 0.4f;   // breakpoint of the colour remap, as a fraction of cmax
constexpr float kPt = 0.95f;  // remapped value at the breakpoint
constexpr float kQf = 0.5f;   // exponent on the feature difference
constexpr float kFeatureWidthDeg = 0.082f;  // w: feature size in degrees

// Contrast sensitivity functions as sums of Gaussians a sqrt(pi/b) exp(-pi^2 r^2 / b):
// achromatic (a=1, b=0.0047), red-green (a=1, b=0.0053), blue-yellow (34.1, 0.04) + (13.5, 0.025).
constexpr float kAy = 1.0f, kBy = 0.0047f;
constexpr float kArg = 1.0f, kBrg = 0.0053f;
constexpr float kAby1 = 34.1f, kBby1 = 0.04f, kAby2 = 13.5f, kBby2 = 0.025f;
constexpr float kPi = std::numbers::pi_v<float>;

float gaussianCsf(float x2, float a, float b) {
  return a * std::sqrt(kPi / b) * std::exp(-kPi * kPi * x2 / b);
}
// The 1-D factor of a 2-D CSF Gaussian: g(x) g(y) equals the 2-D value (separatedConvolutions.pdf).
float gaussianCsfSqrt(float x2, float a, float b) {
  return std::sqrt(a * std::sqrt(kPi / b)) * std::exp(-kPi * kPi * x2 / b);
}

// Maximum colour distance: between pure green and pure blue, Hunt-adjusted, to the power qc.
float maxColorDistance() {
  const C3 green = hunt(xyzToLab(linearRgbToXyz({0.0f, 1.0f, 0.0f})));
  const C3 blue = hunt(xyzToLab(linearRgbToXyz({0.0f, 0.0f, 1.0f})));
  return std::pow(hyab(green, blue), kQc);
}

struct SpatialFilters {
  int radius = 0;
  std::vector<float> y, rg, by1, by2;  // 1-D taps, 2 radius + 1 each
};

// CSF filters: radius from the widest Gaussian (b = 0.04) at three standard deviations.
SpatialFilters makeSpatialFilters(float ppd) {
  SpatialFilters f;
  f.radius = int(std::ceil(3.0f * std::sqrt(kBby1 / (2.0f * kPi * kPi)) * ppd));
  const int n = 2 * f.radius + 1;
  const float dx = 1.0f / ppd;
  f.y.resize(n); f.rg.resize(n); f.by1.resize(n); f.by2.resize(n);
  float sumY = 0, sumRg = 0, sumBy1 = 0, sumBy2 = 0;
  for (int i = 0; i < n; ++i) {
    const float x = float(i - f.radius) * dx;
    const float x2 = x * x;
    f.y[i] = gaussianCsf(x2, kAy, kBy);
    f.rg[i] = gaussianCsf(x2, kArg, kBrg);
    f.by1[i] = gaussianCsfSqrt(x2, kAby1, kBby1);
    f.by2[i] = gaussianCsfSqrt(x2, kAby2, kBby2);
    sumY += f.y[i]; sumRg += f.rg[i]; sumBy1 += f.by1[i]; sumBy2 += f.by2[i];
  }
  // normalise: each achromatic/red-green kernel sums to 1; the blue-yellow 2-D kernel
  // sum_xy g1(x)g1(y) + g2(x)g2(y) = S1^2 + S2^2 is normalised as a whole.
  const float normBy = 1.0f / std::sqrt(sumBy1 * sumBy1 + sumBy2 * sumBy2);
  for (int i = 0; i < n; ++i) {
    f.y[i] /= sumY;
    f.rg[i] /= sumRg;
    f.by1[i] *= normBy;
    f.by2[i] *= normBy;
  }
  return f;
}

struct FeatureFilters {
  int radius = 0;
  std::vector<float> g, dg, ddg;  // Gaussian, first and second derivative
};

// Feature detectors: Gaussian of sigma = 0.5 w ppd pixels, radius ceil(3 sigma). The
// Gaussian sums to 1; in the derivative kernels the positive weights sum to +1 and the
// negative ones to -1 (which also cancels the 1/sigma^2 factor).
FeatureFilters makeFeatureFilters(float ppd) {
  FeatureFilters f;
  const float sigma = 0.5f * kFeatureWidthDeg * ppd;
  f.radius = int(std::ceil(3.0f * sigma));
  const int n = 2 * f.radius + 1;
  f.g.resize(n); f.dg.resize(n); f.ddg.resize(n);
  float gSum = 0, dgPos = 0, dgNeg = 0, ddgPos = 0, ddgNeg = 0;
  for (int i = 0; i < n; ++i) {
    const float x = float(i - f.radius);
    const float g = std::exp(-(x * x) / (2.0f * sigma * sigma));
    const float dg = -x * g;
    const float ddg = (x * x / (sigma * sigma) - 1.0f) * g;
    f.g[i] = g; f.dg[i] = dg; f.ddg[i] = ddg;
    gSum += g;
    (dg > 0 ? dgPos : dgNeg) += dg > 0 ? dg : -dg;
    (ddg > 0 ? ddgPos : ddgNeg) += ddg > 0 ? ddg : -ddg;
  }
  for (int i = 0; i < n; ++i) {
    f.g[i] /= gSum;
    f.dg[i] /= f.dg[i] > 0 ? dgPos : dgNeg;
    f.ddg[i] /= f.ddg[i] > 0 ? ddgPos : ddgNeg;
  }
  return f;
}

// Per-image intermediate: unfiltered YCxCz, and the horizontal pass of both pipelines.
struct HorizontalPass {
  std::vector<float> y, rg, by1, by2;  // CSF-filtered in x (by: one per Gaussian)
  std::vector<float> g, dg, ddg;       // feature filters in x on the normalised luminance
};

HorizontalPass horizontalPass(const Image& img, const SpatialFilters& sf, const FeatureFilters& ff) {
  const int w = img.width, h = img.height;
  const size_t n = size_t(w) * h;
  std::vector<C3> ycc(n);
  for (size_t i = 0; i < n; ++i) {
    const float* p = &img.rgb[3 * i];
    ycc[i] = xyzToYCxCz(linearRgbToXyz({p[0], p[1], p[2]}));
  }
  HorizontalPass hp;
  for (auto* v : {&hp.y, &hp.rg, &hp.by1, &hp.by2, &hp.g, &hp.dg, &hp.ddg}) v->assign(n, 0.0f);
  for (int yy = 0; yy < h; ++yy) {
    const C3* row = &ycc[size_t(yy) * w];
    for (int x = 0; x < w; ++x) {
      const size_t o = size_t(yy) * w + x;
      // colour: CSF taps, borders clamped to the edge
      float sy = 0, srg = 0, sby1 = 0, sby2 = 0;
      for (int k = -sf.radius; k <= sf.radius; ++k) {
        const C3& c = row[std::clamp(x + k, 0, w - 1)];
        const int t = k + sf.radius;
        sy += sf.y[t] * c.x;
        srg += sf.rg[t] * c.y;
        sby1 += sf.by1[t] * c.z;
        sby2 += sf.by2[t] * c.z;
      }
      hp.y[o] = sy; hp.rg[o] = srg; hp.by1[o] = sby1; hp.by2[o] = sby2;
      // features: luminance normalised to [0,1] as (Y + 16) / 116 (errata of page 10)
      float sg = 0, sdg = 0, sddg = 0;
      for (int k = -ff.radius; k <= ff.radius; ++k) {
        const float l = (row[std::clamp(x + k, 0, w - 1)].x + 16.0f) / 116.0f;
        const int t = k + ff.radius;
        sg += ff.g[t] * l;
        sdg += ff.dg[t] * l;
        sddg += ff.ddg[t] * l;
      }
      hp.g[o] = sg; hp.dg[o] = sdg; hp.ddg[o] = sddg;
    }
  }
  return hp;
}

// Vertical pass at one pixel: the filtered colour (Hunt-adjusted Lab) and the edge and
// point strengths.
struct PixelFeatures {
  C3 lab;
  float edge, point;
};

PixelFeatures verticalPass(const HorizontalPass& hp, int w, int h, int x, int yy,
                           const SpatialFilters& sf, const FeatureFilters& ff) {
  float y = 0, rg = 0, by = 0;
  for (int k = -sf.radius; k <= sf.radius; ++k) {
    const size_t o = size_t(std::clamp(yy + k, 0, h - 1)) * w + x;
    const int t = k + sf.radius;
    y += sf.y[t] * hp.y[o];
    rg += sf.rg[t] * hp.rg[o];
    by += sf.by1[t] * hp.by1[o] + sf.by2[t] * hp.by2[o];
  }
  float ex = 0, ey = 0, px = 0, py = 0;
  for (int k = -ff.radius; k <= ff.radius; ++k) {
    const size_t o = size_t(std::clamp(yy + k, 0, h - 1)) * w + x;
    const int t = k + ff.radius;
    ex += ff.g[t] * hp.dg[o];
    ey += ff.dg[t] * hp.g[o];
    px += ff.g[t] * hp.ddg[o];
    py += ff.ddg[t] * hp.g[o];
  }
  // filtered YCxCz -> linear RGB, clamped to the displayable range -> Lab -> Hunt
  C3 rgb = xyzToLinearRgb(yCxCzToXyz({y, rg, by}));
  rgb = {std::clamp(rgb.x, 0.0f, 1.0f), std::clamp(rgb.y, 0.0f, 1.0f), std::clamp(rgb.z, 0.0f, 1.0f)};
  return {hunt(xyzToLab(linearRgbToXyz(rgb))), std::sqrt(ex * ex + ey * ey), std::sqrt(px * px + py * py)};
}

void checkSameSize(const Image& a, const Image& b, const std::string& where) {
  if (a.width != b.width || a.height != b.height)
    throw InputError(where + ": image sizes differ (" + std::to_string(a.width) + "x" +
                     std::to_string(a.height) + " vs " + std::to_string(b.width) + "x" +
                     std::to_string(b.height) + ")");
  if (a.width <= 0 || a.height <= 0) throw InputError(where + ": empty image");
}

constexpr uint8_t kMagma[256][3] = {
{0,0,4}, {1,0,5}, {1,1,6}, {1,1,8}, {2,1,9}, {2,2,11}, {2,2,13}, {3,3,15},
{3,3,18}, {4,4,20}, {5,4,22}, {6,5,24}, {6,5,26}, {7,6,28}, {8,7,30}, {9,7,32},
{10,8,34}, {11,9,36}, {12,9,38}, {13,10,41}, {14,11,43}, {16,11,45}, {17,12,47}, {18,13,49},
{19,13,52}, {20,14,54}, {21,14,56}, {22,15,59}, {24,15,61}, {25,16,63}, {26,16,66}, {28,16,68},
{29,17,71}, {30,17,73}, {32,17,75}, {33,17,78}, {34,17,80}, {36,18,83}, {37,18,85}, {39,18,88},
{41,17,90}, {42,17,92}, {44,17,95}, {45,17,97}, {47,17,99}, {49,17,101}, {51,16,103}, {52,16,105},
{54,16,107}, {56,16,108}, {57,15,110}, {59,15,112}, {61,15,113}, {63,15,114}, {64,15,116}, {66,15,117},
{68,15,118}, {69,16,119}, {71,16,120}, {73,16,120}, {74,16,121}, {76,17,122}, {78,17,123}, {79,18,123},
{81,18,124}, {82,19,124}, {84,19,125}, {86,20,125}, {87,21,126}, {89,21,126}, {90,22,126}, {92,22,127},
{93,23,127}, {95,24,127}, {96,24,128}, {98,25,128}, {100,26,128}, {101,26,128}, {103,27,128}, {104,28,129},
{106,28,129}, {107,29,129}, {109,29,129}, {110,30,129}, {112,31,129}, {114,31,129}, {115,32,129}, {117,33,129},
{118,33,129}, {120,34,129}, {121,34,130}, {123,35,130}, {124,35,130}, {126,36,130}, {128,37,130}, {129,37,129},
{131,38,129}, {132,38,129}, {134,39,129}, {136,39,129}, {137,40,129}, {139,41,129}, {140,41,129}, {142,42,129},
{144,42,129}, {145,43,129}, {147,43,128}, {148,44,128}, {150,44,128}, {152,45,128}, {153,45,128}, {155,46,127},
{156,46,127}, {158,47,127}, {160,47,127}, {161,48,126}, {163,48,126}, {165,49,126}, {166,49,125}, {168,50,125},
{170,51,125}, {171,51,124}, {173,52,124}, {174,52,123}, {176,53,123}, {178,53,123}, {179,54,122}, {181,54,122},
{183,55,121}, {184,55,121}, {186,56,120}, {188,57,120}, {189,57,119}, {191,58,119}, {192,58,118}, {194,59,117},
{196,60,117}, {197,60,116}, {199,61,115}, {200,62,115}, {202,62,114}, {204,63,113}, {205,64,113}, {207,64,112},
{208,65,111}, {210,66,111}, {211,67,110}, {213,68,109}, {214,69,108}, {216,69,108}, {217,70,107}, {219,71,106},
{220,72,105}, {222,73,104}, {223,74,104}, {224,76,103}, {226,77,102}, {227,78,101}, {228,79,100}, {229,80,100},
{231,82,99}, {232,83,98}, {233,84,98}, {234,86,97}, {235,87,96}, {236,88,96}, {237,90,95}, {238,91,94},
{239,93,94}, {240,95,94}, {241,96,93}, {242,98,93}, {242,100,92}, {243,101,92}, {244,103,92}, {244,105,92},
{245,107,92}, {246,108,92}, {246,110,92}, {247,112,92}, {247,114,92}, {248,116,92}, {248,118,92}, {249,120,93},
{249,121,93}, {249,123,93}, {250,125,94}, {250,127,94}, {250,129,95}, {251,131,95}, {251,133,96}, {251,135,97},
{252,137,97}, {252,138,98}, {252,140,99}, {252,142,100}, {252,144,101}, {253,146,102}, {253,148,103}, {253,150,104},
{253,152,105}, {253,154,106}, {253,155,107}, {254,157,108}, {254,159,109}, {254,161,110}, {254,163,111}, {254,165,113},
{254,167,114}, {254,169,115}, {254,170,116}, {254,172,118}, {254,174,119}, {254,176,120}, {254,178,122}, {254,180,123},
{254,182,124}, {254,183,126}, {254,185,127}, {254,187,129}, {254,189,130}, {254,191,132}, {254,193,133}, {254,194,135},
{254,196,136}, {254,198,138}, {254,200,140}, {254,202,141}, {254,204,143}, {254,205,144}, {254,207,146}, {254,209,148},
{254,211,149}, {254,213,151}, {254,215,153}, {254,216,154}, {253,218,156}, {253,220,158}, {253,222,160}, {253,224,161},
{253,226,163}, {253,227,165}, {253,229,167}, {253,231,169}, {253,233,170}, {253,235,172}, {252,236,174}, {252,238,176},
{252,240,178}, {252,242,180}, {252,244,182}, {252,246,184}, {252,247,185}, {252,249,187}, {252,251,189}, {252,253,191}
};

}  // namespace

double flipPpd(double distanceM, double monitorWidthM, double monitorWidthPx) {
  return distanceM * (monitorWidthPx / monitorWidthM) * std::numbers::pi / 180.0;
}

Image clampedImage(const Image& img) {
  Image out = img;
  for (float& v : out.rgb) v = (v == v) ? std::clamp(v, 0.0f, 1.0f) : 0.0f;
  return out;
}

double flipWeightedPercentile(const std::vector<float>& map, double p) {
  if (map.empty()) return 0.0;
  std::vector<float> v(map);
  std::sort(v.begin(), v.end());
  double total = 0;
  for (float x : v) total += x;
  const double target = p * total;
  double run = 0;
  for (float x : v) {
    run += x;
    if (run >= target) return x;
  }
  return v.back();
}

FlipResult computeFlip(const Image& reference, const Image& test, double ppdIn, const std::string& where) {
  checkSameSize(reference, test, where);
  if (!(ppdIn > 0)) throw InputError(where + ": pixels per degree must be > 0");
  const float ppd = float(ppdIn);
  const Image ref = clampedImage(reference), tst = clampedImage(test);
  const int w = ref.width, h = ref.height;
  const SpatialFilters sf = makeSpatialFilters(ppd);
  const FeatureFilters ff = makeFeatureFilters(ppd);
  const HorizontalPass hr = horizontalPass(ref, sf, ff);
  const HorizontalPass ht = horizontalPass(tst, sf, ff);
  const float cmax = maxColorDistance();
  const float pccmax = kPc * cmax;
  const float invSqrt2 = 1.0f / std::sqrt(2.0f);

  FlipResult r;
  r.width = w;
  r.height = h;
  r.map.resize(size_t(w) * h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const PixelFeatures a = verticalPass(hr, w, h, x, y, sf, ff);
      const PixelFeatures b = verticalPass(ht, w, h, x, y, sf, ff);
      // colour difference: HyAB^qc, remapped so that pc*cmax -> pt and cmax -> 1
      float dc = std::pow(hyab(a.lab, b.lab), kQc);
      dc = dc < pccmax ? (kPt / pccmax) * dc : kPt + ((dc - pccmax) / (cmax - pccmax)) * (1.0f - kPt);
      // feature difference: larger of the edge and point differences, to the power qf
      const float df = std::pow(invSqrt2 * std::max(std::abs(a.edge - b.edge), std::abs(a.point - b.point)), kQf);
      r.map[size_t(y) * w + x] = std::pow(dc, 1.0f - df);
    }

  double sum = 0;
  r.minimum = std::numeric_limits<double>::infinity();
  r.maximum = -r.minimum;
  for (float v : r.map) {
    sum += v;
    r.minimum = std::min<double>(r.minimum, v);
    r.maximum = std::max<double>(r.maximum, v);
  }
  r.mean = sum / double(r.map.size());
  std::vector<float> sorted(r.map);
  std::sort(sorted.begin(), sorted.end());
  // one pass over the sorted values for the three weighted percentiles
  const double targets[3] = {0.25 * sum, 0.5 * sum, 0.75 * sum};
  double* outs[3] = {&r.weightedQ1, &r.weightedMedian, &r.weightedQ3};
  double run = 0;
  int next = 0;
  for (size_t i = 0; i < sorted.size() && next < 3; ++i) {
    run += sorted[i];
    while (next < 3 && run >= targets[next]) *outs[next++] = sorted[i];
  }
  while (next < 3) *outs[next++] = sorted.back();
  return r;
}

std::array<uint8_t, 3> magma(float v) {
  if (!(v == v)) v = 0.0f;
  const int i = int(255.0f * std::clamp(v, 0.0f, 1.0f) + 0.5f);
  return {kMagma[i][0], kMagma[i][1], kMagma[i][2]};
}

std::vector<uint8_t> flipMagma(const FlipResult& flip) {
  std::vector<uint8_t> px(flip.map.size() * 3);
  for (size_t i = 0; i < flip.map.size(); ++i) {
    const auto c = magma(flip.map[i]);
    px[3 * i] = c[0]; px[3 * i + 1] = c[1]; px[3 * i + 2] = c[2];
  }
  return px;
}

void writeFlipMap(const std::filesystem::path& p, const FlipResult& flip) {
  writeImage8(p, flip.width, flip.height, flipMagma(flip));
}

std::vector<uint8_t> offPixelMask(const Image& reference, const Image& test, double threshold) {
  checkSameSize(reference, test, "offPixelMask");
  const auto clamp01 = [](float v) { return std::isnan(v) ? 0.0 : std::clamp(double(v), 0.0, 1.0); };
  std::vector<uint8_t> mask(reference.rgb.size() / 3, 0);
  for (size_t i = 0; i + 2 < reference.rgb.size(); i += 3) {
    bool off = false;
    for (int c = 0; c < 3; ++c) off |= std::abs(clamp01(test.rgb[i + c]) - clamp01(reference.rgb[i + c])) > threshold;
    mask[i / 3] = off ? 1 : 0;
  }
  return mask;
}

size_t countOffPixels(const Image& reference, const Image& test, double threshold) {
  const std::vector<uint8_t> mask = offPixelMask(reference, test, threshold);
  return size_t(std::count(mask.begin(), mask.end(), uint8_t(1)));
}

SimpleMetrics computeSimpleMetrics(const Image& reference, const Image& test, const std::string& where) {
  checkSameSize(reference, test, where);
  const Image ref = clampedImage(reference), tst = clampedImage(test);
  const int w = ref.width, h = ref.height;
  const size_t n = ref.rgb.size();
  // 8-bit sRGB values as OIIO buffers in [0,1] (v / 255), linear values as float buffers
  const OIIO::ImageSpec spec(w, h, 3, OIIO::TypeDesc::FLOAT);
  OIIO::ImageBuf r8(spec), t8(spec), rl(spec, const_cast<float*>(ref.rgb.data())),
      tl(spec, const_cast<float*>(tst.rgb.data()));
  {
    std::vector<float> a(n), b(n);
    for (size_t i = 0; i < n; ++i) {
      a[i] = float(toSrgb8(ref.rgb[i])) / 255.0f;
      b[i] = float(toSrgb8(tst.rgb[i])) / 255.0f;
    }
    r8.set_pixels(OIIO::ROI::All(), OIIO::TypeDesc::FLOAT, a.data());
    t8.set_pixels(OIIO::ROI::All(), OIIO::TypeDesc::FLOAT, b.data());
  }
  SimpleMetrics m;
  // 8-bit: a channel differing by 3 or more levels fails (threshold 2.5 levels, between
  // the integers); nfail counts pixels. PSNR = 20 log10(1 / rms) with values in [0,1],
  // the same as 10 log10(255^2 / MSE) on 0..255.
  const auto c8 = OIIO::ImageBufAlgo::compare(r8, t8, 2.5f / 255.0f, 2.5f / 255.0f);
  // (CompareResults::error only says that some pixel failed; buffer errors are reported here)
  if (r8.has_error() || t8.has_error()) throw std::runtime_error(where + ": OpenImageIO compare: " + r8.geterror() + t8.geterror());
  m.diff2Pixels = size_t(c8.nfail);
  m.diff2 = double(c8.nfail) / (double(w) * h);
  m.psnr = c8.rms_error > 0 ? 20.0 * std::log10(1.0 / c8.rms_error) : std::numeric_limits<double>::infinity();
  const auto cl = OIIO::ImageBufAlgo::compare(rl, tl, 1.0f, 1.0f);
  if (rl.has_error() || tl.has_error()) throw std::runtime_error(where + ": OpenImageIO compare: " + rl.geterror() + tl.geterror());
  m.maxError = cl.maxerror;
  double rel = 0;
  for (size_t i = 0; i < n; ++i) rel += std::abs(double(tst.rgb[i]) - ref.rgb[i]) / (double(ref.rgb[i]) + 0.01);
  m.mre = rel / double(n);
  m.offPixels = countOffPixels(reference, test);
  m.off = double(m.offPixels) / (double(w) * h);
  return m;
}

ImageMetrics compareImages(const Image& reference, const Image& test, double ppd, FlipResult* flipOut,
                           const std::string& where) {
  ImageMetrics m;
  FlipResult f = computeFlip(reference, test, ppd, where);
  m.flipMean = f.mean;
  m.simple = computeSimpleMetrics(reference, test, where);
  if (flipOut) *flipOut = std::move(f);
  return m;
}

}  // namespace tegel

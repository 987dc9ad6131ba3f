// Homogeneous triangle clipping (see clip.h).
#include "raster/clip.h"

#include <algorithm>

namespace tegel::raster {

namespace {

// Signed distance of a clip-space vertex to plane p (inside >= 0).
double planeDistance(const ClipVertex& v, int plane, double nearW) {
  const double g = kGuardBand;
  switch (plane) {
    case 0: return v.w - nearW;
    case 1: return v.x + g * v.w;  // x >= -g
    case 2: return g * v.w - v.x;  // x <= +g
    case 3: return v.y + g * v.w;  // y >= -g
    default: return g * v.w - v.y; // y <= +g
  }
}

}  // namespace

int clipTriangle(const ClipVertex v[3], const uint32_t flags[3], double nearW, ClipVertex out[9]) {
  ClipVertex bufA[9], bufB[9];
  ClipVertex* cur = bufA;
  ClipVertex* next = bufB;
  int n = 3;
  for (int k = 0; k < 3; ++k) cur[k] = v[k];
  const uint32_t planeBits[5] = {kOutNear, kOutLeft, kOutRight, kOutTop, kOutBottom};
  for (int plane = 0; plane < 5 && n > 0; ++plane) {
    double d[9];
    bool in[9], allIn = true;
    for (int k = 0; k < n; ++k) {
      d[k] = planeDistance(cur[k], plane, nearW);
      // original vertices keep the vertex stage's classification (consistent with the
      // neighbours that were not clipped); new vertices (which may lie outside the guard
      // band after the near cut) are classified here
      in[k] = cur[k].original >= 0 ? !(flags[cur[k].original] & planeBits[plane]) : d[k] >= 0;
      allIn = allIn && in[k];
    }
    if (allIn) continue;
    int m = 0;
    for (int k = 0; k < n; ++k) {
      const int k1 = (k + 1) % n;
      if (in[k]) next[m++] = cur[k];
      if (in[k] != in[k1]) {
        // from the inside endpoint towards the outside one (canonical order)
        const int a = in[k] ? k : k1, b = in[k] ? k1 : k;
        const double den = d[a] - d[b];
        double t = den > 0 ? d[a] / den : 1.0;
        t = std::min(1.0, std::max(0.0, t));
        const ClipVertex& A = cur[a];
        const ClipVertex& B = cur[b];
        next[m++] = {A.x + t * (B.x - A.x), A.y + t * (B.y - A.y), A.w + t * (B.w - A.w), -1};
      }
    }
    std::swap(cur, next);
    n = m;
  }
  for (int k = 0; k < n; ++k) out[k] = cur[k];
  return n;
}

}  // namespace tegel::raster

#include "raytrace/split_triangles.h"

#include <algorithm>
#include <cmath>
#include <unordered_map>
#include <unordered_set>

namespace tegel {

double originDistance(const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 p(0.0);
  const Vec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = glm::dot(ab, ap), d2 = glm::dot(ac, ap);
  if (d1 <= 0 && d2 <= 0) return glm::length(a);
  const Vec3 bp = p - b;
  const double d3 = glm::dot(ab, bp), d4 = glm::dot(ac, bp);
  if (d3 >= 0 && d4 <= d3) return glm::length(b);
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return glm::length(a + (d1 / (d1 - d3)) * ab);
  const Vec3 cp = p - c;
  const double d5 = glm::dot(ab, cp), d6 = glm::dot(ac, cp);
  if (d6 >= 0 && d5 <= d6) return glm::length(c);
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return glm::length(a + (d2 / (d2 - d6)) * ac);
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0)
    return glm::length(b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b));
  const double denom = 1.0 / (va + vb + vc);
  return glm::length(a + ab * (vb * denom) + ac * (vc * denom));
}

namespace {

struct Tri {
  std::array<uint32_t, 3> v;
  uint32_t parent;
  std::array<Vec3, 3> bary;
};

uint64_t edgeKey(uint32_t a, uint32_t b) {
  return a < b ? (uint64_t(a) << 32 | b) : (uint64_t(b) << 32 | a);
}

// The rule: the longest edge longer than kSplitRatio times the distance from the origin.
bool selected(const std::vector<Vec3>& P, const Tri& t, double minEdge) {
  const Vec3 &a = P[t.v[0]], &b = P[t.v[1]], &c = P[t.v[2]];
  const double e2 = std::max({glm::dot(b - a, b - a), glm::dot(c - b, c - b), glm::dot(a - c, a - c)});
  if (!(e2 > minEdge * minEdge)) return false;
  // the distance to the triangle's bounding box is a lower bound of the distance to it: most
  // triangles are rejected on it without the closest-point test
  const Vec3 lo = glm::min(a, glm::min(b, c)), hi = glm::max(a, glm::max(b, c));
  const Vec3 q = glm::clamp(Vec3(0.0), lo, hi);
  const double k2 = kSplitRatio * kSplitRatio;
  if (e2 <= k2 * glm::dot(q, q)) return false;
  const double d = originDistance(a, b, c);
  return e2 > k2 * d * d;
}

}  // namespace

SplitResult splitLargeTriangles(std::vector<Vec3>& P, std::vector<Vec3>& N,
                                const std::vector<std::array<uint32_t, 3>>& tris, double minEdge) {
  SplitResult out;
  std::vector<Tri> cur;
  bool any = false;
  for (size_t i = 0; i < tris.size() && !any; ++i)
    any = selected(P, Tri{tris[i], uint32_t(i), {}}, minEdge);
  if (!any) return out;
  cur.reserve(tris.size());
  for (size_t i = 0; i < tris.size(); ++i)
    cur.push_back({tris[i], uint32_t(i), {Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1)}});
  std::vector<char> fresh(cur.size(), 1);  // created (or original) since the rule last ran
  std::unordered_map<uint64_t, uint32_t> midpoint;
  std::vector<char> refined(tris.size(), 0);
  for (int iter = 0; iter < 200; ++iter) {
    std::unordered_set<uint64_t> marked;
    for (size_t i = 0; i < cur.size(); ++i) {
      if (!fresh[i] || !selected(P, cur[i], minEdge)) continue;
      for (int k = 0; k < 3; ++k) {
        const uint32_t a = cur[i].v[k], b = cur[i].v[(k + 1) % 3];
        if (glm::length(P[b] - P[a]) > minEdge) marked.insert(edgeKey(a, b));
      }
    }
    if (marked.empty()) break;
    std::vector<Tri> next;
    std::vector<char> nextFresh;
    next.reserve(cur.size() + 4 * marked.size());
    auto mid = [&](uint32_t a, uint32_t b) {
      auto [it, added] = midpoint.try_emplace(edgeKey(a, b), uint32_t(P.size()));
      if (added) {
        // symmetric in a and b: the same bits from either side
        P.push_back((P[a] + P[b]) * 0.5);
        N.push_back((N[a] + N[b]) * 0.5);
      }
      return it->second;
    };
    for (size_t i = 0; i < cur.size(); ++i) {
      const Tri& t = cur[i];
      bool split[3];
      int count = 0;
      for (int k = 0; k < 3; ++k) {
        split[k] = marked.count(edgeKey(t.v[k], t.v[(k + 1) % 3])) != 0;
        count += split[k] ? 1 : 0;
      }
      if (count == 0) {
        next.push_back(t);
        nextFresh.push_back(0);
        continue;
      }
      refined[t.parent] = 1;
      // rotate so that edge 0 (a, b) is split and, with two split edges, edge 2 (c, a) is not
      int r = 0;
      if (count == 1) r = split[0] ? 0 : split[1] ? 1 : 2;
      if (count == 2) r = !split[2] ? 0 : !split[0] ? 1 : 2;
      const uint32_t va = t.v[r], vb = t.v[(r + 1) % 3], vc = t.v[(r + 2) % 3];
      const Vec3 ba = t.bary[r], bb = t.bary[(r + 1) % 3], bc = t.bary[(r + 2) % 3];
      auto emit = [&](uint32_t x, uint32_t y, uint32_t z, const Vec3& bx, const Vec3& by, const Vec3& bz) {
        next.push_back({{x, y, z}, t.parent, {bx, by, bz}});
        nextFresh.push_back(1);
      };
      const uint32_t mab = mid(va, vb);
      const Vec3 bab = (ba + bb) * 0.5;
      if (count == 1) {
        emit(va, mab, vc, ba, bab, bc);
        emit(mab, vb, vc, bab, bb, bc);
      } else if (count == 2) {
        const uint32_t mbc = mid(vb, vc);
        const Vec3 bbc = (bb + bc) * 0.5;
        emit(mab, vb, mbc, bab, bb, bbc);
        emit(va, mab, mbc, ba, bab, bbc);
        emit(va, mbc, vc, ba, bbc, bc);
      } else {
        const uint32_t mbc = mid(vb, vc), mca = mid(vc, va);
        const Vec3 bbc = (bb + bc) * 0.5, bca = (bc + ba) * 0.5;
        emit(va, mab, mca, ba, bab, bca);
        emit(mab, vb, mbc, bab, bb, bbc);
        emit(mca, mbc, vc, bca, bbc, bc);
        emit(mab, mbc, mca, bab, bbc, bca);
      }
    }
    cur.swap(next);
    fresh.swap(nextFresh);
  }
  out.tris.reserve(cur.size());
  out.parent.reserve(cur.size());
  out.cornerBary.reserve(cur.size());
  for (const Tri& t : cur) {
    out.tris.push_back(t.v);
    out.parent.push_back(t.parent);
    out.cornerBary.push_back(t.bary);
  }
  out.splitOriginals = size_t(std::count(refined.begin(), refined.end(), char(1)));
  return out;
}

}  // namespace tegel

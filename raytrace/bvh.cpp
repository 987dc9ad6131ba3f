// Binned SAH build (Wald 2007) of a binary BVH, in parallel with oneTBB (parallel binning on
// big nodes, parallel_invoke on the two halves), then a greedy collapse into Bvh8: each wide
// node starts from a binary node's two children and repeatedly opens the inner child with
// the largest surface area until it has 8 children (Wald, Benthin and Boulos 2008).
#include "raytrace/bvh.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>
#include <tbb/parallel_reduce.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>

namespace tegel {

namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();
// SAH constants: a wide-node visit (one 8-lane box test) costs about as much as one
// triangle test; leaves are split while that lowers the expected cost.
constexpr float kTraversalCost = 1.0f;
constexpr float kIntersectCost = 1.0f;
// Ranges bigger than this are binned with parallel_reduce and split with parallel_invoke;
// below it a task costs more than it saves.
constexpr uint32_t kParallelBinning = 65536;
constexpr uint32_t kParallelSplit = 4096;

struct Aabb {
  float lo[3] = {kInf, kInf, kInf};
  float hi[3] = {-kInf, -kInf, -kInf};
  void grow(const Aabb& b) {
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], b.lo[a]);
      hi[a] = std::max(hi[a], b.hi[a]);
    }
  }
  void grow(const float* p) {
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], p[a]);
      hi[a] = std::max(hi[a], p[a]);
    }
  }
  bool valid() const { return lo[0] <= hi[0]; }
  float area() const {
    if (!valid()) return 0;
    const float dx = hi[0] - lo[0], dy = hi[1] - lo[1], dz = hi[2] - lo[2];
    return 2.0f * (dx * dy + dy * dz + dz * dx);
  }
};

struct BNode {
  Aabb box;
  uint32_t left = 0;  // index of the left child; right = left + 1 (inner nodes)
  uint32_t start = 0, count = 0;  // leaf range in the index array (count > 0: leaf)
};

struct Bin {
  Aabb box, cbox;
  uint32_t count = 0;
};

struct Builder {
  const BvhInput& in;
  int bins;
  std::vector<Aabb> primBox;
  std::vector<float> centroid;  // 3 per primitive
  std::vector<uint32_t> idx;
  std::vector<BNode> nodes;
  std::atomic<uint32_t> nextNode{1};

  Builder(const BvhInput& input, int nb) : in(input), bins(nb) {}

  // Bins of [begin, end) over the centroid bounds `cb`: bins * 3 entries (axis-major).
  void binRange(uint32_t begin, uint32_t end, const Aabb& cb, const float* scale, Bin* out) const {
    for (uint32_t i = begin; i < end; ++i) {
      const uint32_t p = idx[i];
      const float* c = &centroid[3 * p];
      for (int a = 0; a < 3; ++a) {
        const int b = std::clamp(int((c[a] - cb.lo[a]) * scale[a]), 0, bins - 1);
        Bin& bin = out[a * bins + b];
        bin.box.grow(primBox[p]);
        bin.cbox.grow(c);
        bin.count++;
      }
    }
  }

  void makeLeaf(BNode& n, uint32_t begin, uint32_t end) {
    n.start = begin;
    n.count = end - begin;
  }

  void build(uint32_t nodeIndex, uint32_t begin, uint32_t end, const Aabb& cb, int depth) {
    BNode& node = nodes[nodeIndex];
    const uint32_t n = end - begin;
    if (n == 1) return makeLeaf(node, begin, end);

    if (depth >= kMaxBinaryDepth && n > uint32_t(kMaxLeafPrims)) return medianSplit(nodeIndex, begin, end, depth);

    float scale[3];
    bool flat = true;
    for (int a = 0; a < 3; ++a) {
      const float ext = cb.hi[a] - cb.lo[a];
      // (1 - 2^-20) keeps the largest centroid inside the last bin
      scale[a] = ext > 0 ? float(bins) * (1.0f - 1.0f / 1048576.0f) / ext : 0.0f;
      flat &= !(ext > 0);
    }
    int bestAxis = -1, bestSplit = 0;
    Aabb leftBox, rightBox, leftC, rightC;
    uint32_t leftCount = 0;
    float bestCost = kInf;
    if (!flat) {
      // per-thread scratch: only used before this node recurses
      thread_local std::vector<Bin> binArr;
      thread_local std::vector<float> rightCost;
      binArr.assign(size_t(3) * bins, Bin());
      rightCost.assign(bins, 0.0f);
      if (n >= kParallelBinning) {
        binArr = tbb::parallel_reduce(
            tbb::blocked_range<uint32_t>(begin, end, 16384), std::vector<Bin>(size_t(3) * bins),
            [&](const tbb::blocked_range<uint32_t>& r, std::vector<Bin> acc) {
              binRange(r.begin(), r.end(), cb, scale, acc.data());
              return acc;
            },
            [](std::vector<Bin> a, const std::vector<Bin>& b) {
              for (size_t i = 0; i < a.size(); ++i) {
                a[i].box.grow(b[i].box);
                a[i].cbox.grow(b[i].cbox);
                a[i].count += b[i].count;
              }
              return a;
            });
      } else {
        binRange(begin, end, cb, scale, binArr.data());
      }
      // sweep: cost of splitting between bin i-1 and bin i
      for (int a = 0; a < 3; ++a) {
        if (scale[a] == 0) continue;
        const Bin* b = &binArr[size_t(a) * bins];
        Aabb acc;
        uint32_t cnt = 0;
        for (int i = bins - 1; i >= 1; --i) {
          acc.grow(b[i].box);
          cnt += b[i].count;
          rightCost[i] = acc.area() * float(cnt);
        }
        acc = Aabb();
        cnt = 0;
        for (int i = 1; i < bins; ++i) {
          acc.grow(b[i - 1].box);
          cnt += b[i - 1].count;
          if (cnt == 0 || cnt == n) continue;
          const float cost = acc.area() * float(cnt) + rightCost[i];
          if (cost < bestCost) {
            bestCost = cost;
            bestAxis = a;
            bestSplit = i;
          }
        }
      }
      if (bestAxis >= 0) {
        const Bin* b = &binArr[size_t(bestAxis) * bins];
        for (int i = 0; i < bins; ++i) {
          if (i < bestSplit) {
            leftBox.grow(b[i].box);
            leftC.grow(b[i].cbox);
            leftCount += b[i].count;
          } else {
            rightBox.grow(b[i].box);
            rightC.grow(b[i].cbox);
          }
        }
      }
    }

    const float area = node.box.area();
    const float leafCost = kIntersectCost * float(n) * area;
    const float splitCost = kTraversalCost * area + kIntersectCost * bestCost;
    if (bestAxis < 0 || (n <= uint32_t(kMaxLeafPrims) && leafCost <= splitCost)) {
      if (n <= uint32_t(kMaxLeafPrims)) return makeLeaf(node, begin, end);
      if (bestAxis < 0) {
        // all centroids coincide: split the range in the middle
        leftCount = n / 2;
        leftBox = rightBox = leftC = rightC = Aabb();
        for (uint32_t i = begin; i < end; ++i) {
          Aabb& b = i < begin + leftCount ? leftBox : rightBox;
          Aabb& c = i < begin + leftCount ? leftC : rightC;
          b.grow(primBox[idx[i]]);
          c.grow(&centroid[3 * idx[i]]);
        }
      }
    }
    if (bestAxis >= 0) {
      const int a = bestAxis;
      const float lo = cb.lo[a], s = scale[a];
      std::partition(idx.begin() + begin, idx.begin() + end, [&](uint32_t p) {
        return std::clamp(int((centroid[3 * p + a] - lo) * s), 0, bins - 1) < bestSplit;
      });
    }
    const uint32_t left = nextNode.fetch_add(2);
    node.left = left;
    nodes[left].box = leftBox;
    nodes[left + 1].box = rightBox;
    const uint32_t mid = begin + leftCount;
    if (n >= kParallelSplit) {
      tbb::parallel_invoke([&] { build(left, begin, mid, leftC, depth + 1); },
                           [&] { build(left + 1, mid, end, rightC, depth + 1); });
    } else {
      build(left, begin, mid, leftC, depth + 1);
      build(left + 1, mid, end, rightC, depth + 1);
    }
  }

  // Object-median split on the widest centroid axis (bounds the tree depth where the SAH
  // keeps peeling off a few primitives per level, e.g. geometric series of object sizes).
  void medianSplit(uint32_t nodeIndex, uint32_t begin, uint32_t end, int depth) {
    Aabb cb;
    for (uint32_t i = begin; i < end; ++i) cb.grow(&centroid[3 * idx[i]]);
    int a = 0;
    for (int k = 1; k < 3; ++k)
      if (cb.hi[k] - cb.lo[k] > cb.hi[a] - cb.lo[a]) a = k;
    const uint32_t mid = begin + (end - begin) / 2;
    std::nth_element(idx.begin() + begin, idx.begin() + mid, idx.begin() + end, [&](uint32_t p, uint32_t q) {
      const float cp = centroid[3 * p + a], cq = centroid[3 * q + a];
      return cp < cq || (cp == cq && p < q);
    });
    Aabb lb, rb, lc, rc;
    for (uint32_t i = begin; i < end; ++i) {
      (i < mid ? lb : rb).grow(primBox[idx[i]]);
      (i < mid ? lc : rc).grow(&centroid[3 * idx[i]]);
    }
    const uint32_t left = nextNode.fetch_add(2);
    nodes[nodeIndex].left = left;
    nodes[left].box = lb;
    nodes[left + 1].box = rb;
    build(left, begin, mid, lc, depth + 1);
    build(left + 1, mid, end, rc, depth + 1);
  }
};

void setChild(Bvh8Node& w, int slot, const Aabb& b) {
  w.loX[slot] = b.lo[0]; w.hiX[slot] = b.hi[0];
  w.loY[slot] = b.lo[1]; w.hiY[slot] = b.hi[1];
  w.loZ[slot] = b.lo[2]; w.hiZ[slot] = b.hi[2];
}

struct Collapser {
  const std::vector<BNode>& bn;
  std::vector<Bvh8Node>& out;
  BvhBuildStats& st;
  float rootArea;

  uint32_t collapse(uint32_t bi, int depth) {
    const uint32_t wi = uint32_t(out.size());
    out.emplace_back();
    Bvh8Node& w0 = out.back();
    for (int i = 0; i < 8; ++i) {
      w0.loX[i] = w0.loY[i] = w0.loZ[i] = kInf;
      w0.hiX[i] = w0.hiY[i] = w0.hiZ[i] = -kInf;
      w0.child[i] = 0;
      w0.count[i] = 0;
    }
    w0.numChildren = 0;
    st.maxDepth = std::max(st.maxDepth, depth);
    st.sahCost += kTraversalCost * (rootArea > 0 ? bn[bi].box.area() / rootArea : 1.0f);
    uint32_t kids[8];
    int nk = 0;
    if (bn[bi].count > 0) {
      kids[nk++] = bi;  // a leaf root: one child
    } else {
      kids[nk++] = bn[bi].left;
      kids[nk++] = bn[bi].left + 1;
      while (nk < 8) {
        int best = -1;
        float bestArea = -1;
        for (int i = 0; i < nk; ++i)
          if (bn[kids[i]].count == 0 && bn[kids[i]].box.area() > bestArea) {
            bestArea = bn[kids[i]].box.area();
            best = i;
          }
        if (best < 0) break;
        const uint32_t open = kids[best];
        kids[best] = bn[open].left;
        kids[nk++] = bn[open].left + 1;
      }
    }
    for (int i = 0; i < nk; ++i) {
      const BNode& c = bn[kids[i]];
      uint32_t childRef;
      uint8_t count;
      if (c.count > 0) {
        childRef = c.start;
        count = uint8_t(c.count);
        st.leaves++;
        st.sahCost += kIntersectCost * float(c.count) *
                      (rootArea > 0 ? c.box.area() / rootArea : 1.0f);
      } else {
        childRef = collapse(kids[i], depth + 1);
        count = 0;
      }
      Bvh8Node& w = out[wi];  // out may have grown
      setChild(w, i, c.box);
      w.child[i] = childRef;
      w.count[i] = count;
    }
    out[wi].numChildren = uint8_t(nk);
    return wi;
  }
};

}  // namespace

void Bvh8::build(const BvhInput& in, int bins, int threads) {
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  nodes_.clear();
  prims_.clear();
  stats_ = BvhBuildStats();
  triangleCount_ = uint32_t(in.triangles());
  const uint32_t nTri = triangleCount_;
  const uint32_t n = uint32_t(in.triangles() + in.spheres());
  stats_.primitives = n;
  if (n == 0) return;

  Builder b(in, std::clamp(bins, 2, 256));
  b.primBox.resize(n);
  b.centroid.resize(size_t(3) * n);
  b.idx.resize(n);
  b.nodes.resize(size_t(2) * n);

  tbb::task_arena arena(threads <= 0 ? tbb::task_arena::automatic : threads);
  arena.execute([&] {
    // primitive boxes and centroids
    tbb::parallel_for(tbb::blocked_range<uint32_t>(0, n, 8192), [&](const tbb::blocked_range<uint32_t>& r) {
      for (uint32_t p = r.begin(); p != r.end(); ++p) {
        Aabb box;
        if (p < nTri) {
          const float* v = &in.triVerts[size_t(9) * p];
          box.grow(v);
          box.grow(v + 3);
          box.grow(v + 6);
        } else {
          const float* s = &in.sphereCR[size_t(4) * (p - nTri)];
          for (int a = 0; a < 3; ++a) {
            // round outward so the float box contains the exact sphere
            box.lo[a] = std::nextafter(s[a] - s[3], -kInf);
            box.hi[a] = std::nextafter(s[a] + s[3], kInf);
            box.lo[a] = std::nextafter(box.lo[a], -kInf);
            box.hi[a] = std::nextafter(box.hi[a], kInf);
          }
        }
        b.primBox[p] = box;
        for (int a = 0; a < 3; ++a) b.centroid[3 * p + a] = 0.5f * (box.lo[a] + box.hi[a]);
        b.idx[p] = p;
      }
    });
    Aabb root, cb;
    for (uint32_t p = 0; p < n; ++p) {
      root.grow(b.primBox[p]);
      cb.grow(&b.centroid[3 * p]);
    }
    b.nodes[0].box = root;
    b.build(0, 0, n, cb, 0);

    // primitives in leaf order
    prims_.resize(n);
    tbb::parallel_for(tbb::blocked_range<uint32_t>(0, n, 8192), [&](const tbb::blocked_range<uint32_t>& r) {
      for (uint32_t i = r.begin(); i != r.end(); ++i) {
        const uint32_t p = b.idx[i];
        PrimRef& pr = prims_[i];
        pr.id = p;
        if (p < nTri) {
          const float* v = &in.triVerts[size_t(9) * p];
          for (int a = 0; a < 3; ++a) {
            pr.v0[a] = v[a];
            pr.v1[a] = v[3 + a];
            pr.v2[a] = v[6 + a];
          }
        } else {
          const float* s = &in.sphereCR[size_t(4) * (p - nTri)];
          for (int a = 0; a < 3; ++a) {
            pr.v0[a] = s[a];
            pr.v1[a] = pr.v2[a] = 0;
          }
          pr.v1[0] = s[3];
        }
      }
    });
  });
  for (int a = 0; a < 3; ++a) {
    lo_[a] = b.nodes[0].box.lo[a];
    hi_[a] = b.nodes[0].box.hi[a];
  }
  stats_.binaryNodes = b.nextNode.load();

  nodes_.reserve(b.nextNode.load() / 4 + 1);
  Collapser c{b.nodes, nodes_, stats_, b.nodes[0].box.area()};
  c.collapse(0, 1);
  stats_.nodes = nodes_.size();
  stats_.avgLeafSize = stats_.leaves ? double(n) / double(stats_.leaves) : 0;
  stats_.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
}

}  // namespace tegel

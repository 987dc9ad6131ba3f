// Binned SAH build (Wald 2007) of a binary BVH, in parallel with oneTBB (parallel binning on
// big nodes, parallel_invoke on the two halves), then a greedy collapse into Bvh8: each wide
// node starts from a binary node's two children and repeatedly opens the inner child with
// the largest surface area until it has 8 children (Wald, Benthin and Boulos 2008).
// Binning works on 4-float boxes (SSE on x86, plain arrays elsewhere): per primitive one
// vector computes the bin of all three axes, and each bin grows by one min and one max.
// Bins keep only bounds and counts; the children's centroid bounds come out of the
// partition loop (as in Wald 2007). Primitive boxes move with their ids during
// partitioning, so every pass reads memory in order; the big arrays live on transparent
// huge pages and are not zero-filled (see HugePageAllocator in bvh.h); the leaf-ordered
// primitives and the per-leaf SoA blocks are written in one parallel pass over the leaves.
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
#include <cstring>
#include <limits>
#include <memory>
#include <utility>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace tegel {

namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();
// SAH constants: a wide-node visit (256-byte node, 8-lane box test, ordering, stack) costs
// about three triangle tests; leaves (at most 8) are split while that lowers the expected
// cost. Against Ct = 1 on terrain.json: leaves of ~2 triangles made 3.5-child wide nodes and
// twice the memory traffic, and packets (whose leaf tests run 16 rays at once) were much
// slower (bench/embree).
constexpr float kTraversalCost = 3.0f;
constexpr float kIntersectCost = 1.0f;
// Ranges bigger than this are binned with parallel_reduce and split with parallel_invoke;
// below it a task costs more than it saves.
constexpr uint32_t kParallelBinning = 65536;
constexpr uint32_t kParallelSplit = 4096;
constexpr int kMaxBins = 256;

// x, y, z and an unused lane.
struct alignas(16) F4 {
#if defined(__SSE2__)
  __m128 v;
  static F4 set(float x, float y, float z) { return {_mm_set_ps(0.0f, z, y, x)}; }
  static F4 splat(float x) { return {_mm_set1_ps(x)}; }
  friend F4 min(F4 a, F4 b) { return {_mm_min_ps(a.v, b.v)}; }
  friend F4 max(F4 a, F4 b) { return {_mm_max_ps(a.v, b.v)}; }
  friend F4 operator+(F4 a, F4 b) { return {_mm_add_ps(a.v, b.v)}; }
  friend F4 operator-(F4 a, F4 b) { return {_mm_sub_ps(a.v, b.v)}; }
  friend F4 operator*(F4 a, F4 b) { return {_mm_mul_ps(a.v, b.v)}; }
  float operator[](int i) const { return v[i]; }  // GCC/Clang vector subscript
  // truncated integer lanes
  void toInt(int32_t* out) const { _mm_storeu_si128(reinterpret_cast<__m128i*>(out), _mm_cvttps_epi32(v)); }
#else
  float f[4];
  static F4 set(float x, float y, float z) { return {{x, y, z, 0.0f}}; }
  static F4 splat(float x) { return {{x, x, x, x}}; }
  template <class Op>
  static F4 map(F4 a, F4 b, Op op) {
    return {{op(a.f[0], b.f[0]), op(a.f[1], b.f[1]), op(a.f[2], b.f[2]), op(a.f[3], b.f[3])}};
  }
  friend F4 min(F4 a, F4 b) { return map(a, b, [](float x, float y) { return y < x ? y : x; }); }
  friend F4 max(F4 a, F4 b) { return map(a, b, [](float x, float y) { return y > x ? y : x; }); }
  friend F4 operator+(F4 a, F4 b) { return map(a, b, [](float x, float y) { return x + y; }); }
  friend F4 operator-(F4 a, F4 b) { return map(a, b, [](float x, float y) { return x - y; }); }
  friend F4 operator*(F4 a, F4 b) { return map(a, b, [](float x, float y) { return x * y; }); }
  float operator[](int i) const { return f[i]; }
  void toInt(int32_t* out) const {
    for (int i = 0; i < 4; ++i) out[i] = int32_t(f[i]);
  }
#endif
};

struct Box4 {
  F4 lo, hi;
  static Box4 empty() { return {F4::splat(kInf), F4::splat(-kInf)}; }
  void grow(const Box4& b) {
    lo = min(lo, b.lo);
    hi = max(hi, b.hi);
  }
  void grow(F4 p) {
    lo = min(lo, p);
    hi = max(hi, p);
  }
  bool valid() const { return lo[0] <= hi[0]; }
  float area() const { return valid() ? areaNonEmpty() : 0.0f; }
  // area() of a box known to be non-empty (the SAH sweep), the same float operations in
  // the same order, without lane extractions through memory
  float areaNonEmpty() const {
#if defined(__SSE2__)
    const __m128 d = _mm_sub_ps(hi.v, lo.v);
    const __m128 p = _mm_mul_ps(d, _mm_shuffle_ps(d, d, _MM_SHUFFLE(3, 0, 2, 1)));  // dx dy, dy dz, dz dx
    const __m128 s = _mm_add_ss(_mm_add_ss(p, _mm_shuffle_ps(p, p, _MM_SHUFFLE(1, 1, 1, 1))), _mm_movehl_ps(p, p));
    return 2.0f * _mm_cvtss_f32(s);
#else
    const F4 d = hi - lo;
    const float dx = d[0], dy = d[1], dz = d[2];
    return 2.0f * (dx * dy + dy * dz + dz * dx);
#endif
  }
};

struct Aabb {
  float lo[3] = {kInf, kInf, kInf};
  float hi[3] = {-kInf, -kInf, -kInf};
  Aabb() = default;
  explicit Aabb(const Box4& b) {
    for (int a = 0; a < 3; ++a) {
      lo[a] = b.lo[a];
      hi[a] = b.hi[a];
    }
  }
  bool valid() const { return lo[0] <= hi[0]; }
  float area() const {
    if (!valid()) return 0;
    const float dx = hi[0] - lo[0], dy = hi[1] - lo[1], dz = hi[2] - lo[2];
    return 2.0f * (dx * dy + dy * dz + dz * dx);
  }
};

// Box of a binary node, without default initialisers (see BNode).
struct NodeBox {
  float lo[3], hi[3];
  NodeBox& operator=(const Aabb& b) {
    for (int a = 0; a < 3; ++a) {
      lo[a] = b.lo[a];
      hi[a] = b.hi[a];
    }
    return *this;
  }
  float area() const {
    if (!(lo[0] <= hi[0])) return 0;
    const float dx = hi[0] - lo[0], dy = hi[1] - lo[1], dz = hi[2] - lo[2];
    return 2.0f * (dx * dy + dy * dz + dz * dx);
  }
};

// Binary node; no default initialisers, so the node array (allocated for the worst case of
// 2n - 1 nodes, about n used) is not touched, or faulted in, before use.
struct BNode {
  NodeBox box;
  uint32_t left;   // index of the left child; right = left + 1 (inner nodes)
  uint32_t start;  // leaf range in the index array
  uint32_t count;  // > 0: leaf
};

struct Bin {
  Box4 box;
  uint32_t count;
};

struct Bins {
  Bin b[3][kMaxBins];
  void clear(int n) {
    for (int a = 0; a < 3; ++a)
      for (int i = 0; i < n; ++i) b[a][i] = {Box4::empty(), 0};
  }
};

struct Builder {
  int bins;
  // Primitive boxes and ids by position: partitioning moves the boxes along with the ids,
  // so binning and partitioning read memory in order at every level (no gather through
  // the id; Embree's PrimRef arrays). Doubled centroids are lo + hi, computed when needed.
  BvhArray<Box4> box;
  BvhArray<uint32_t> idx;
  BvhArray<BNode> nodes;
  std::atomic<uint32_t> nextNode{1};

  explicit Builder(int nb) : bins(nb) {}

  F4 c2(uint32_t pos) const { return box[pos].lo + box[pos].hi; }

  // Bin coordinate of a doubled centroid on axis a, as a float in [0, bins - 1]; the same
  // operations in binning (all axes at once) and partitioning (one axis).
  static F4 binCoord(F4 c, F4 lo, F4 scale, F4 top) { return min(max((c - lo) * scale, F4::splat(0.0f)), top); }

  void binRange(uint32_t begin, uint32_t end, int nb, F4 lo, F4 scale, Bins& out) const {
    const F4 top = F4::splat(float(nb - 1));
    for (uint32_t i = begin; i < end; ++i) {
      alignas(16) int32_t b[4];
      const Box4& pb = box[i];
      binCoord(pb.lo + pb.hi, lo, scale, top).toInt(b);
      for (int a = 0; a < 3; ++a) {
        Bin& bin = out.b[a][b[a]];
        bin.box.grow(pb);
        bin.count++;
      }
    }
  }

  void build(uint32_t nodeIndex, uint32_t begin, uint32_t end, const Box4& cb, int depth) {
    BNode& node = nodes[nodeIndex];
    const uint32_t n = end - begin;
    node.count = 0;
    if (n == 1) {
      node.start = begin;
      node.count = 1;
      return;
    }
    if (depth >= kMaxBinaryDepth && n > uint32_t(kMaxLeafPrims)) return medianSplit(nodeIndex, begin, end, depth);

    // bins over the (doubled) centroid bounds; (1 - 2^-20) keeps the largest inside.
    // Small ranges get fewer bins, 4 + n / 20 (Embree's BinMapping): most nodes are small,
    // and their bin clearing and sweep cost more than the binning itself
    const int nb = std::min(bins, int(4.0f + 0.05f * float(n)));
    float scale[3];
    bool flat = true;
    for (int a = 0; a < 3; ++a) {
      const float ext = cb.hi[a] - cb.lo[a];
      scale[a] = ext > 0 ? float(nb) * (1.0f - 1.0f / 1048576.0f) / ext : 0.0f;
      flat &= !(ext > 0);
    }
    const F4 lo4 = cb.lo, scale4 = F4::set(scale[0], scale[1], scale[2]);
    int bestAxis = -1, bestSplit = 0;
    Box4 leftBox = Box4::empty(), rightBox = Box4::empty();
    float bestCost = kInf;
    if (!flat) {
      // per-thread scratch: only used before this node recurses
      thread_local std::unique_ptr<Bins> scratch;
      if (!scratch) scratch = std::make_unique<Bins>();
      Bins& bn = *scratch;
      bn.clear(nb);
      if (n >= kParallelBinning) {
        auto merged = tbb::parallel_reduce(
            tbb::blocked_range<uint32_t>(begin, end, 16384), std::shared_ptr<Bins>(),
            [&](const tbb::blocked_range<uint32_t>& r, std::shared_ptr<Bins> acc) {
              if (!acc) {
                acc = std::make_shared<Bins>();
                acc->clear(nb);
              }
              binRange(r.begin(), r.end(), nb, lo4, scale4, *acc);
              return acc;
            },
            [&](std::shared_ptr<Bins> a, const std::shared_ptr<Bins>& b) {
              if (!a) return b;
              if (!b) return a;
              for (int ax = 0; ax < 3; ++ax)
                for (int i = 0; i < nb; ++i) {
                  a->b[ax][i].box.grow(b->b[ax][i].box);
                  a->b[ax][i].count += b->b[ax][i].count;
                }
              return a;
            });
        for (int ax = 0; ax < 3; ++ax)
          for (int i = 0; i < nb; ++i) bn.b[ax][i] = merged->b[ax][i];
      } else {
        binRange(begin, end, nb, lo4, scale4, bn);
      }
      // sweep: cost of splitting between bin i-1 and bin i
      float rightCost[kMaxBins];
      for (int a = 0; a < 3; ++a) {
        if (scale[a] == 0) continue;
        const Bin* b = bn.b[a];
        Box4 acc = Box4::empty();
        uint32_t cnt = 0;
        // (an empty right side gives NaN here: only read for splits that leave the left
        // side all n, which are skipped)
        for (int i = nb - 1; i >= 1; --i) {
          acc.grow(b[i].box);
          cnt += b[i].count;
          rightCost[i] = acc.areaNonEmpty() * float(cnt);
        }
        acc = Box4::empty();
        cnt = 0;
        for (int i = 1; i < nb; ++i) {
          acc.grow(b[i - 1].box);
          cnt += b[i - 1].count;
          if (cnt == 0 || cnt == n) continue;
          const float cost = acc.areaNonEmpty() * float(cnt) + rightCost[i];
          if (cost < bestCost) {
            bestCost = cost;
            bestAxis = a;
            bestSplit = i;
          }
        }
      }
      if (bestAxis >= 0)
        for (int i = 0; i < nb; ++i) (i < bestSplit ? leftBox : rightBox).grow(bn.b[bestAxis][i].box);
    }

    const float area = node.box.area();
    const float leafCost = kIntersectCost * float(n) * area;
    const float splitCost = kTraversalCost * area + kIntersectCost * bestCost;
    if (n <= uint32_t(kMaxLeafPrims) && (bestAxis < 0 || leafCost <= splitCost)) {
      node.start = begin;
      node.count = n;
      return;
    }
    if (bestAxis < 0) return medianSplit(nodeIndex, begin, end, depth);

    // partition (Hoare), growing the children's centroid bounds on the way
    const int a = bestAxis;
    // int(clamp(x, 0, bins - 1)) < bestSplit <=> x < bestSplit (1 <= bestSplit <= bins - 1,
    // x finite): the bins' own assignment, without the clamp, conversion or a lane
    // extraction; the centroid coordinate is the same float sum as lane a of lo + hi
    const float loA = cb.lo[a], sA = scale[a], splitA = float(bestSplit);
    auto isLeft = [&](uint32_t pos) {
      const float* bx = reinterpret_cast<const float*>(&box[pos]);
      return ((bx[a] + bx[4 + a]) - loA) * sA < splitA;
    };
    Box4 leftC = Box4::empty(), rightC = Box4::empty();
    uint32_t i = begin, j = end;
    while (true) {
      while (i < j && isLeft(i)) leftC.grow(c2(i++));
      while (i < j && !isLeft(j - 1)) rightC.grow(c2(--j));
      if (i >= j) break;
      std::swap(idx[i], idx[j - 1]);
      std::swap(box[i], box[j - 1]);
    }
    const uint32_t mid = i;
    split(nodeIndex, begin, mid, end, Aabb(leftBox), Aabb(rightBox), leftC, rightC, depth);
  }

  void split(uint32_t nodeIndex, uint32_t begin, uint32_t mid, uint32_t end, const Aabb& lb, const Aabb& rb,
             const Box4& lc, const Box4& rc, int depth) {
    const uint32_t left = nextNode.fetch_add(2);
    nodes[nodeIndex].left = left;
    nodes[nodeIndex].count = 0;
    nodes[left].box = lb;
    nodes[left + 1].box = rb;
    if (end - begin >= kParallelSplit) {
      tbb::parallel_invoke([&] { build(left, begin, mid, lc, depth + 1); },
                           [&] { build(left + 1, mid, end, rc, depth + 1); });
    } else {
      build(left, begin, mid, lc, depth + 1);
      build(left + 1, mid, end, rc, depth + 1);
    }
  }

  // Object-median split on the widest centroid axis: bounds the tree depth where the SAH
  // keeps peeling off a few primitives per level (e.g. geometric series of object sizes),
  // and splits ranges whose centroids all coincide.
  void medianSplit(uint32_t nodeIndex, uint32_t begin, uint32_t end, int depth) {
    Box4 cb = Box4::empty();
    for (uint32_t i = begin; i < end; ++i) cb.grow(c2(i));
    int a = 0;
    for (int k = 1; k < 3; ++k)
      if (cb.hi[k] - cb.lo[k] > cb.hi[a] - cb.lo[a]) a = k;
    const uint32_t mid = begin + (end - begin) / 2;
    // positions ordered by (centroid, id), then boxes and ids moved into that order
    std::vector<uint32_t> perm(end - begin);
    for (uint32_t i = begin; i < end; ++i) perm[i - begin] = i;
    std::nth_element(perm.begin(), perm.begin() + (mid - begin), perm.end(), [&](uint32_t p, uint32_t q) {
      const float cp = c2(p)[a], cq = c2(q)[a];
      return cp < cq || (cp == cq && idx[p] < idx[q]);
    });
    {
      std::vector<Box4> tb(perm.size());
      std::vector<uint32_t> ti(perm.size());
      for (size_t k = 0; k < perm.size(); ++k) {
        tb[k] = box[perm[k]];
        ti[k] = idx[perm[k]];
      }
      std::copy(tb.begin(), tb.end(), box.begin() + begin);
      std::copy(ti.begin(), ti.end(), idx.begin() + begin);
    }
    Box4 lb = Box4::empty(), rb = Box4::empty(), lc = Box4::empty(), rc = Box4::empty();
    for (uint32_t i = begin; i < end; ++i) {
      (i < mid ? lb : rb).grow(box[i]);
      (i < mid ? lc : rc).grow(c2(i));
    }
    split(nodeIndex, begin, mid, end, Aabb(lb), Aabb(rb), lc, rc, depth);
  }
};

void setChild(Bvh8Node& w, int slot, const NodeBox& b) {
  w.loX[slot] = b.lo[0]; w.hiX[slot] = b.hi[0];
  w.loY[slot] = b.lo[1]; w.hiY[slot] = b.hi[1];
  w.loZ[slot] = b.lo[2]; w.hiZ[slot] = b.hi[2];
}

struct Collapser {
  const BNode* bn;
  BvhArray<Bvh8Node>& out;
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
  leaf_.clear();
  stats_ = BvhBuildStats();
  triangleCount_ = uint32_t(in.triangles());
  const uint32_t nTri = triangleCount_;
  const uint32_t n = uint32_t(in.triangles() + in.spheres());
  stats_.primitives = n;
  if (n == 0) return;

  Builder b(std::clamp(bins, 2, kMaxBins));
  b.box.resize(n);
  b.idx.resize(n);
  b.nodes.resize(size_t(2) * n);  // default-initialised: untouched until used

  Clock::time_point tA, tB;
  tbb::task_arena arena(threads <= 0 ? tbb::task_arena::automatic : threads);
  arena.execute([&] {
    // primitive boxes and centroids, and their bounds
    struct Bounds {
      Box4 box = Box4::empty(), cb = Box4::empty();
    };
    const Bounds all = tbb::parallel_reduce(
        tbb::blocked_range<uint32_t>(0, n, 8192), Bounds(),
        [&](const tbb::blocked_range<uint32_t>& r, Bounds acc) {
          for (uint32_t p = r.begin(); p != r.end(); ++p) {
            Box4 box = Box4::empty();
            if (p < nTri) {
              const float* v = &in.triVerts[size_t(9) * p];
              for (int k = 0; k < 3; ++k) box.grow(F4::set(v[3 * k], v[3 * k + 1], v[3 * k + 2]));
            } else {
              const float* s = &in.sphereCR[size_t(4) * (p - nTri)];
              float lo[3], hi[3];
              for (int a = 0; a < 3; ++a) {
                // rounded outward twice: the float box contains the exact sphere
                lo[a] = std::nextafter(std::nextafter(s[a] - s[3], -kInf), -kInf);
                hi[a] = std::nextafter(std::nextafter(s[a] + s[3], kInf), kInf);
              }
              box = {F4::set(lo[0], lo[1], lo[2]), F4::set(hi[0], hi[1], hi[2])};
            }
            b.box[p] = box;
            b.idx[p] = p;
            acc.box.grow(box);
            acc.cb.grow(box.lo + box.hi);
          }
          return acc;
        },
        [](Bounds x, const Bounds& y) {
          x.box.grow(y.box);
          x.cb.grow(y.cb);
          return x;
        });
    b.nodes[0].box = Aabb(all.box);
    tA = Clock::now();
    b.build(0, 0, n, all.cb, 0);
    tB = Clock::now();

  });
  for (int a = 0; a < 3; ++a) {
    lo_[a] = b.nodes[0].box.lo[a];
    hi_[a] = b.nodes[0].box.hi[a];
  }
  stats_.binaryNodes = b.nextNode.load();

  nodes_.reserve(b.nextNode.load() / 4 + 1);
  Collapser c{b.nodes.data(), nodes_, stats_, b.nodes[0].box.area()};
  c.collapse(0, 1);
  const auto tC = Clock::now();
  // primitives in leaf order and the per-leaf SoA blocks (see bvh.h), one pass over the
  // leaves: every leaf is a child slot of exactly one wide node, and the leaves tile
  // [0, n), so every element is written (the arrays are not zero-filled first)
  prims_.resize(n);
  leaf_.resize(size_t(kLeafFloats) * n + kLeafPad);
  std::fill(leaf_.end() - kLeafPad, leaf_.end(), 0.0f);
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<size_t>(0, nodes_.size(), 512), [&](const tbb::blocked_range<size_t>& r) {
      for (size_t ni = r.begin(); ni != r.end(); ++ni) {
        const Bvh8Node& w = nodes_[ni];
        for (int ch = 0; ch < w.numChildren; ++ch) {
          const uint32_t cnt = w.count[ch];
          if (cnt == 0) continue;
          const uint32_t first = w.child[ch];
          float* blk = leaf_.data() + size_t(kLeafFloats) * first;
          for (uint32_t k = 0; k < cnt; ++k) {
            const uint32_t p = b.idx[first + k];
            PrimRef& pr = prims_[first + k];
            pr.id = p;
            if (p < nTri) {
              const float* v = &in.triVerts[size_t(9) * p];
              for (int a = 0; a < 3; ++a) {
                pr.v0[a] = v[a];
                pr.v1[a] = v[3 + a];
                pr.v2[a] = v[6 + a];
              }
            } else {
              const float* sp = &in.sphereCR[size_t(4) * (p - nTri)];
              for (int a = 0; a < 3; ++a) {
                pr.v0[a] = sp[a];
                pr.v1[a] = pr.v2[a] = 0;
              }
              pr.v1[0] = sp[3];
            }
            for (int a = 0; a < 3; ++a) {
              blk[a * cnt + k] = pr.v0[a];
              blk[(3 + a) * cnt + k] = pr.v1[a];
              blk[(6 + a) * cnt + k] = pr.v2[a];
            }
            std::memcpy(&blk[9 * cnt + k], &pr.id, sizeof(float));
          }
        }
      }
    });
  });
  const auto tD = Clock::now();
  const auto secs = [](Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double>(b - a).count(); };
  stats_.setupSeconds = secs(t0, tA);
  stats_.binarySeconds = secs(tA, tB);
  stats_.collapseSeconds = secs(tB, tC);
  stats_.leafSeconds = secs(tC, tD);
  stats_.nodes = nodes_.size();
  stats_.avgLeafSize = stats_.leaves ? double(n) / double(stats_.leaves) : 0;
  stats_.seconds = secs(t0, Clock::now());
}

}  // namespace tegel

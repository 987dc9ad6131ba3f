// The hierarchical z-buffer rasterizer backend (see raster_backend.h; conventions in
// raster_internal.h).
//
// prepare(): every mesh and every sphere (tessellated as an icosphere, level from
//   RasterConfig::tessellation or the sphere's `tessellation`) is gathered into flat arrays:
//   world positions (double), normals and face normals (float), indices, per-triangle
//   material and shading model. Zero vertex normals fall back to a face normal (Phong:
//   the triangle's own face normal; Gouraud: the face normal of the first triangle that
//   uses the vertex).
// beginFrame(): vertex stage (one SIMD pass over the world positions: p - eye in double,
//   then float, projection, snapping, clip flags; in parallel over vertex blocks), Gouraud vertex colours (shadeBatch once per vertex),
//   then culling, clipping and binning in chunks of triangles in parallel; chunk bins
//   are concatenated in chunk order, so every tile lists its triangles in scene order
//   whatever the thread count and timing.
// renderTile(): per sample layer (spp), the SIMD visibility rasterizer fills depth and
//   triangle ids; then every visible sample is reconstructed exactly (the pixel's ray is
//   intersected with the visible triangle, as the ray tracers do, giving the perspective-
//   correct barycentrics and the position) and shaded once: Phong per sample through
//   shadeBatch (interpolated, renormalised normal), flat through shadeBatch at the
//   triangle's centroid with its face normal (one colour per triangle, as the reference
//   backend defines it), Gouraud by interpolating the vertex colours. Samples average with
//   a box filter; fb.depth is the view depth of the nearest sample.
#include "raster/raster_backend.h"

#include "core/sampling.h"

#include "core/geometry.h"
#include "core/memory.h"
#include "core/shading.h"
#include "raster/clip.h"
#include "raster/frontend.h"
#include "raster/raster_internal.h"

#include <algorithm>
#include <cstring>
#if defined(__SSE__)
#include <immintrin.h>
#endif
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>

namespace tegel {
namespace {

using namespace raster;
using Clock = std::chrono::steady_clock;

constexpr size_t kVertexGrain = 16384;  // at most this many vertices per vertex-stage task
// Triangles per binning chunk: at most kChunkTriangles, at least kMinChunkTriangles, else
// about nTris / kChunksWanted, a function of the triangle count only (not of the threads).
// The bins list every tile's triangles in scene order for any chunking; what the chunk size
// decides is the balance: a fixed 16384 gave the 69k-triangle bunny 5 chunks, 3 on one
// worker and 2 on the other.
constexpr size_t kChunkTriangles = 16384;
constexpr size_t kMinChunkTriangles = 2048;
constexpr size_t kChunksWanted = 32;

// Sample positions per pixel, offsets from the pixel centre in fixed units (1/256 pixel).
struct SamplePattern {
  std::vector<std::pair<int32_t, int32_t>> offsets;
  std::string name;
};

SamplePattern makePattern(int spp) {
  // the fixed pattern of core/sampling.h (its offsets are on this backend's 1/256 grid)
  SamplePattern p;
  p.offsets = fixedPatternOffsets(spp);
  if (spp <= 1) p.name = "1 sample at the pixel centre";
  else if (spp == 2) p.name = "2x diagonal (D3D standard: +-1/4 pixel), box filter";
  else if (spp == 4) p.name = "4x rotated grid (D3D standard 4x), box filter";
  else p.name = std::to_string(spp) + "x n-rooks (x = (k+1/2)/n, y = frac((k+1/2) * golden ratio)), box filter";
  return p;
}

// Per-thread scratch for one tile (reused; grows to the largest tile seen).
struct TileScratch {
  std::vector<float> depth, blockFar;
  std::vector<uint8_t> touched;
  std::vector<uint32_t> id, coverage;
  std::vector<float> accR, accG, accB, nearest, viewDepth, covered2;
  std::vector<float> colR, colG, colB;  // this layer's sample colours
  std::vector<uint32_t> covered;
  SampleBuffer samples;
  std::vector<uint32_t> samplePixel;
  std::vector<float> rowRgb, rowDepth;  // one framebuffer row of the tile, before streaming
};
thread_local TileScratch tlsScratch;

// Per-thread output of the binning stage's triangle filter (one chunk at a time).
struct FilterScratch {
  std::vector<uint32_t> tri, kind, rectX, rectY;
  void resize(size_t n) {
    if (tri.size() >= n) return;
    for (auto* v : {&tri, &kind, &rectX, &rectY}) v->resize(n);
  }
};
thread_local FilterScratch tlsFilter;

// Copies n floats into the framebuffer with non-temporal stores where the destination is
// 16-byte aligned: every pixel of the frame is written exactly once and read only after the
// frame (image output), so fetching the lines first (read-for-ownership) would double the
// memory traffic of a 1080p frame's 32 MB of colour and depth. renderTile ends with an
// sfence so the stores are visible before the tile is reported done.
inline void streamCopy(float* dst, const float* src, size_t n) {
#if defined(__SSE__)
  if ((reinterpret_cast<uintptr_t>(dst) & 15) == 0) {
    size_t i = 0;
    for (; i + 4 <= n; i += 4) _mm_stream_ps(dst + i, _mm_loadu_ps(src + i));
    for (; i < n; ++i) dst[i] = src[i];
    return;
  }
#endif
  std::memcpy(dst, src, n * sizeof(float));
}

// A chunk's kept triangles, in triangle order: the first `cap` records in the chunk's own
// slice of the shared pools (one slot per triangle of the chunk: one large allocation, in
// huge pages, written in place), the rest (clipped triangles emit up to 7) in `extra*`.
struct ChunkBins {
  BinnedTri* tris = nullptr;  // pool slice
  uint64_t* rects = nullptr;  // tile rectangle per record: tx0 | ty0 << 16 | tx1 << 32 | ty1 << 48
  size_t cap = 0, count = 0;
  std::vector<BinnedTri> extraTris;
  std::vector<uint64_t> extraRects;
  std::vector<uint32_t> tileCount;
  Counters counters;
  uint64_t missed = 0;  // on screen but covering no sample position
  void push(const BinnedTri& t, uint64_t rect) {
    if (count < cap) {
      tris[count] = t;
      rects[count] = rect;
    } else {
      extraTris.push_back(t);
      extraRects.push_back(rect);
    }
    ++count;
  }
  const BinnedTri& tri(size_t k) const { return k < cap ? tris[k] : extraTris[k - cap]; }
  uint64_t rect(size_t k) const { return k < cap ? rects[k] : extraRects[k - cap]; }
};

class RasterBackend final : public Backend {
 public:
  explicit RasterBackend(const RasterConfig& cfg) : cfg_(cfg) {}
  const char* name() const override { return "raster"; }
  // spp 1 without the coverage debug: every pixel's colour and depth are written by
  // renderTile; depth-only keeps the colour (and cost) as they were, like a GL depth pass
  // with colour writes masked (bench/peers compares against exactly that).
  bool writesCost() const override { return cfg_.coverageDebug; }  // coverage counts
  uint32_t unclearedChannels() const override {
    if (cfg_.coverageDebug) return 0;
    const bool single = pattern_.offsets.size() == 1;
    if (cfg_.depthOnly) return kChannelRgb | kChannelCost | (single ? kChannelDepth : 0);
    return single ? kChannelRgb | kChannelDepth : 0;
  }

  void prepare(const Scene& scene, const RenderOptions& opt, EffectSet& effects,
               RenderStats& stats) override {
    scene_ = &scene;
    opt_ = opt;
    stats.counterGroup = &rasterCounterGroup();
    background_ = Vec3f(scene.image.background);
    const char* why = "the z-buffer does local lighting only";
    for (Effect e : {kShadows, kReflection, kRefraction})
      if (effects.mask & e) effects.drop(e, why);
    effectMask_ = effects.mask & (kSpecular | kChecker);
    pattern_ = makePattern(opt.spp);

    auto modelOf = [&](uint32_t material) {
      if (opt.shadingForced || material >= scene.materials.size()) return opt.shading;
      return scene.materials[material].shading.value_or(opt.shading);
    };
    cullObjects_.clear();
    // flat centroids and Gouraud vertices take their checker cell from double world
    // positions (ShadingSetup::solidVariant; the variants' indices do not depend on the
    // per-frame origin)
    const ShadingSetup cells = ShadingSetup::make(scene, opt.specular, opt.math, Vec3(0.0));
    auto addMesh = [&](const Mesh& m, ShadingModel model) {
      const uint32_t base = uint32_t(wx_.size());
      {  // for render.cull_backfaces "auto" (cullFlags)
        CullObject co{indices_.size(), indices_.size() + m.indices.size(), m.closed,
                      Vec3(std::numeric_limits<double>::max()), Vec3(-std::numeric_limits<double>::max())};
        for (const Vec3& p : m.positions) co.lo = glm::min(co.lo, p), co.hi = glm::max(co.hi, p);
        cullObjects_.push_back(co);
      }
      for (size_t i = 0; i < m.positions.size(); ++i) {
        wx_.push_back(m.positions[i].x);
        wy_.push_back(m.positions[i].y);
        wz_.push_back(m.positions[i].z);
        const Vec3 n = i < m.normals.size() ? m.normals[i] : Vec3(0);
        nx_.push_back(float(n.x));
        ny_.push_back(float(n.y));
        nz_.push_back(float(n.z));
        vertMaterial_.push_back(model == ShadingModel::Gouraud ? cells.solidVariant(m.material, m.positions[i])
                                                               : m.material);
      }
      if (model == ShadingModel::Gouraud) gouraudRanges_.push_back({base, uint32_t(wx_.size())});
      for (const auto& t : m.indices) {
        const std::array<uint32_t, 3> g = {t[0] + base, t[1] + base, t[2] + base};
        const Vec3 &a = m.positions[t[0]], &b = m.positions[t[1]], &c = m.positions[t[2]];
        Vec3 fn = glm::cross(b - a, c - a);
        const double len = glm::length(fn);
        fn = len > 0 ? fn / len : Vec3(0, 0, 1);
        bool zeroNormal = false;
        for (int k = 0; k < 3; ++k) {
          const uint32_t v = g[k];
          if (nx_[v] == 0 && ny_[v] == 0 && nz_[v] == 0) {
            zeroNormal = true;
            if (model == ShadingModel::Gouraud) {  // first user's face normal
              nx_[v] = float(fn.x); ny_[v] = float(fn.y); nz_[v] = float(fn.z);
            }
          }
        }
        indices_.push_back(g);
        triMaterial_.push_back(model == ShadingModel::Flat ? cells.solidVariant(m.material, (a + b + c) / 3.0)
                                                           : m.material);
        triModel_.push_back(model == ShadingModel::Phong && zeroNormal ? kModelPhongFace : uint32_t(model));
        fnx_.push_back(float(fn.x));
        fny_.push_back(float(fn.y));
        fnz_.push_back(float(fn.z));
      }
    };
    std::vector<Mesh> spheres;
    for (const Sphere& s : scene.spheres) {
      const int level = cfg_.tessellation >= 0 ? cfg_.tessellation : s.tessellation;
      spheres.push_back(tessellateSphere(s, std::max(0, std::min(level, 10))));
    }
    // every array at its final size up front: growing them by doubling touched (and had the
    // kernel zero) about twice the memory, a third of prepare for the 1M-triangle terrain
    size_t nv = 0, nt = 0;
    for (const Mesh& m : scene.meshes) nv += m.positions.size(), nt += m.indices.size();
    for (const Mesh& m : spheres) nv += m.positions.size(), nt += m.indices.size();
    for (auto* v : {&wx_, &wy_, &wz_}) v->reserve(nv);
    for (auto* v : {&nx_, &ny_, &nz_}) v->reserve(nv + kMaxLanes);
    vertMaterial_.reserve(nv + kMaxLanes);
    indices_.reserve(nt);
    triMaterial_.reserve(nt);
    triModel_.reserve(nt);
    for (auto* v : {&fnx_, &fny_, &fnz_}) v->reserve(nt);
    for (const Mesh& m : scene.meshes) addMesh(m, modelOf(m.material));
    // analytic spheres shade with their (exact at the vertices) normals, as the ray tracers
    // shade the analytic surface, whatever the shading model
    for (const Mesh& m : spheres) addMesh(m, ShadingModel::Phong);
    // pad per-vertex arrays so shadeBatch may read whole SIMD groups past any range
    nVerts_ = wx_.size();
    for (auto* v : {&nx_, &ny_, &nz_}) v->resize(nVerts_ + kMaxLanes, 0.f);
    vertMaterial_.resize(nVerts_ + kMaxLanes, 0);
    triInfo_.resize(4 * indices_.size());
    for (size_t t = 0; t < indices_.size(); ++t) {
      for (int k = 0; k < 3; ++k) triInfo_[4 * t + k] = indices_[t][k];
      triInfo_[4 * t + 3] = triMaterial_[t] << 2 | triModel_[t];
    }
    attr_.assign((nVerts_ + 1) * kAttrStride, 0.f);
    for (size_t i = 0; i < nVerts_; ++i) {  // normals (Gouraud meshes: colours, per frame)
      attr_[i * kAttrStride + 3] = nx_[i];
      attr_[i * kAttrStride + 4] = ny_[i];
      attr_[i * kAttrStride + 5] = nz_[i];
    }
    // scene bounds, for the per-frame near plane (beginFrame)
    boxLo_ = Vec3(std::numeric_limits<double>::max());
    boxHi_ = Vec3(-std::numeric_limits<double>::max());
    for (size_t i = 0; i < nVerts_; ++i) {
      boxLo_ = glm::min(boxLo_, Vec3(wx_[i], wy_[i], wz_[i]));
      boxHi_ = glm::max(boxHi_, Vec3(wx_[i], wy_[i], wz_[i]));
    }

    nlohmann::json& r = stats.extra["raster"];
    r["aa_pattern"] = pattern_.name;
    r["aa_samples"] = int(pattern_.offsets.size());
    r["triangles"] = indices_.size();
    r["vertices"] = nVerts_;
    r["subpixel_bits"] = kSubBits;
    r["block"] = kBlock;
    r["depth_only"] = cfg_.depthOnly;
    r["hiz"] = cfg_.hiz && !cfg_.coverageDebug;
    r["simd_target"] = currentSimdTarget();
  }

  void beginFrame(const CameraFrame& cam, Scheduler& sched, RenderStats& stats) override {
    const auto t0 = Clock::now();
    cam_ = cam;
    setup_ = ShadingSetup::make(*scene_, opt_.specular, opt_.math, cam.eye);
    // near plane: far below any visible feature, far above float trouble. A fraction of the
    // eye's distance to the scene's bounding box (a lower bound on the distance, so it can
    // never cut visible geometry); 1e-6 when the eye is inside the box (a ground plane
    // under the camera). Scaling it with the scene's diagonal instead cut a 2e6-unit
    // ground plane at w = 28 under a camera at height 1 (hard case H10).
    {
      const Vec3 nearest = glm::clamp(cam.eye, boxLo_, boxHi_);
      const double dist = nVerts_ ? glm::length(cam.eye - nearest) : 0.0;
      nearW_ = std::max(1e-6, 1e-5 * (std::isfinite(dist) ? dist : 0.0));
      stats.extra["raster"]["near_plane"] = nearW_;
    }
    // vertex stage: world positions read once (camera-relative in double, then float,
    // projected, snapped, flagged) into verts_ and, for the resolve stage, attr_
    verts_.resize(nVerts_);
    VertexJob vj;
    vj.wx = wx_.data();
    vj.wy = wy_.data();
    vj.wz = wz_.data();
    for (int k = 0; k < 3; ++k) {
      vj.eye[k] = cam.eye[k];
      vj.right[k] = float(cam.right[k]);
      vj.up[k] = float(cam.up[k]);
      vj.forward[k] = float(cam.forward[k]);
    }
    vj.halfW = float(0.5 * cam.width);
    vj.halfH = float(0.5 * cam.height);
    vj.kx = float(0.5 * cam.width / (cam.tanHalfY * cam.aspect));
    vj.ky = float(0.5 * cam.height / cam.tanHalfY);
    vj.nearW = float(nearW_);
    vj.out = verts_.data();
    vj.attr = cfg_.depthOnly ? nullptr : attr_.data();  // depth-only: no resolve stage
    kx_ = 0.5 * cam.width / (cam.tanHalfY * cam.aspect);
    ky_ = 0.5 * cam.height / cam.tanHalfY;
    // at least 8 tasks per worker where there are enough vertices (the bunny's 35k vertices
    // were 3 tasks of 16384: 2 on one worker); the stage is per vertex, so the split does
    // not change the result
    const size_t vertexGrain = std::clamp<size_t>(
        nVerts_ / (8 * size_t(std::max(1, sched.threads()))), 1024, kVertexGrain);
    sched.parallelFor(nVerts_, vertexGrain, [&](size_t b, size_t e) {
      VertexJob j = vj;
      j.begin = b;
      j.end = e;
      vertexStageWorld(j);
    });
    const auto t1 = Clock::now();
    if (!cfg_.depthOnly) shadeVertices(sched);
    const auto t2 = Clock::now();
    binTriangles(sched, stats);
    const auto t3 = Clock::now();
    nlohmann::json& r = stats.extra["raster"];
    r["vertex_seconds"] = std::chrono::duration<double>(t1 - t0).count();
    r["gouraud_seconds"] = std::chrono::duration<double>(t2 - t1).count();
    r["binning_seconds"] = std::chrono::duration<double>(t3 - t2).count();
  }

  void renderTile(const Tile& tile, Framebuffer& fb, Counters& counters) override {
    TileScratch& s = tlsScratch;
    const int tw = tile.x1 - tile.x0, th = tile.y1 - tile.y0;
    const int bxN = (tw + kBlock - 1) / kBlock, byN = (th + kBlock - 1) / kBlock;
    const size_t nb = size_t(bxN) * byN, np = nb * kBlockPixels;
    if (s.depth.size() < np) {
      for (auto* v : {&s.depth, &s.accR, &s.accG, &s.accB, &s.nearest, &s.colR, &s.colG, &s.colB, &s.viewDepth})
        v->resize(np);
      s.id.resize(np);
      s.coverage.resize(np);
      s.covered.resize(np);
      s.samplePixel.resize(np + kMaxLanes);
      s.samples.reserve(np + kMaxLanes);
    }
    if (s.blockFar.size() < nb) s.blockFar.resize(nb);
    if (s.touched.size() < nb) s.touched.resize(nb);
    const bool debug = cfg_.coverageDebug;
    const size_t nS = pattern_.offsets.size();
    const bool multi = nS > 1;
    if (multi) {
      std::fill_n(s.accR.begin(), np, 0.f);
      std::fill_n(s.accG.begin(), np, 0.f);
      std::fill_n(s.accB.begin(), np, 0.f);
      std::fill_n(s.nearest.begin(), np, 0.f);  // largest q over the samples
      std::fill_n(s.viewDepth.begin(), np, std::numeric_limits<float>::infinity());
      std::fill_n(s.covered.begin(), np, 0u);
    }
    if (debug) std::fill_n(s.coverage.begin(), np, 0u);

    const BinnedTri* binned = bins_.data() + binStart_[tile.index];
    const size_t count = binStart_[tile.index + 1] - binStart_[tile.index];
    const float inf = std::numeric_limits<float>::infinity();
    for (const auto& [ox, oy] : pattern_.offsets) {
      // clear the layer: q = 0 (far) inside the tile, +inf outside (never written, never
      // the farthest value of a block)
      std::fill_n(s.depth.begin(), np, 0.f);
      std::fill_n(s.blockFar.begin(), nb, 0.f);
      std::fill_n(s.touched.begin(), nb, uint8_t(0));
      if (tw % kBlock || th % kBlock)
        for (int by = 0; by < byN; ++by)
          for (int bx = 0; bx < bxN; ++bx) {
            const int lx = tw - bx * kBlock, ly = th - by * kBlock;
            if (lx >= kBlock && ly >= kBlock) continue;
            float* d = s.depth.data() + size_t(by * bxN + bx) * kBlockPixels;
            for (int j = 0; j < kBlock; ++j)
              for (int i = 0; i < kBlock; ++i)
                if (i >= lx || j >= ly) d[j * kBlock + i] = inf;
          }
      if (!cfg_.depthOnly) std::fill_n(s.id.begin(), np, kNoTriangle);
      TileRasterJob job;
      job.tris = binned;
      job.count = count;
      job.x0 = tile.x0; job.y0 = tile.y0; job.x1 = tile.x1; job.y1 = tile.y1;
      job.blocksX = bxN;
      job.blocksY = byN;
      job.sampleX = ox;
      job.sampleY = oy;
      job.hiz = cfg_.hiz && !debug;
      job.depthOnly = cfg_.depthOnly;
      job.coverage = debug ? s.coverage.data() : nullptr;
      job.depth = s.depth.data();
      job.id = cfg_.depthOnly ? nullptr : s.id.data();
      job.blockFar = s.blockFar.data();
      job.touched = s.touched.data();
      rasterTile(job);
      counters.backend[kTrianglesHizRejected] += job.trianglesHizRejected;
      counters.backend[kBlocksHizRejected] += job.blocksHizRejected;
      counters.backend[kBlocksTested] += job.blocksTested;
      counters.backend[kFragments] += job.fragments;
      if (cfg_.depthOnly) {
        if (multi)
          for (size_t p = 0; p < np; ++p) s.nearest[p] = std::max(s.nearest[p], s.depth[p]);
        continue;
      }
      resolveLayer(tile, bxN, byN, ox, oy, s, counters);
      if (multi) {
        for (size_t p = 0; p < np; ++p) {
          const bool hit = s.id[p] != kNoTriangle;
          s.accR[p] += hit ? s.colR[p] : background_.x;
          s.accG[p] += hit ? s.colG[p] : background_.y;
          s.accB[p] += hit ? s.colB[p] : background_.z;
          s.covered[p] |= hit ? 1u : 0u;
        }
      }
    }
    // write the tile: box filter over the samples, background where a sample saw nothing
    if (cfg_.depthOnly && !multi && !debug) {  // 1/q block by block, +inf where nothing was drawn
      depthTile(s.depth.data(), s.touched.data(), bxN, byN, tw, th, &fb.depth[size_t(tile.y0) * fb.width + tile.x0],
                size_t(fb.width));
      return;  // plain stores: no fence
    }
    const float invS = 1.0f / float(nS);
    bool streamed = false;
    if (s.rowRgb.size() < size_t(3) * tw) {
      s.rowRgb.resize(size_t(3) * tw);
      s.rowDepth.resize(size_t(tw));
    }
    for (int y = tile.y0; y < tile.y1; ++y) {
      const int lj = y - tile.y0;
      const size_t rowAt = size_t(lj / kBlock) * bxN * kBlockPixels + (lj % kBlock) * kBlock;
      float* rgb = fb.pixel(tile.x0, y);
      float* dep = &fb.depth[size_t(y) * fb.width + tile.x0];
      // the common cases as straight loops over block rows (8 contiguous samples)
      if (!cfg_.depthOnly && !multi && !debug) {  // background / +inf set by resolveLayer
        // the row is assembled in scratch and streamed out (see streamCopy)
        float* o = s.rowRgb.data();
        float* d = s.rowDepth.data();
        interleaveRow(s.colR.data(), s.colG.data(), s.colB.data(), s.viewDepth.data(), rowAt, tw, o, d);
        streamCopy(rgb, o, size_t(3) * tw);
        streamCopy(dep, d, size_t(tw));
        streamed = true;
        continue;
      }
      for (int li = 0; li < tw; ++li) {
        const size_t at = rowAt + size_t(li / kBlock) * kBlockPixels + li % kBlock;
        if (cfg_.depthOnly) {
          const float q = multi ? s.nearest[at] : s.depth[at];
          if (q > 0) dep[li] = 1.0f / q;
        } else if (!multi) {  // background and +inf where nothing was seen (resolveLayer)
          rgb[3 * li + 0] = s.colR[at];
          rgb[3 * li + 1] = s.colG[at];
          rgb[3 * li + 2] = s.colB[at];
          dep[li] = s.viewDepth[at];
        } else if (s.covered[at]) {
          rgb[3 * li + 0] = s.accR[at] * invS;
          rgb[3 * li + 1] = s.accG[at] * invS;
          rgb[3 * li + 2] = s.accB[at] * invS;
          dep[li] = s.viewDepth[at];
          ++counters.backend[kPixelsShaded];
        }
        if (debug) fb.cost[size_t(y) * fb.width + tile.x0 + li] = s.coverage[at];
      }
    }
#if defined(__SSE__)
    if (streamed) _mm_sfence();
#endif
  }

 private:
  static constexpr uint32_t kModelPhongFace = 3;  // Phong on a triangle with a zero vertex normal


  // Gouraud: the lighting model once per vertex of every Gouraud mesh (camera-relative).
  void shadeVertices(Scheduler& sched) {
    if (gouraudRanges_.empty()) return;
    for (auto* v : {&pcx_, &pcy_, &pcz_, &colR_, &colG_, &colB_, &ex_, &ey_, &ez_})
      v->resize(nVerts_ + kMaxLanes, 0.f);
    const Vec3 eye = cam_.eye;
    for (const auto& [b0, e0] : gouraudRanges_) {
      const size_t n = e0 - b0;
      sched.parallelFor((n + 1023) / 1024, 1, [&, b0 = b0, e0 = e0](size_t cb, size_t ce) {
        for (size_t c = cb; c < ce; ++c) {
          const size_t b = b0 + c * 1024, e = std::min<size_t>(e0, b + 1024);
          for (size_t i = b; i < e; ++i) {
            pcx_[i] = cameraRelative(wx_[i], eye.x);
            pcy_[i] = cameraRelative(wy_[i], eye.y);
            pcz_[i] = cameraRelative(wz_[i], eye.z);
            ex_[i] = -pcx_[i];
            ey_[i] = -pcy_[i];
            ez_[i] = -pcz_[i];
          }
          SampleBatch batch;
          batch.count = e - b;
          batch.px = pcx_.data() + b; batch.py = pcy_.data() + b; batch.pz = pcz_.data() + b;
          batch.nx = nx_.data() + b; batch.ny = ny_.data() + b; batch.nz = nz_.data() + b;
          batch.ex = ex_.data() + b; batch.ey = ey_.data() + b; batch.ez = ez_.data() + b;
          batch.material = vertMaterial_.data() + b;
          batch.outR = colR_.data() + b; batch.outG = colG_.data() + b; batch.outB = colB_.data() + b;
          shadeBatch(setup_, batch, effectMask_);
          for (size_t i = b; i < e; ++i) {  // into the resolve records
            float* a = &attr_[i * kAttrStride];
            a[3] = colR_[i];
            a[4] = colG_[i];
            a[5] = colB_[i];
          }
        }
      });
    }
  }

  // Culling, clipping and binning of all triangles (see the file comment).
  void binTriangles(Scheduler& sched, RenderStats& stats) {
    grid_ = TileGrid::make(opt_.width, opt_.height, opt_.tile);
    const size_t nTiles = size_t(grid_.cols) * grid_.rows;
    const size_t nTris = indices_.size();
    const size_t chunkTris = std::clamp<size_t>((nTris / kChunksWanted + 63) / 64 * 64,
                                                kMinChunkTriangles, kChunkTriangles);
    const size_t nChunks = std::max<size_t>(1, (nTris + chunkTris - 1) / chunkTris);
    chunks_.resize(nChunks);
    if (poolSize_ < nTris) {  // one slot per scene triangle (kept for later frames), not
      // zero-filled: each chunk writes its slice before reading it, on its own worker
      triPool_ = HugeVector<BinnedTri>(nTris);
      rectPool_ = HugeVector<uint64_t>(nTris);
      poolSize_ = nTris;
    }
    int32_t sMinX = 0, sMaxX = 0, sMinY = 0, sMaxY = 0;
    for (const auto& [ox, oy] : pattern_.offsets) {
      sMinX = std::min(sMinX, ox); sMaxX = std::max(sMaxX, ox);
      sMinY = std::min(sMinY, oy); sMaxY = std::max(sMaxY, oy);
    }
    const int W = opt_.width, H = opt_.height, ts = grid_.tileSize;
    cullFlags(stats);
    const uint8_t* cull = opt_.cull == CullMode::Off ? nullptr : triCull_.data();
    // pixel -> tile index without a division by the (run-time) tile size: floor(x / ts) =
    // (x * m) >> 32 with m = floor(2^32 / ts) + 1 is exact while x * (m * ts - 2^32) < 2^32,
    // which holds for x < 2^14 and ts <= 2^12 (pixel and tile limits of validateOptions)
    const uint64_t tileMagic = (uint64_t(1) << 32) / uint64_t(ts) + 1;
    auto tileOf = [tileMagic](int p) { return (uint64_t(uint32_t(p)) * tileMagic) >> 32; };
    // pass 1: per chunk, cull / clip / bound, count per tile
    sched.parallelFor(nChunks, 1, [&](size_t cb, size_t ce) {
      for (size_t c = cb; c < ce; ++c) {
        ChunkBins& cbin = chunks_[c];
        cbin.tris = triPool_.data() + c * chunkTris;
        cbin.rects = rectPool_.data() + c * chunkTris;
        cbin.cap = std::min(nTris, (c + 1) * chunkTris) - c * chunkTris;
        cbin.count = 0;
        cbin.extraTris.clear();
        cbin.extraRects.clear();
        cbin.tileCount.assign(nTiles, 0);
        cbin.counters = Counters();
        cbin.missed = 0;
        const size_t t0 = c * chunkTris, t1 = std::min(nTris, t0 + chunkTris);
        auto emit = [&](const BinnedTri& bt) __attribute__((always_inline)) {
          const int32_t xmin = std::min({bt.x[0], bt.x[1], bt.x[2]}), xmax = std::max({bt.x[0], bt.x[1], bt.x[2]});
          const int32_t ymin = std::min({bt.y[0], bt.y[1], bt.y[2]}), ymax = std::max({bt.y[0], bt.y[1], bt.y[2]});
          // pixels whose sample positions may lie in the bounding box, clamped to the screen
          if (xmax < 0 || ymax < 0 || xmin > W * kSubPixel || ymin > H * kSubPixel) {
            ++cbin.counters.backend[kTrianglesCulledFrustum];
            return;
          }
          int px0 = int(floorDiv(int64_t(xmin) - kHalfPixel - sMaxX + kSubPixel - 1, kSubPixel));
          int px1 = int(floorDiv(int64_t(xmax) - kHalfPixel - sMinX, kSubPixel));
          int py0 = int(floorDiv(int64_t(ymin) - kHalfPixel - sMaxY + kSubPixel - 1, kSubPixel));
          int py1 = int(floorDiv(int64_t(ymax) - kHalfPixel - sMinY, kSubPixel));
          px0 = std::max(px0, 0); py0 = std::max(py0, 0);
          px1 = std::min(px1, W - 1); py1 = std::min(py1, H - 1);
          if (px0 > px1 || py0 > py1) {
            ++cbin.missed;
            return;
          }
          const uint64_t tx0 = tileOf(px0), tx1 = tileOf(px1), ty0 = tileOf(py0), ty1 = tileOf(py1);
          cbin.push(bt, tx0 | ty0 << 16 | tx1 << 32 | ty1 << 48);
          for (uint64_t ty = ty0; ty <= ty1; ++ty)
            for (uint64_t tx = tx0; tx <= tx1; ++tx) ++cbin.tileCount[ty * grid_.cols + tx];
        };
        // SIMD filter: culled triangles counted, survivors and clip candidates listed
        FilterScratch& fs = tlsFilter;
        fs.resize(chunkTris + kMaxFilterLanes);
        TriFilterJob fj;
        fj.indices = nTris ? indices_[0].data() : nullptr;
        fj.verts = verts_.data();
        fj.begin = t0;
        fj.end = t1;
        fj.cull = cull;
        fj.width = W;
        fj.height = H;
        fj.sMinX = sMinX; fj.sMaxX = sMaxX; fj.sMinY = sMinY; fj.sMaxY = sMaxY;
        fj.tri = fs.tri.data(); fj.kind = fs.kind.data();
        fj.rectX = fs.rectX.data(); fj.rectY = fs.rectY.data();
        filterTriangles(fj);
        cbin.counters.backend[kTrianglesIn] += t1 - t0;
        cbin.counters.backend[kTrianglesDegenerate] += fj.degenerate;
        cbin.counters.backend[kTrianglesCulledBackface] += fj.backface;
        cbin.counters.backend[kTrianglesCulledFrustum] += fj.frustum;
        cbin.missed += fj.missed;
        for (size_t k = 0; k < fj.count; ++k) {
          const uint32_t t = fs.tri[k];
          const auto& idx = indices_[t];
          const VertexOut& a = verts_[idx[0]];
          const VertexOut& b = verts_[idx[1]];
          const VertexOut& d = verts_[idx[2]];
          if (fs.kind[k] == kClip) {
            if ((a.flags | b.flags | d.flags) & kInvalid) ++cbin.counters.backend[kTrianglesDegenerate];
            else clipAndEmit(t, cbin, cull && cull[t], emit);
            continue;
          }
          // stored with the inside positive (front faces swap their second and third vertex)
          const BinnedTri bt = fs.kind[k] == kKeepSwap
                                   ? BinnedTri{{a.x, d.x, b.x}, {a.y, d.y, b.y}, {a.q, d.q, b.q}, t}
                                   : BinnedTri{{a.x, b.x, d.x}, {a.y, b.y, d.y}, {a.q, b.q, d.q}, t};
          const uint32_t rx = fs.rectX[k], ry = fs.rectY[k];
          const uint64_t tx0 = tileOf(int(rx & 0xffff)), tx1 = tileOf(int(rx >> 16));
          const uint64_t ty0 = tileOf(int(ry & 0xffff)), ty1 = tileOf(int(ry >> 16));
          cbin.push(bt, tx0 | ty0 << 16 | tx1 << 32 | ty1 << 48);
          for (uint64_t ty = ty0; ty <= ty1; ++ty)
            for (uint64_t tx = tx0; tx <= tx1; ++tx) ++cbin.tileCount[ty * grid_.cols + tx];
        }
      }
    });
    // merge: triangle and bin offsets in chunk order
    Counters fc;
    uint64_t missed = 0;
    size_t kept = 0;
    for (size_t c = 0; c < nChunks; ++c) {
      kept += chunks_[c].count;
      fc += chunks_[c].counters;
      missed += chunks_[c].missed;
    }
    // merge: each chunk's per-tile counts become its cursors (the offset of its first record
    // in the tile's bin, chunks in order), in parallel over tiles: tiles x chunks strided
    // reads (2040 x 80 for the 1.3M-triangle icosphere at 1080p) were a serial part of
    // every frame.
    binStart_.assign(nTiles + 1, 0);
    sched.parallelFor(nTiles, 64, [&](size_t tb, size_t te) {
      for (size_t t = tb; t < te; ++t) {
        uint32_t run = 0;
        for (size_t c = 0; c < nChunks; ++c) {
          const uint32_t n = chunks_[c].tileCount[t];
          chunks_[c].tileCount[t] = run;
          run += n;
        }
        binStart_[t + 1] = run;
      }
    });
    for (size_t t = 0; t < nTiles; ++t) binStart_[t + 1] += binStart_[t];
    const size_t total = binStart_[nTiles];
    bins_.resize(total);
    // pass 2: copy the triangles, scatter their indices into the bins
    sched.parallelFor(nChunks, 1, [&](size_t cb, size_t ce) {
      for (size_t c = cb; c < ce; ++c) {
        ChunkBins& cbin = chunks_[c];
        uint32_t* cur = cbin.tileCount.data();
        const size_t* start = binStart_.data();
        for (size_t k = 0; k < cbin.count; ++k) {
          const BinnedTri& e = cbin.tri(k);
          const uint64_t r = cbin.rect(k);
          const uint32_t tx0 = r & 0xffff, ty0 = (r >> 16) & 0xffff, tx1 = (r >> 32) & 0xffff,
                         ty1 = (r >> 48) & 0xffff;
          for (uint32_t ty = ty0; ty <= ty1; ++ty)
            for (uint32_t tx = tx0; tx <= tx1; ++tx) {
              const size_t t = ty * grid_.cols + tx;
              bins_[start[t] + cur[t]++] = e;
            }
        }
      }
    });
    stats.counters.backend[kTrianglesIn] += fc.backend[kTrianglesIn];
    stats.counters.backend[kTrianglesCulledBackface] += fc.backend[kTrianglesCulledBackface];
    stats.counters.backend[kTrianglesCulledFrustum] += fc.backend[kTrianglesCulledFrustum];
    stats.counters.backend[kTrianglesClipped] += fc.backend[kTrianglesClipped];
    stats.counters.backend[kTrianglesDegenerate] += fc.backend[kTrianglesDegenerate];
    nlohmann::json& r = stats.extra["raster"];
    r["bin_entries"] = total;
    r["bin_chunks"] = nChunks;
    r["triangles_binned"] = kept;
    r["triangles_missed_samples"] = missed;
    r["tiles"] = nTiles;
  }

  // render.cull_backfaces, per triangle for this frame (triCull_): On culls every back
  // face, Off none; Auto culls the triangles of closed, outward-wound meshes (Mesh::closed:
  // box, icosphere, tessellated spheres, closed mesh files) while the eye is outside their
  // bounds grown by the near plane's reach (so the near plane cannot open them), and draws
  // everything else two-sided, as the ray tracers see it.
  void cullFlags(RenderStats& stats) {
    triCull_.assign(indices_.size() + kMaxFilterLanes, 0);
    size_t culled = 0, open = 0, inside = 0;
    // farthest point of the near-plane rectangle from the eye, and a margin for rounding
    const double reach = nearW_ * std::sqrt(1.0 + cam_.tanHalfY * cam_.tanHalfY * (1.0 + cam_.aspect * cam_.aspect)) * 2.0;
    for (const CullObject& co : cullObjects_) {
      bool on = opt_.cull == CullMode::On;
      if (opt_.cull == CullMode::Auto) {
        const Vec3 q = glm::clamp(cam_.eye, co.lo - reach, co.hi + reach);
        const bool eyeOutside = q != cam_.eye;
        on = co.closed && eyeOutside;
        open += co.closed ? 0 : 1;
        inside += co.closed && !eyeOutside ? 1 : 0;
      }
      culled += on ? 1 : 0;
      if (on) std::fill(triCull_.begin() + co.begin, triCull_.begin() + co.end, uint8_t(1));
    }
    stats.extra["raster"]["cull"] = {
        {"mode", toString(opt_.cull)},
        {"objects", cullObjects_.size()},
        {"objects_culled", culled},
        {"two_sided_open", open},             // auto: not closed, or not wound consistently outward
        {"two_sided_eye_inside", inside},     // auto: the eye within the object's bounds
    };
  }

  // A triangle with a vertex behind the near plane or outside the guard band: clip in
  // homogeneous space (double), snap the new vertices, fan-triangulate.
  template <class Emit>
  void clipAndEmit(uint32_t t, ChunkBins& cbin, bool cull, Emit& emit) const {
    const auto& idx = indices_[t];
    ClipVertex v[3];
    uint32_t flags[3];
    for (int k = 0; k < 3; ++k) {
      const uint32_t i = idx[k];
      // The camera-relative position in double, not the vertex stage's float rounding of
      // it: a point the near plane cuts from an edge between two far vertices (one in front,
      // one behind) inherits their absolute error, which at 5e8 units (a float ulp of 32)
      // turned the clipped edge of a huge floor by a pixel. Both triangles of a shared edge
      // still cut it from the same inputs, so the cut stays watertight.
      const double px = wx_[i] - cam_.eye.x, py = wy_[i] - cam_.eye.y, pz = wz_[i] - cam_.eye.z;
      const double vx = px * cam_.right.x + py * cam_.right.y + pz * cam_.right.z;
      const double vy = px * cam_.up.x + py * cam_.up.y + pz * cam_.up.z;
      const double w = px * cam_.forward.x + py * cam_.forward.y + pz * cam_.forward.z;
      v[k] = {0.5 * cam_.width * w + kx_ * vx, 0.5 * cam_.height * w - ky_ * vy, w, k};
      flags[k] = verts_[i].flags;
    }
    if (flags[0] & flags[1] & flags[2] & kOutAny) {  // all outside one plane
      ++cbin.counters.backend[kTrianglesCulledFrustum];
      return;
    }
    ClipVertex poly[9];
    const int n = clipTriangle(v, flags, nearW_, poly);
    if (n < 3) {
      ++cbin.counters.backend[kTrianglesCulledFrustum];
      return;
    }
    ++cbin.counters.backend[kTrianglesClipped];
    int32_t X[9], Y[9];
    float Q[9];
    for (int k = 0; k < n; ++k) {
      if (poly[k].original >= 0) {
        const VertexOut& o = verts_[idx[poly[k].original]];
        if (!(o.flags & kOutAny)) {  // an inside original vertex keeps its snapped position
          X[k] = o.x; Y[k] = o.y; Q[k] = o.q;
          continue;
        }
      }
      const double w = std::max(poly[k].w, nearW_);
      const double lim = kGuardBand * kSubPixel;
      X[k] = int32_t(std::llrint(std::min(lim, std::max(-lim, poly[k].x / w * kSubPixel))));
      Y[k] = int32_t(std::llrint(std::min(lim, std::max(-lim, poly[k].y / w * kSubPixel))));
      Q[k] = float(1.0 / w);
    }
    bool any = false;
    for (int k = 1; k + 1 < n; ++k) {
      const int64_t area2 =
          int64_t(X[k] - X[0]) * (Y[k + 1] - Y[0]) - int64_t(X[k + 1] - X[0]) * (Y[k] - Y[0]);
      if (area2 == 0 || (cull && area2 > 0)) continue;
      emit({{X[0], X[k], X[k + 1]}, {Y[0], Y[k], Y[k + 1]}, {Q[0], Q[k], Q[k + 1]}, t});
      any = true;
    }
    (void)any;
  }

  // Shades every visible sample of one layer into colR/G/B (and its view depth into
  // viewDepth for spp 1; the nearest over the layers otherwise).
  void resolveLayer(const Tile& tile, int bxN, int byN, int32_t ox, int32_t oy, TileScratch& s,
                    Counters& counters) {
    SampleBuffer& sb = s.samples;
    ResolveJob rj;
    rj.id = s.id.data();
    rj.q = s.depth.data();
    rj.x0 = tile.x0;
    rj.y0 = tile.y0;
    rj.blocksX = bxN;
    rj.blocksY = byN;
    rj.sampleX = float(ox) / kSubPixel;
    rj.sampleY = float(oy) / kSubPixel;
    for (int k = 0; k < 3; ++k) {
      rj.fwd[k] = float(cam_.forward[k]);
      rj.right[k] = float(cam_.right[k]);
      rj.up[k] = float(cam_.up[k]);
    }
    // sx = (2 x / W - 1) tan(fov/2) aspect, sy = (1 - 2 y / H) tan(fov/2) (rayDirection)
    rj.ax = float(2.0 / cam_.width * cam_.tanHalfY * cam_.aspect);
    rj.bx = float(-cam_.tanHalfY * cam_.aspect);
    rj.ay = float(-2.0 / cam_.height * cam_.tanHalfY);
    rj.by = float(cam_.tanHalfY);
    rj.triInfo = triInfo_.data();
    rj.attr = attr_.data();
    rj.fnx = fnx_.data(); rj.fny = fny_.data(); rj.fnz = fnz_.data();
    const bool multi = pattern_.offsets.size() > 1;
    rj.outR = s.colR.data(); rj.outG = s.colG.data(); rj.outB = s.colB.data();
    std::vector<float>& layerDepth = multi ? s.covered2 : s.viewDepth;
    if (multi && layerDepth.size() < s.depth.size()) layerDepth.resize(s.depth.size());
    rj.depth = layerDepth.data();
    rj.sPx = sb.px.data(); rj.sPy = sb.py.data(); rj.sPz = sb.pz.data();
    rj.sNx = sb.nx.data(); rj.sNy = sb.ny.data(); rj.sNz = sb.nz.data();
    rj.sEx = sb.ex.data(); rj.sEy = sb.ey.data(); rj.sEz = sb.ez.data();
    rj.sMaterial = sb.material.data();
    rj.sPixel = s.samplePixel.data();
    // what a pixel without a surface shows (written by resolveTile)
    rj.background[0] = background_.x;
    rj.background[1] = background_.y;
    rj.background[2] = background_.z;
    // default 8 MiB of records: beyond the L2 + L3 share of a core of the development machine
    // (in bench_raster the bunny's 2.2 MB were slower with the extra pass, the 1.3M-triangle
    // icosphere's 42 MB faster)
    rj.gatherAhead = (triInfo_.size() + attr_.size()) * 4 >= cfg_.gatherAheadBytes;
    resolveTile(rj);
    counters.samplesShaded += rj.visible;
    if (!multi) counters.backend[kPixelsShaded] += rj.visible;
    if (multi) {
      const size_t np = size_t(bxN) * byN * kBlockPixels;
      for (size_t p = 0; p < np; ++p)
        if (s.id[p] != kNoTriangle) s.viewDepth[p] = std::min(s.viewDepth[p], layerDepth[p]);
    }
    if (rj.count == 0) return;
    sb.count = rj.count;
    if (rj.count == size_t(bxN) * byN * kBlockPixels) {
      // every sample of the layer went to the kernel, appended in sample order: the batch
      // index is the sample index, so the kernel writes the colours in place (no scatter;
      // the count is a multiple of 64, so whole SIMD groups stay inside the buffers)
      SampleBatch batch = sb.batch();
      batch.outR = s.colR.data();
      batch.outG = s.colG.data();
      batch.outB = s.colB.data();
      shadeBatch(setup_, batch, effectMask_);
      return;
    }
    shadeBatch(setup_, sb.batch(), effectMask_);
    for (size_t k = 0; k < rj.count; ++k) {
      const uint32_t at = s.samplePixel[k];
      s.colR[at] = sb.outR[k];
      s.colG[at] = sb.outG[k];
      s.colB[at] = sb.outB[k];
    }
  }

  RasterConfig cfg_;
  const Scene* scene_ = nullptr;
  RenderOptions opt_;
  Vec3f background_{0.f};
  uint32_t effectMask_ = 0;
  SamplePattern pattern_;
  double nearW_ = 1e-6;           // per frame (beginFrame)
  struct CullObject {
    size_t begin, end;  // its triangles
    bool closed;
    Vec3 lo, hi;        // its bounds
  };
  std::vector<CullObject> cullObjects_;
  std::vector<uint8_t> triCull_;  // per triangle this frame: 1 = cull its back face
  Vec3 boxLo_{0.0}, boxHi_{0.0};  // scene bounds (prepare)
  // scene geometry (prepare)
  size_t nVerts_ = 0;
  std::vector<double> wx_, wy_, wz_;
  std::vector<float> nx_, ny_, nz_;
  std::vector<uint32_t> vertMaterial_;
  std::vector<std::array<uint32_t, 3>> indices_;
  std::vector<uint32_t> triMaterial_;
  std::vector<uint32_t> triModel_;
  std::vector<uint32_t> triInfo_;  // resolve records (raster_internal.h ResolveJob)
  std::vector<float> attr_;        // resolve vertex records, kAttrStride floats each
  std::vector<float> fnx_, fny_, fnz_;
  std::vector<std::pair<uint32_t, uint32_t>> gouraudRanges_;
  // per frame
  CameraFrame cam_;
  double kx_ = 1, ky_ = 1;
  ShadingSetup setup_;
  std::vector<float> pcx_, pcy_, pcz_;  // camera-relative positions of Gouraud vertices
  HugeVector<VertexOut> verts_;  // not zero-filled: the vertex stage writes every entry
  std::vector<float> colR_, colG_, colB_, ex_, ey_, ez_;
  TileGrid grid_;
  std::vector<ChunkBins> chunks_;
  HugeVector<BinnedTri> triPool_;  // ChunkBins slices (huge pages: core/memory.h)
  HugeVector<uint64_t> rectPool_;
  size_t poolSize_ = 0;
  std::vector<size_t> binStart_;
  HugeVector<BinnedTri> bins_;  // every tile's records, tile after tile
};

}  // namespace

const CounterGroup& rasterCounterGroup() {
  static const CounterGroup group{
      "raster",
      {"triangles_in", "triangles_culled_backface", "triangles_culled_frustum", "triangles_clipped",
       "triangles_degenerate", "triangles_hiz_rejected", "blocks_hiz_rejected", "blocks_tested", "fragments",
       "pixels_shaded"},
      [](const Counters& c, nlohmann::json& g, nlohmann::json& stats) {
        const auto& b = c.backend;
        const uint64_t culled = b[kTrianglesCulledBackface] + b[kTrianglesCulledFrustum];
        g["triangles_culled"] = culled;
        g["overdraw"] = b[kPixelsShaded] ? double(b[kFragments]) / double(b[kPixelsShaded]) : 0.0;
        // flat dotted names, as the README lists them, for tools that read keys literally
        stats["raster.triangles_in"] = b[kTrianglesIn];
        stats["raster.triangles_culled"] = culled;
        stats["raster.blocks_hiz_rejected"] = b[kBlocksHizRejected];
      }};
  return group;
}

std::unique_ptr<Backend> createRasterBackend() { return std::make_unique<RasterBackend>(RasterConfig{}); }
std::unique_ptr<Backend> createRasterBackend(const RasterConfig& config) {
  return std::make_unique<RasterBackend>(config);
}

}  // namespace tegel

// The hierarchical z-buffer rasterizer backend (see raster_backend.h; conventions in
// raster_internal.h).
//
// prepare(): every mesh and every sphere (tessellated as an icosphere, level from
//   options.tessellation or the sphere's `tessellation`) is gathered into flat arrays:
//   world positions (double), normals and face normals (float), indices, per-triangle
//   material and shading model. Zero vertex normals fall back to a face normal (Phong:
//   the triangle's own face normal; Gouraud: the face normal of the first triangle that
//   uses the vertex).
// beginFrame(): vertex stage (p - eye in double, then float; SIMD projection and snapping,
//   in parallel over vertex blocks), Gouraud vertex colours (shadeBatch once per vertex),
//   then culling, clipping and binning in fixed chunks of triangles in parallel; chunk bins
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

#include "core/geometry.h"
#include "core/shading.h"
#include "raster/clip.h"
#include "raster/raster_internal.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

namespace tegel {
namespace {

using namespace raster;
using Clock = std::chrono::steady_clock;

constexpr size_t kVertexGrain = 16384;  // vertices per vertex-stage task
constexpr size_t kChunkTriangles = 16384;  // triangles per binning chunk (fixed: not per thread)

// Sample positions per pixel, offsets from the pixel centre in fixed units (1/256 pixel).
struct SamplePattern {
  std::vector<std::pair<int32_t, int32_t>> offsets;
  std::string name;
};

SamplePattern makePattern(int spp) {
  SamplePattern p;
  if (spp <= 1) {
    p.offsets = {{0, 0}};
    p.name = "1 sample at the pixel centre";
  } else if (spp == 2) {
    // D3D standard 2x pattern: (+4, +4), (-4, -4) in 1/16 pixel
    p.offsets = {{64, 64}, {-64, -64}};
    p.name = "2x diagonal (D3D standard: +-1/4 pixel), box filter";
  } else if (spp == 4) {
    // 4x rotated grid (D3D standard 4x: (-2,-6), (6,-2), (-6,2), (2,6) in 1/16 pixel)
    p.offsets = {{-32, -96}, {96, -32}, {-96, 32}, {32, 96}};
    p.name = "4x rotated grid (D3D standard 4x), box filter";
  } else {
    // n-rooks with golden-ratio rows: x_k = (k + 1/2) / n, y_k = frac((k + 1/2) * 0.618...),
    // quantised to the 1/256-pixel grid
    for (int k = 0; k < spp; ++k) {
      const double fx = (k + 0.5) / spp;
      const double gy = (k + 0.5) * 0.6180339887498949;
      const double fy = gy - std::floor(gy);
      p.offsets.push_back({int32_t(std::lround(fx * kSubPixel)) - kHalfPixel,
                           int32_t(std::lround(fy * kSubPixel)) - kHalfPixel});
    }
    p.name = std::to_string(spp) + "x n-rooks (x = (k+1/2)/n, y = frac((k+1/2) * golden ratio)), box filter";
  }
  return p;
}

// Per-thread scratch for one tile (reused; grows to the largest tile seen).
struct TileScratch {
  std::vector<float> depth, blockFar;
  std::vector<uint32_t> id, coverage;
  std::vector<float> accR, accG, accB, nearest;
  std::vector<uint32_t> covered;  // samples with a visible surface, per pixel
  SampleBuffer samples;
  std::vector<uint32_t> samplePixel;
};
thread_local TileScratch tlsScratch;

struct ChunkBins {
  std::vector<uint32_t> entries;  // kept triangles (kClippedBit: index into clipped)
  std::vector<uint64_t> rects;    // tile rectangle per entry: tx0 | ty0 << 16 | tx1 << 32 | ty1 << 48
  std::vector<ClippedTri> clipped;
  std::vector<uint32_t> tileCount;
  Counters counters;
  uint64_t missed = 0;  // on screen but covering no sample position
};

class RasterBackend final : public Backend {
 public:
  explicit RasterBackend(const RasterConfig& cfg) : cfg_(cfg) {}
  const char* name() const override { return "raster"; }

  void prepare(const Scene& scene, const RenderOptions& opt, EffectSet& effects,
               RenderStats& stats) override {
    scene_ = &scene;
    opt_ = opt;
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
    auto addMesh = [&](const Mesh& m, ShadingModel model) {
      const uint32_t base = uint32_t(wx_.size());
      for (size_t i = 0; i < m.positions.size(); ++i) {
        wx_.push_back(m.positions[i].x);
        wy_.push_back(m.positions[i].y);
        wz_.push_back(m.positions[i].z);
        const Vec3 n = i < m.normals.size() ? m.normals[i] : Vec3(0);
        nx_.push_back(float(n.x));
        ny_.push_back(float(n.y));
        nz_.push_back(float(n.z));
        vertMaterial_.push_back(m.material);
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
        triMaterial_.push_back(m.material);
        triModel_.push_back(uint8_t(model == ShadingModel::Phong && zeroNormal ? kModelPhongFace
                                                                                : uint8_t(model)));
        fnx_.push_back(float(fn.x));
        fny_.push_back(float(fn.y));
        fnz_.push_back(float(fn.z));
      }
    };
    for (const Mesh& m : scene.meshes) addMesh(m, modelOf(m.material));
    for (const Sphere& s : scene.spheres) {
      const int level = opt.tessellation >= 0 ? opt.tessellation : s.tessellation;
      // analytic spheres shade with their (exact at the vertices) normals, as the ray
      // tracers shade the analytic surface, whatever the shading model
      addMesh(tessellateSphere(s, std::max(0, std::min(level, 10))), ShadingModel::Phong);
    }
    // pad per-vertex arrays so shadeBatch may read whole SIMD groups past any range
    nVerts_ = wx_.size();
    for (auto* v : {&nx_, &ny_, &nz_}) v->resize(nVerts_ + kMaxLanes, 0.f);
    vertMaterial_.resize(nVerts_ + kMaxLanes, 0);
    // near plane: far below any visible feature, far above float trouble
    Vec3 lo(std::numeric_limits<double>::max()), hi(-std::numeric_limits<double>::max());
    for (size_t i = 0; i < nVerts_; ++i) {
      lo = glm::min(lo, Vec3(wx_[i], wy_[i], wz_[i]));
      hi = glm::max(hi, Vec3(wx_[i], wy_[i], wz_[i]));
    }
    const double diag = nVerts_ ? glm::length(hi - lo) : 1.0;
    nearW_ = std::max(1e-6, 1e-5 * (std::isfinite(diag) ? diag : 1.0));

    nlohmann::json& r = stats.extra["raster"];
    r["aa_pattern"] = pattern_.name;
    r["aa_samples"] = int(pattern_.offsets.size());
    r["triangles"] = indices_.size();
    r["vertices"] = nVerts_;
    r["near_plane"] = nearW_;
    r["subpixel_bits"] = kSubBits;
    r["block"] = kBlock;
    r["depth_only"] = cfg_.depthOnly;
    r["hiz"] = opt.hiz && !opt.coverageDebug;
    r["simd_target"] = currentSimdTarget();
  }

  void beginFrame(const CameraFrame& cam, Scheduler& sched, RenderStats& stats) override {
    const auto t0 = Clock::now();
    cam_ = cam;
    setup_ = ShadingSetup::make(*scene_, opt_.specular, opt_.math, cam.eye);
    // vertex stage: camera-relative positions (double subtraction, then float)
    pcx_.resize(nVerts_ + kMaxLanes, 0.f);
    pcy_.resize(nVerts_ + kMaxLanes, 0.f);
    pcz_.resize(nVerts_ + kMaxLanes, 0.f);
    verts_.resize(nVerts_);
    VertexStageJob vj;
    for (int k = 0; k < 3; ++k) {
      vj.right[k] = float(cam.right[k]);
      vj.up[k] = float(cam.up[k]);
      vj.forward[k] = float(cam.forward[k]);
    }
    vj.halfW = float(0.5 * cam.width);
    vj.halfH = float(0.5 * cam.height);
    vj.kx = float(0.5 * cam.width / (cam.tanHalfY * cam.aspect));
    vj.ky = float(0.5 * cam.height / cam.tanHalfY);
    vj.nearW = float(nearW_);
    vj.px = pcx_.data();
    vj.py = pcy_.data();
    vj.pz = pcz_.data();
    vj.out = verts_.data();
    kx_ = 0.5 * cam.width / (cam.tanHalfY * cam.aspect);
    ky_ = 0.5 * cam.height / cam.tanHalfY;
    const Vec3 eye = cam.eye;
    sched.parallelFor(nVerts_, kVertexGrain, [&](size_t b, size_t e) {
      for (size_t i = b; i < e; ++i) {
        pcx_[i] = float(wx_[i] - eye.x);
        pcy_[i] = float(wy_[i] - eye.y);
        pcz_[i] = float(wz_[i] - eye.z);
      }
      VertexStageJob j = vj;
      j.begin = b;
      j.end = e;
      vertexStage(j);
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
      s.depth.resize(np);
      s.id.resize(np);
      s.coverage.resize(np);
      s.blockFar.resize(nb);
      s.accR.resize(np);
      s.accG.resize(np);
      s.accB.resize(np);
      s.nearest.resize(np);
      s.covered.resize(np);
      s.samplePixel.resize(np);
      s.samples.reserve(np);
    }
    if (s.blockFar.size() < nb) s.blockFar.resize(nb);
    const bool debug = opt_.coverageDebug;
    std::fill_n(s.accR.begin(), np, 0.f);
    std::fill_n(s.accG.begin(), np, 0.f);
    std::fill_n(s.accB.begin(), np, 0.f);
    std::fill_n(s.nearest.begin(), np, 0.f);  // largest q over the samples
    std::fill_n(s.covered.begin(), np, 0u);
    if (debug) std::fill_n(s.coverage.begin(), np, 0u);

    const uint32_t* entries = bins_.data() + binStart_[tile.index];
    const size_t count = binStart_[tile.index + 1] - binStart_[tile.index];
    for (const auto& [ox, oy] : pattern_.offsets) {
      // clear the layer: q = 0 (far) inside the tile, +inf outside (never written, never
      // the farthest value of a block)
      const float inf = std::numeric_limits<float>::infinity();
      for (int by = 0; by < byN; ++by)
        for (int bx = 0; bx < bxN; ++bx) {
          float* d = s.depth.data() + size_t(by * bxN + bx) * kBlockPixels;
          const int lx = tw - bx * kBlock, ly = th - by * kBlock;
          for (int j = 0; j < kBlock; ++j)
            for (int i = 0; i < kBlock; ++i) d[j * kBlock + i] = (i < lx && j < ly) ? 0.f : inf;
          s.blockFar[by * bxN + bx] = 0.f;
        }
      if (!cfg_.depthOnly) std::fill_n(s.id.begin(), np, kNoTriangle);
      TileRasterJob job;
      job.entries = entries;
      job.count = count;
      job.indices = indices_.data();
      job.verts = verts_.data();
      job.clipped = clipped_.data();
      job.x0 = tile.x0; job.y0 = tile.y0; job.x1 = tile.x1; job.y1 = tile.y1;
      job.blocksX = bxN;
      job.blocksY = byN;
      job.sampleX = ox;
      job.sampleY = oy;
      job.hiz = opt_.hiz && !debug;
      job.depthOnly = cfg_.depthOnly;
      job.coverage = debug ? s.coverage.data() : nullptr;
      job.depth = s.depth.data();
      job.id = cfg_.depthOnly ? nullptr : s.id.data();
      job.blockFar = s.blockFar.data();
      rasterTile(job);
      counters.trianglesHizRejected += job.trianglesHizRejected;
      counters.blocksHizRejected += job.blocksHizRejected;
      counters.blocksTested += job.blocksTested;
      counters.fragments += job.fragments;
      for (size_t p = 0; p < np; ++p) s.nearest[p] = std::max(s.nearest[p], s.depth[p]);
      if (!cfg_.depthOnly) resolveLayer(tile, bxN, ox, oy, s, counters);
    }
    // write the tile: box filter over the samples, background where a sample saw nothing
    const float inv = 1.0f / float(pattern_.offsets.size());
    const float nS = float(pattern_.offsets.size());
    for (int y = tile.y0; y < tile.y1; ++y) {
      for (int x = tile.x0; x < tile.x1; ++x) {
        const int li = x - tile.x0, lj = y - tile.y0;
        const size_t at = size_t((lj / kBlock) * bxN + li / kBlock) * kBlockPixels +
                          (lj % kBlock) * kBlock + li % kBlock;
        const size_t fi = size_t(y) * fb.width + x;
        const float q = s.nearest[at];
        if (q > 0) {
          fb.depth[fi] = 1.0f / q;
          if (!cfg_.depthOnly) {
            ++counters.pixelsShaded;
            const float miss = nS - float(s.covered[at]);
            fb.set(x, y, Vec3f((s.accR[at] + miss * background_.x) * inv,
                               (s.accG[at] + miss * background_.y) * inv,
                               (s.accB[at] + miss * background_.z) * inv));
          }
        }
        if (debug) fb.cost[fi] = s.coverage[at];
      }
    }
  }

 private:
  static constexpr uint8_t kModelPhongFace = 3;  // Phong on a triangle with a zero vertex normal

  // Gouraud: the lighting model once per vertex of every Gouraud mesh (camera-relative).
  void shadeVertices(Scheduler& sched) {
    if (gouraudRanges_.empty()) return;
    for (auto* v : {&colR_, &colG_, &colB_, &ex_, &ey_, &ez_}) v->resize(nVerts_ + kMaxLanes, 0.f);
    for (const auto& [b0, e0] : gouraudRanges_) {
      const size_t n = e0 - b0;
      sched.parallelFor((n + 1023) / 1024, 1, [&, b0 = b0](size_t cb, size_t ce) {
        for (size_t c = cb; c < ce; ++c) {
          const size_t b = b0 + c * 1024, e = std::min<size_t>(e0, b + 1024);
          for (size_t i = b; i < e; ++i) {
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
        }
      });
    }
  }

  // Culling, clipping and binning of all triangles (see the file comment).
  void binTriangles(Scheduler& sched, RenderStats& stats) {
    grid_ = TileGrid::make(opt_.width, opt_.height, opt_.tile);
    const size_t nTiles = size_t(grid_.cols) * grid_.rows;
    const size_t nTris = indices_.size();
    const size_t nChunks = std::max<size_t>(1, (nTris + kChunkTriangles - 1) / kChunkTriangles);
    chunks_.resize(nChunks);
    int32_t sMinX = 0, sMaxX = 0, sMinY = 0, sMaxY = 0;
    for (const auto& [ox, oy] : pattern_.offsets) {
      sMinX = std::min(sMinX, ox); sMaxX = std::max(sMaxX, ox);
      sMinY = std::min(sMinY, oy); sMaxY = std::max(sMaxY, oy);
    }
    const int W = opt_.width, H = opt_.height, ts = grid_.tileSize;
    const bool cull = opt_.cullBackfaces;
    // pass 1: per chunk, cull / clip / bound, count per tile
    sched.parallelFor(nChunks, 1, [&](size_t cb, size_t ce) {
      for (size_t c = cb; c < ce; ++c) {
        ChunkBins& cbin = chunks_[c];
        cbin.entries.clear();
        cbin.rects.clear();
        cbin.clipped.clear();
        cbin.tileCount.assign(nTiles, 0);
        cbin.counters = Counters();
        cbin.missed = 0;
        const size_t t0 = c * kChunkTriangles, t1 = std::min(nTris, t0 + kChunkTriangles);
        auto emit = [&](uint32_t entry, int32_t xmin, int32_t xmax, int32_t ymin, int32_t ymax) {
          // pixels whose sample positions may lie in the bounding box, clamped to the screen
          if (xmax < 0 || ymax < 0 || xmin > W * kSubPixel || ymin > H * kSubPixel) {
            ++cbin.counters.trianglesCulledFrustum;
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
          const uint64_t tx0 = px0 / ts, tx1 = px1 / ts, ty0 = py0 / ts, ty1 = py1 / ts;
          cbin.entries.push_back(entry);
          cbin.rects.push_back(tx0 | ty0 << 16 | tx1 << 32 | ty1 << 48);
          for (uint64_t ty = ty0; ty <= ty1; ++ty)
            for (uint64_t tx = tx0; tx <= tx1; ++tx) ++cbin.tileCount[ty * grid_.cols + tx];
        };
        for (size_t t = t0; t < t1; ++t) {
          ++cbin.counters.trianglesIn;
          const auto& idx = indices_[t];
          const VertexOut& a = verts_[idx[0]];
          const VertexOut& b = verts_[idx[1]];
          const VertexOut& d = verts_[idx[2]];
          const uint32_t f = a.flags | b.flags | d.flags;
          if (f) {
            if (f & kInvalid) {
              ++cbin.counters.trianglesDegenerate;
              continue;
            }
            clipAndEmit(uint32_t(t), cbin, cull, emit);
            continue;
          }
          const int64_t area2 = int64_t(b.x - a.x) * (d.y - a.y) - int64_t(d.x - a.x) * (b.y - a.y);
          if (area2 == 0) {
            ++cbin.counters.trianglesDegenerate;
            continue;
          }
          // counter-clockwise in the world (front) is clockwise in y-down raster space
          if (cull && area2 > 0) {
            ++cbin.counters.trianglesCulledBackface;
            continue;
          }
          emit(uint32_t(t), std::min({a.x, b.x, d.x}), std::max({a.x, b.x, d.x}),
               std::min({a.y, b.y, d.y}), std::max({a.y, b.y, d.y}));
        }
      }
    });
    // merge: clipped triangles and bin offsets in chunk order
    clipped_.clear();
    std::vector<uint32_t> clipBase(nChunks);
    Counters fc;
    uint64_t missed = 0;
    for (size_t c = 0; c < nChunks; ++c) {
      clipBase[c] = uint32_t(clipped_.size());
      clipped_.insert(clipped_.end(), chunks_[c].clipped.begin(), chunks_[c].clipped.end());
      fc += chunks_[c].counters;
      missed += chunks_[c].missed;
    }
    binStart_.assign(nTiles + 1, 0);
    cursor_.resize(nChunks * nTiles);
    size_t total = 0;
    for (size_t t = 0; t < nTiles; ++t) {
      binStart_[t] = total;
      for (size_t c = 0; c < nChunks; ++c) {
        cursor_[c * nTiles + t] = uint32_t(total);
        total += chunks_[c].tileCount[t];
      }
    }
    binStart_[nTiles] = total;
    bins_.resize(total);
    // pass 2: scatter entries into the bins
    sched.parallelFor(nChunks, 1, [&](size_t cb, size_t ce) {
      for (size_t c = cb; c < ce; ++c) {
        const ChunkBins& cbin = chunks_[c];
        uint32_t* cur = cursor_.data() + c * nTiles;
        for (size_t k = 0; k < cbin.entries.size(); ++k) {
          uint32_t e = cbin.entries[k];
          if (e & kClippedBit) e = kClippedBit | ((e & ~kClippedBit) + clipBase[c]);
          const uint64_t r = cbin.rects[k];
          const uint32_t tx0 = r & 0xffff, ty0 = (r >> 16) & 0xffff, tx1 = (r >> 32) & 0xffff,
                         ty1 = (r >> 48) & 0xffff;
          for (uint32_t ty = ty0; ty <= ty1; ++ty)
            for (uint32_t tx = tx0; tx <= tx1; ++tx) bins_[cur[ty * grid_.cols + tx]++] = e;
        }
      }
    });
    stats.counters.trianglesIn += fc.trianglesIn;
    stats.counters.trianglesCulledBackface += fc.trianglesCulledBackface;
    stats.counters.trianglesCulledFrustum += fc.trianglesCulledFrustum;
    stats.counters.trianglesClipped += fc.trianglesClipped;
    stats.counters.trianglesDegenerate += fc.trianglesDegenerate;
    nlohmann::json& r = stats.extra["raster"];
    r["bin_entries"] = total;
    r["bin_chunks"] = nChunks;
    r["clipped_triangles_out"] = clipped_.size();
    r["triangles_missed_samples"] = missed;
    r["tiles"] = nTiles;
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
      const double px = pcx_[i], py = pcy_[i], pz = pcz_[i];
      const double vx = px * cam_.right.x + py * cam_.right.y + pz * cam_.right.z;
      const double vy = px * cam_.up.x + py * cam_.up.y + pz * cam_.up.z;
      const double w = px * cam_.forward.x + py * cam_.forward.y + pz * cam_.forward.z;
      v[k] = {0.5 * cam_.width * w + kx_ * vx, 0.5 * cam_.height * w - ky_ * vy, w, k};
      flags[k] = verts_[i].flags;
    }
    if (flags[0] & flags[1] & flags[2] & kOutAny) {  // all outside one plane
      ++cbin.counters.trianglesCulledFrustum;
      return;
    }
    ClipVertex poly[9];
    const int n = clipTriangle(v, flags, nearW_, poly);
    if (n < 3) {
      ++cbin.counters.trianglesCulledFrustum;
      return;
    }
    ++cbin.counters.trianglesClipped;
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
      ClippedTri ct{{X[0], X[k], X[k + 1]}, {Y[0], Y[k], Y[k + 1]}, {Q[0], Q[k], Q[k + 1]}, t};
      const uint32_t local = uint32_t(cbin.clipped.size());
      cbin.clipped.push_back(ct);
      emit(kClippedBit | local, std::min({X[0], X[k], X[k + 1]}), std::max({X[0], X[k], X[k + 1]}),
           std::min({Y[0], Y[k], Y[k + 1]}), std::max({Y[0], Y[k], Y[k + 1]}));
      any = true;
    }
    (void)any;
  }

  // Shades every visible sample of one layer and accumulates it into the tile.
  void resolveLayer(const Tile& tile, int bxN, int32_t ox, int32_t oy, TileScratch& s,
                    Counters& counters) {
    const int tw = tile.x1 - tile.x0, th = tile.y1 - tile.y0;
    const float fx = float(cam_.forward.x), fy = float(cam_.forward.y), fz = float(cam_.forward.z);
    const float rx = float(cam_.right.x), ry = float(cam_.right.y), rz = float(cam_.right.z);
    const float ux = float(cam_.up.x), uy = float(cam_.up.y), uz = float(cam_.up.z);
    SampleBuffer& sb = s.samples;
    size_t n = 0;
    for (int lj = 0; lj < th; ++lj) {
      const double yy = tile.y0 + lj + 0.5 + oy / double(kSubPixel);
      const float sy = float((1.0 - 2.0 * yy / cam_.height) * cam_.tanHalfY);
      for (int li = 0; li < tw; ++li) {
        const size_t at = size_t((lj / kBlock) * bxN + li / kBlock) * kBlockPixels +
                          (lj % kBlock) * kBlock + li % kBlock;
        const uint32_t t = s.id[at];
        if (t == kNoTriangle) continue;
        const double xx = tile.x0 + li + 0.5 + ox / double(kSubPixel);
        const float sx = float((2.0 * xx / cam_.width - 1.0) * cam_.tanHalfY * cam_.aspect);
        // the pixel's ray d (camera-relative, unit forward component) against triangle t
        const float dx = fx + sx * rx + sy * ux, dy = fy + sx * ry + sy * uy, dz = fz + sx * rz + sy * uz;
        const auto& idx = indices_[t];
        const uint32_t i0 = idx[0], i1 = idx[1], i2 = idx[2];
        const float ax = pcx_[i0], ay = pcy_[i0], az = pcz_[i0];
        const float e1x = pcx_[i1] - ax, e1y = pcy_[i1] - ay, e1z = pcz_[i1] - az;
        const float e2x = pcx_[i2] - ax, e2y = pcy_[i2] - ay, e2z = pcz_[i2] - az;
        // Moeller-Trumbore with the ray origin at the eye (0)
        const float pvx = dy * e2z - dz * e2y, pvy = dz * e2x - dx * e2z, pvz = dx * e2y - dy * e2x;
        const float det = e1x * pvx + e1y * pvy + e1z * pvz;
        const float tvx = -ax, tvy = -ay, tvz = -az;
        const float qvx = tvy * e1z - tvz * e1y, qvy = tvz * e1x - tvx * e1z, qvz = tvx * e1y - tvy * e1x;
        float u = (tvx * pvx + tvy * pvy + tvz * pvz) / det;
        float v = (dx * qvx + dy * qvy + dz * qvz) / det;
        float tt = (e2x * qvx + e2y * qvy + e2z * qvz) / det;
        if (!(std::isfinite(u) && std::isfinite(v) && std::isfinite(tt))) {  // edge-on
          u = v = 1.0f / 3.0f;
          tt = 1.0f / s.depth[at];
        }
        u = std::max(0.f, u);
        v = std::max(0.f, v);
        if (u + v > 1.f) {
          const float k = 1.f / (u + v);
          u *= k;
          v *= k;
        }
        const float w0 = 1.f - u - v;
        ++s.covered[at];
        ++counters.samplesShaded;
        const uint8_t model = triModel_[t];
        if (model == uint8_t(ShadingModel::Gouraud)) {
          s.accR[at] += w0 * colR_[i0] + u * colR_[i1] + v * colR_[i2];
          s.accG[at] += w0 * colG_[i0] + u * colG_[i1] + v * colG_[i2];
          s.accB[at] += w0 * colB_[i0] + u * colB_[i1] + v * colB_[i2];
          continue;
        }
        float px, py, pz, nx, ny, nz;
        if (model == uint8_t(ShadingModel::Flat)) {
          px = (ax + pcx_[i1] + pcx_[i2]) * (1.0f / 3.0f);
          py = (ay + pcy_[i1] + pcy_[i2]) * (1.0f / 3.0f);
          pz = (az + pcz_[i1] + pcz_[i2]) * (1.0f / 3.0f);
          nx = fnx_[t]; ny = fny_[t]; nz = fnz_[t];
        } else {
          px = tt * dx; py = tt * dy; pz = tt * dz;
          if (model == kModelPhongFace) {
            nx = fnx_[t]; ny = fny_[t]; nz = fnz_[t];
          } else {
            nx = w0 * nx_[i0] + u * nx_[i1] + v * nx_[i2];
            ny = w0 * ny_[i0] + u * ny_[i1] + v * ny_[i2];
            nz = w0 * nz_[i0] + u * nz_[i1] + v * nz_[i2];
          }
        }
        sb.px[n] = px; sb.py[n] = py; sb.pz[n] = pz;
        sb.nx[n] = nx; sb.ny[n] = ny; sb.nz[n] = nz;
        sb.ex[n] = -px; sb.ey[n] = -py; sb.ez[n] = -pz;
        sb.material[n] = triMaterial_[t];
        s.samplePixel[n] = uint32_t(at);
        ++n;
      }
    }
    if (n == 0) return;
    sb.count = n;
    shadeBatch(setup_, sb.batch(), effectMask_);
    for (size_t k = 0; k < n; ++k) {
      const uint32_t at = s.samplePixel[k];
      s.accR[at] += sb.outR[k];
      s.accG[at] += sb.outG[k];
      s.accB[at] += sb.outB[k];
    }
  }

  RasterConfig cfg_;
  const Scene* scene_ = nullptr;
  RenderOptions opt_;
  Vec3f background_{0.f};
  uint32_t effectMask_ = 0;
  SamplePattern pattern_;
  double nearW_ = 1e-6;
  // scene geometry (prepare)
  size_t nVerts_ = 0;
  std::vector<double> wx_, wy_, wz_;
  std::vector<float> nx_, ny_, nz_;
  std::vector<uint32_t> vertMaterial_;
  std::vector<std::array<uint32_t, 3>> indices_;
  std::vector<uint32_t> triMaterial_;
  std::vector<uint8_t> triModel_;
  std::vector<float> fnx_, fny_, fnz_;
  std::vector<std::pair<uint32_t, uint32_t>> gouraudRanges_;
  // per frame
  CameraFrame cam_;
  double kx_ = 1, ky_ = 1;
  ShadingSetup setup_;
  std::vector<float> pcx_, pcy_, pcz_;
  std::vector<VertexOut> verts_;
  std::vector<float> colR_, colG_, colB_, ex_, ey_, ez_;
  TileGrid grid_;
  std::vector<ChunkBins> chunks_;
  std::vector<ClippedTri> clipped_;
  std::vector<size_t> binStart_;
  std::vector<uint32_t> cursor_, bins_;
};

}  // namespace

std::unique_ptr<Backend> createRasterBackend() { return std::make_unique<RasterBackend>(RasterConfig{}); }
std::unique_ptr<Backend> createRasterBackend(const RasterConfig& config) {
  return std::make_unique<RasterBackend>(config);
}

}  // namespace tegel

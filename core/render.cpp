#include "render.h"

#include "aov.h"

#include <algorithm>
#include <chrono>
#include <cmath>

namespace tegel {

RenderOptions optionsFromScene(const Scene& scene) {
  RenderOptions o;
  o.backend = scene.render.backend;
  o.shading = scene.render.shading;
  o.specular = scene.render.specular;
  o.maxDepth = scene.render.maxDepth;
  o.spp = scene.render.spp;
  o.cull = scene.render.cull;
  o.aa = scene.render.aaFixed ? AaPattern::Fixed : AaPattern::Stratified;
  o.width = scene.image.width;
  o.height = scene.image.height;
  return o;
}

void validateOptions(const RenderOptions& o, const std::string& where) {
  auto bad = [&](const std::string& what) { throw InputError(where + ": " + what); };
  if (o.width <= 0 || o.width > 16384) bad("width must be in 1..16384, got " + std::to_string(o.width));
  if (o.height <= 0 || o.height > 16384) bad("height must be in 1..16384, got " + std::to_string(o.height));
  if (o.spp <= 0 || o.spp > 4096) bad("spp must be in 1..4096, got " + std::to_string(o.spp));
  if (o.maxDepth < 0 || o.maxDepth > 64) bad("max_depth must be in 0..64, got " + std::to_string(o.maxDepth));
  if (o.tile <= 0 || o.tile > 4096) bad("tile must be in 1..4096, got " + std::to_string(o.tile));
  if (o.threads < 0 || o.threads > 1024) bad("threads must be in 0..1024, got " + std::to_string(o.threads));
  if (!(o.minWeight >= 0 && o.minWeight < 1)) bad("min weight must be in [0, 1)");
  if (o.cropW != 0 || o.cropH != 0) {
    if (o.cropW <= 0 || o.cropH <= 0 || o.cropX < 0 || o.cropY < 0 || o.cropX + o.cropW > o.width ||
        o.cropY + o.cropH > o.height)
      bad("crop " + std::to_string(o.cropX) + "," + std::to_string(o.cropY) + "," +
          std::to_string(o.cropW) + "," + std::to_string(o.cropH) + " is not inside the " +
          std::to_string(o.width) + "x" + std::to_string(o.height) + " image");
  }
}

Renderer::Renderer(const Scene& scene, const RenderOptions& opt, std::unique_ptr<Backend> backend)
    : scene_(scene), opt_(opt), backend_(std::move(backend)), sched_(opt.threads) {
  using Clock = std::chrono::steady_clock;
  base_.backend = backend_->name();
  base_.scene = scene.file.string();
  base_.threads = sched_.threads();
  base_.tile = opt.tile;
  base_.width = opt.width;
  base_.height = opt.height;
  base_.spp = opt.spp;
  base_.maxDepth = opt.maxDepth;
  base_.shading = toString(opt.shading);
  base_.specular = toString(opt.specular);
  base_.math = toString(opt.math);
  base_.triangles = scene.triangleCount();
  base_.spheres = scene.spheres.size();
  base_.warnings = scene.warnings;
  base_.effects = analyzeEffects(scene, opt.maxDepth, opt.spp, opt.effectsAll);
  if (opt.aovs && !backend_->supportsAov())
    throw InputError(std::string("--aov: the ") + backend_->name() + " backend has no AOV pass");
  const auto t0 = Clock::now();
  backend_->prepare(scene, opt_, base_.effects, base_);
  base_.seconds.prepare = std::chrono::duration<double>(Clock::now() - t0).count();
  // every warning in the stats' `warnings` (the scene's, then the effects the backend
  // dropped), not only on the terminal
  for (const auto& [effect, why] : base_.effects.dropped)
    base_.warnings.push_back(std::string(effectName(effect)) + " not simulated: " + why);
}

void Renderer::renderFrame(const Camera& camera, Framebuffer& fb, RenderStats& stats,
                           const std::function<void()>& onTileDone, TileSource* source) {
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  stats = base_;
  fb.aovs = opt_.aovs;  // the AOV planes asked for, and only those, allocated
  fb.resize(opt_.width, opt_.height);  // cleared tile by tile below (the tiles cover the image)
  const CameraFrame cam = CameraFrame::make(camera, opt_.width, opt_.height);
  backend_->beginFrame(cam, sched_, stats);
  TileGrid grid = TileGrid::make(opt_.width, opt_.height, opt_.tile, opt_.tileOrder);
  const bool crop = opt_.cropW > 0 && opt_.cropH > 0;
  const int cx1 = opt_.cropX + opt_.cropW, cy1 = opt_.cropY + opt_.cropH;
  if (crop)  // only the tiles that touch the crop rectangle
    std::erase_if(grid.tiles, [&](const Tile& t) {
      return t.x1 <= opt_.cropX || t.x0 >= cx1 || t.y1 <= opt_.cropY || t.y0 >= cy1;
    });
  perTile_.assign(size_t(grid.cols) * grid.rows, Counters{});
  const Vec3 bg = scene_.image.background;
  uint32_t keep = backend_->unclearedChannels();
  // a backend without cost data leaves the channel as it is; it is cleared (once) only
  // when it may hold another render's values
  const bool writesCost = backend_->writesCost();
  const bool costKept = keep & Backend::kChannelCost;  // by the backend's contract
  const bool costZeroBefore = fb.costZero;
  const uint32_t aovs = opt_.aovs;
  if (!writesCost && fb.costZero) keep |= Backend::kChannelCost;
  const auto tileFn = [&](const Tile& t, int) {
    if (keep != 7) fb.clearRect(bg, t.x0, t.y0, t.x1, t.y1, keep);
    backend_->renderTile(t, fb, perTile_[t.index]);
    if (aovs) backend_->renderAov(t, fb, perTile_[t.index]);
  };
  if (!source) {
    stats.tiles = sched_.run(grid, tileFn, onTileDone);
  } else {
    // batch by batch, as the source deals them; records re-based to the frame's start
    stats.tiles.clear();
    TileGrid part = grid;
    source->begin(grid);
    for (std::vector<int> batch = source->next(); !batch.empty(); batch = source->next()) {
      part.tiles.clear();
      for (const int i : batch) part.tiles.push_back(grid.tiles[size_t(i)]);
      const double offset = std::chrono::duration<double>(Clock::now() - t0).count();
      std::vector<TileRecord> recs = sched_.run(part, tileFn, onTileDone);
      for (TileRecord& r : recs) r.start += offset;
      source->rendered(batch, grid, fb, recs, perTile_);
      stats.tiles.insert(stats.tiles.end(), recs.begin(), recs.end());
    }
    source->finish(grid, fb, stats.tiles, perTile_);
    std::sort(stats.tiles.begin(), stats.tiles.end(),
              [](const TileRecord& a, const TileRecord& b) { return a.index < b.index; });
  }
  const bool whole = !source || source->assembles();
  if (crop && whole) {
    const Framebuffer full = fb;
    fb.clear(scene_.image.background);
    for (int y = opt_.cropY; y < cy1; ++y)
      for (int x = opt_.cropX; x < cx1; ++x) {
        const size_t i = size_t(y) * fb.width + x;
        std::copy_n(&full.rgb[3 * i], 3, &fb.rgb[3 * i]);
        fb.depth[i] = full.depth[i];
        fb.cost[i] = full.cost[i];
        if (aovs) {
          if (!fb.aovDepth.empty()) fb.aovDepth[i] = full.aovDepth[i];
          if (!fb.objectId.empty()) fb.objectId[i] = full.objectId[i];
          if (!fb.triangleId.empty()) fb.triangleId[i] = full.triangleId[i];
          for (int k = 0; k < 3; ++k) {
            if (!fb.aovNormal.empty()) fb.aovNormal[3 * i + k] = full.aovNormal[3 * i + k];
            if (!fb.aovAlbedo.empty()) fb.aovAlbedo[3 * i + k] = full.aovAlbedo[3 * i + k];
          }
        }
      }
  }
  if (writesCost || (aovs & kAovCost)) fb.costZero = false;
  else fb.costZero = costKept ? costZeroBefore : true;  // kept as it was / zero in every tile
  backend_->endFrame(stats);
  for (const Counters& c : perTile_) stats.counters += c;  // merged in tile order
  if (opt_.validate && whole) {
    const auto [bx, by] = fb.firstInvalidPixel();
    if (bx >= 0) {
      const float* p = fb.pixel(bx, by);
      throw ValidationError("validate: pixel " + std::to_string(bx) + "," + std::to_string(by) +
                            " is not finite (rgb " + std::to_string(p[0]) + " " + std::to_string(p[1]) +
                            " " + std::to_string(p[2]) + ", depth " +
                            std::to_string(fb.depth[size_t(by) * fb.width + bx]) +
                            "); re-render it alone with --pixel " + std::to_string(bx) + "," +
                            std::to_string(by));
    }
  }
  stats.seconds.render = std::chrono::duration<double>(Clock::now() - t0).count();
}

}  // namespace tegel

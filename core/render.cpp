#include "render.h"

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
  o.cullBackfaces = scene.render.cullBackfaces;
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
  if (o.sahBins < 2 || o.sahBins > 256) bad("sah bins must be in 2..256");
  if (!(o.minWeight >= 0 && o.minWeight < 1)) bad("min weight must be in [0, 1)");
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
  const auto t0 = Clock::now();
  backend_->prepare(scene, opt_, base_.effects, base_);
  base_.seconds.prepare = std::chrono::duration<double>(Clock::now() - t0).count();
}

void Renderer::renderFrame(const Camera& camera, Framebuffer& fb, RenderStats& stats,
                           const std::function<void()>& onTileDone) {
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  stats = base_;
  fb.resize(opt_.width, opt_.height);
  fb.clear(scene_.image.background);
  const CameraFrame cam = CameraFrame::make(camera, opt_.width, opt_.height);
  backend_->beginFrame(cam, sched_, stats);
  const TileGrid grid = TileGrid::make(opt_.width, opt_.height, opt_.tile, opt_.tileOrder);
  std::vector<Counters> perTile(grid.tiles.size());
  stats.tiles = sched_.run(
      grid, [&](const Tile& t, int) { backend_->renderTile(t, fb, perTile[t.index]); }, onTileDone);
  backend_->endFrame(stats);
  for (const Counters& c : perTile) stats.counters += c;  // merged in tile order
  stats.seconds.render = std::chrono::duration<double>(Clock::now() - t0).count();
}

}  // namespace tegel

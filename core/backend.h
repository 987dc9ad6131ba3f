// The interface every rendering backend implements (raster, ray, reference).
// Data flow (docs/architecture.md): prepare() once per scene (BVH build, static geometry), then per
// frame beginFrame() (camera-dependent work: vertex stage, binning), then renderTile() for
// every tile in parallel (each writes only its own pixels of the framebuffer and counts
// into its own Counters), then endFrame().
#pragma once

#include "camera.h"
#include "sampling.h"
#include "effects.h"
#include "framebuffer.h"
#include "scheduler.h"
#include "stats.h"

#include <map>
#include <memory>
#include <string>

namespace tegel {

// Knob name -> value (flags: 0 or 1), e.g. {"sah_bins", 32}, {"hiz", 0}.
using BackendKnobs = std::map<std::string, int>;

// Everything that steers a render: the scene's render/image blocks with command-line
// overrides applied (resolveOptions), plus knobs that only exist on the command line.
struct RenderOptions {
  std::string backend = "ray";  // a registered backend's name (cli/backends.h)
  ShadingModel shading = ShadingModel::Phong;
  bool shadingForced = false;  // --shading given: overrides per-material shading keys
  SpecularModel specular = SpecularModel::Blinn;
  int maxDepth = 5;
  int spp = 1;
  CullMode cull = CullMode::Auto;  // render.cull_backfaces (core/scene.h)
  AaPattern aa = AaPattern::Stratified;  // render.aa (core/sampling.h); the rasterizer's is always fixed
  int width = 640, height = 360;
  int threads = 0;  // 0: all cores
  int tile = 32;
  TileOrder tileOrder = TileOrder::RowMajor;
  bool effectsAll = false;     // --effects all: the general kernel
  MathMode math = MathMode::Exact;
  double minWeight = 1.0 / 256.0;  // rays whose weight falls below this are not traced
  // Backend-only settings (--sah-bins, --no-hiz, ...), by knob name: each backend defines its
  // own knobs and config struct (cli/backends.h builds the config from these values); core
  // carries them without reading them. Absent: the backend's default.
  BackendKnobs knobs;
  // Debugging a bad pixel: render only the tiles that touch the crop rectangle (pixels
  // outside it keep the background), and/or check every buffer for NaN/Inf afterwards.
  int cropX = 0, cropY = 0, cropW = 0, cropH = 0;  // cropW == 0: whole frame
  bool validate = false;
  // AOV layers to produce (core/aov.h AovLayer bits; --aov): 0 = none, and then nothing of
  // them is allocated or computed.
  uint32_t aovs = 0;
};

class Backend {
 public:
  virtual ~Backend() = default;
  virtual const char* name() const = 0;
  virtual void prepare(const Scene& scene, const RenderOptions& opt, EffectSet& effects,
                       RenderStats& stats) = 0;
  virtual void beginFrame(const CameraFrame& cam, Scheduler& sched, RenderStats& stats) {
    (void)cam; (void)sched; (void)stats;
  }
  virtual void renderTile(const Tile& tile, Framebuffer& fb, Counters& counters) = 0;
  virtual void endFrame(RenderStats& stats) { (void)stats; }
  // Framebuffer channels the Renderer must not clear before renderTile (valid after
  // prepare): those the backend writes at every pixel of every tile it renders, and those
  // it leaves as they were by contract (a depth-only pass keeps the colour, as a GL depth
  // pass with the colour writes masked does). The Renderer clears the other channels tile
  // by tile (colour to the background, depth to +inf, cost to 0). Bit set of kChannel*.
  static constexpr uint32_t kChannelRgb = 1, kChannelDepth = 2, kChannelCost = 4;
  virtual uint32_t unclearedChannels() const { return 0; }
  // Whether renderTile may write fb.cost (valid after prepare). A backend that records no
  // per-pixel cost returns false; then the Renderer clears the cost channel only when the
  // framebuffer does not already know it is all zero (Framebuffer::costZero), which saves a
  // full-frame 4-byte-per-pixel stream per frame (the raster backend's Phong frames).
  virtual bool writesCost() const { return true; }
  // The AOV pass (core/aov.h), called by the Renderer only when options.aovs is non-zero,
  // right after renderTile for the same tile on the same worker: writes the AOV planes the
  // framebuffer has (Framebuffer::aovs) at every pixel of the tile, for the surface seen
  // through the pixel centre (storeAov), and with kAovCost, fb.cost if renderTile did not.
  // Its rays and fragments are not counted in `counters`' colour work. A backend without an
  // AOV pass leaves the planes at "nothing seen" (supportsAov false: the CLI refuses --aov).
  virtual bool supportsAov() const { return false; }
  virtual void renderAov(const Tile& tile, Framebuffer& fb, Counters& counters) {
    (void)tile; (void)fb; (void)counters;
  }
};

}  // namespace tegel

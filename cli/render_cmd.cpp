// `tegel render SCENE.json... -o OUT.png [flags]`: loads every scene, prepares each backend
// once (static geometry, BVH), renders the still image or every animation frame (or the
// `--frames A-B` sub-range), writes images and the optional stats JSON, Chrome trace and
// cost heatmap, each to a temporary file, and renames them all into place at the end (all
// or nothing: StagedOutputs), or, with --resume, frame by frame with a manifest (batch.h).
// All scenes and output names are checked before the first frame renders. Exit 0 ok, 2 bad
// input, 1 internal error.
#include "backends.h"
#include "batch.h"
#include "commands.h"
#include "distributed.h"
#include "options.h"
#include "resources.h"

#include "core/aov.h"
#include "core/files.h"
#include "core/heatmap.h"
#include "core/image_io.h"
#include "core/progress.h"
#include "core/trace.h"

#include <chrono>
#include <cstdio>
#include <iostream>
#include <map>
#include <set>
#include <optional>
#include <unistd.h>

namespace tegel {
namespace {

using Clock = std::chrono::steady_clock;

struct RenderArgs {
  std::vector<std::string> scenes;
  std::string output;
  std::string statsPath;
  std::string tracePath;
  std::string heatmapPath;
  std::string heatmapMode = "tile";
  std::string heatmapScale = "linear";
  std::string frames;
  bool quiet = false;
  std::string resume;  // "" (all or nothing), "on" (--resume), "force" (--resume=force)
  std::string aov;     // --aov depth,normal,... (core/aov.h)
  std::string distributed = "auto";  // under mpirun: tiles | frames | auto (distributed.h)
  std::string printScene;  // --print-scene: the resolved scene as tegel JSON ({scene} as for --stats)
  CliRenderFlags flags;
};

double secondsBetween(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

// One scene to render, with everything resolved before the first frame.
struct Job {
  std::string file;
  std::string stem;
  Scene scene;
  RenderOptions opt;
  Clock::time_point loadStart, loadEnd;
  bool animated = false;
  int firstFrame = 0, lastFrame = 0;
  std::string imagePattern, heatmapPattern, statsPath, tracePath, printScenePath;
};

void checkFolder(const std::string& p, const std::string& flag) {
  try {
    checkWritable(p);
  } catch (const InputError& e) {
    throw InputError(flag + ": " + e.what());
  }
}

// An output that is a file some scene reads would overwrite that input: `--stats
// scene.json`, `--stats meshes/bunny.obj`, or the .mtl assimp read with an OBJ. Compared as
// files (another spelling, a symlink, a hard link), against every scene of the call.
void checkNotInput(const std::string& out, const std::string& flag, const std::vector<Job>& jobs) {
  std::error_code ec;
  if (!std::filesystem::exists(out, ec)) return;  // a new file is no input
  for (const Job& j : jobs) {
    if (std::filesystem::equivalent(out, j.file, ec))
      throw InputError(flag + ": " + out + " is the input scene file " + j.file + " (it would be overwritten)");
    for (const SceneInput& in : j.scene.inputs)
      if (std::filesystem::equivalent(out, in.path, ec))
        throw InputError(flag + ": " + out + " is the input file " + in.path.string() + " of " + j.file + " (" +
                         in.what + "; it would be overwritten)");
  }
}

// What the plan writes: every output of every job, checked and named before the first frame.
struct Plan {
  std::vector<Job> jobs;
  std::vector<std::filesystem::path> outputs;
};

// `checkOutputs` false: the other ranks of a distributed render, whose outputs rank 0 checked.
Plan planJobs(const RenderArgs& a, HeatmapMode& heatmapMode, HeatmapOptions& heatmapOpt, bool checkOutputs = true) {
  if (a.scenes.empty()) throw InputError("render: no scene file given");
  if (a.distributed != "tiles" && a.distributed != "frames" && a.distributed != "auto")
    throw InputError("--distributed: unknown mode '" + a.distributed + "' (tiles, frames or auto)");
  heatmapMode = parseHeatmapMode(a.heatmapMode, "--heatmap-mode");
  heatmapOpt.scale = parseHeatmapScale(a.heatmapScale, "--heatmap-scale");
  std::optional<FrameRange> range;
  if (!a.frames.empty()) range = parseFrameRange(a.frames, "--frames");
  const bool several = a.scenes.size() > 1;
  Plan plan;
  std::vector<Job>& jobs = plan.jobs;
  struct Claim {
    std::string path, flag, who;
  };
  std::vector<Claim> claims;
  std::map<std::string, size_t> claimed;                // output file -> claims
  std::map<std::string, std::filesystem::path> folders;  // output folder as given -> canonical
  // One file, however spelled (./a.png, an absolute path, a symlinked folder): the key is the
  // folder's canonical path and the name, the directory entry the final rename replaces.
  auto claim = [&](const std::string& path, const std::string& flag, const std::string& who) {
    const std::filesystem::path p(path);
    const std::string dir = p.parent_path().string();
    auto f = folders.find(dir);
    if (f == folders.end()) {
      std::error_code ec;
      std::filesystem::path canon = std::filesystem::weakly_canonical(dir.empty() ? "." : dir, ec);
      f = folders.emplace(dir, ec ? p.parent_path().lexically_normal() : canon).first;
    }
    auto [it, fresh] = claimed.emplace((f->second / p.filename()).string(), claims.size());
    if (!fresh) {
      const Claim& c = claims[it->second];
      throw InputError("ambiguous outputs: " + path + " would be written by " + c.who + " (" + c.flag + ") and by " +
                       who + " (" + flag + ")" +
                       (c.flag == flag ? " (use {scene} or a %04d frame pattern in the path; see --help)"
                                       : " (the same file)"));
    }
    claims.push_back({path, flag, who});
  };
  for (const std::string& file : a.scenes) {
    Job j;
    j.file = file;
    j.stem = std::filesystem::path(file).stem().string();
    j.loadStart = Clock::now();
    j.scene = loadScene(file, a.flags.importOptions());
    j.opt = a.flags.resolve(j.scene);
    if (!a.aov.empty()) j.opt.aovs = parseAovList(a.aov, "--aov");
    if (dist::active() && !a.flags.threads) j.opt.threads = dist::threadsPerRank();  // the node's cores, shared
    checkRenderMemory(j.scene, j.opt, file);  // refused up front, not OOM-killed half way
    j.loadEnd = Clock::now();
    j.animated = j.scene.animation.frames > 0;
    if (range) {
      if (!j.animated) throw InputError("--frames: " + file + " has no animation block");
      if (range->last >= j.scene.animation.frames)
        throw InputError("--frames: " + a.frames + " is outside " + file + "'s frames 0-" +
                         std::to_string(j.scene.animation.frames - 1));
      j.firstFrame = range->first;
      j.lastFrame = range->last;
    } else {
      j.firstFrame = 0;
      j.lastFrame = j.animated ? j.scene.animation.frames - 1 : 0;
    }
    j.imagePattern = outputPattern(a.output, j.stem, several, j.animated, true, "-o");
    if (!a.heatmapPath.empty())
      j.heatmapPattern = outputPattern(a.heatmapPath, j.stem, several, j.animated, true, "--heatmap");
    if (!a.statsPath.empty()) j.statsPath = outputPattern(a.statsPath, j.stem, several, j.animated, false, "--stats");
    if (!a.tracePath.empty()) j.tracePath = outputPattern(a.tracePath, j.stem, several, j.animated, false, "--trace");
    // validate every output before anything renders
    for (int f = j.firstFrame; f <= j.lastFrame; ++f) {
      const std::string who = file + (j.animated ? " frame " + std::to_string(f) : std::string());
      const std::string img = substituteFrame(j.imagePattern, f);
      if (f == j.firstFrame && checkOutputs) checkOutputPath(img);
      claim(img, "-o", who);
      for (const std::filesystem::path& side : aovSidecars(img, j.opt.aovs)) {
        if (f == j.firstFrame) checkOutputPath(side);
        claim(side.string(), "--aov", who);
      }
      if (!j.heatmapPattern.empty()) {
        const std::string heat = substituteFrame(j.heatmapPattern, f);
        if (f == j.firstFrame && checkOutputs) checkOutputPath(heat);
        claim(heat, "--heatmap", who);
      }
    }
    if (!j.statsPath.empty()) {
      if (checkOutputs) checkFolder(j.statsPath, "--stats");
      claim(j.statsPath, "--stats", file);
    }
    if (!j.tracePath.empty()) {
      if (checkOutputs) checkFolder(j.tracePath, "--trace");
      claim(j.tracePath, "--trace", file);
    }
    if (!a.printScene.empty()) {
      j.printScenePath = outputPattern(a.printScene, j.stem, several, false, false, "--print-scene");
      checkFolder(j.printScenePath, "--print-scene");
      claim(j.printScenePath, "--print-scene", file);
    }
    if (dist::rank() == 0)
      for (const std::string& w : j.scene.warnings) std::cerr << "tegel render: warning: " << w << "\n";
    jobs.push_back(std::move(j));
  }
  // after every scene is loaded: a later scene's meshes are inputs for an earlier one's --stats
  for (const Claim& c : claims) {
    if (checkOutputs) checkNotInput(c.path, c.flag, jobs);
    plan.outputs.emplace_back(c.path);
  }
  return plan;
}

// What Framebuffer::cost counts: the backend may say so in stats.extra["cost_unit"];
// otherwise the ray tracers count rays per pixel and the rasterizer (--coverage-debug)
// coverage per pixel.
std::string costUnit(const RenderStats& stats) {
  if (stats.extra.is_object() && stats.extra.contains("cost_unit") && stats.extra["cost_unit"].is_string())
    return stats.extra["cost_unit"].get<std::string>();
  if (stats.backend == "ray" || stats.backend == "reference") return "rays";
  if (stats.backend == "raster") return "coverage";
  return "cost";
}

// What --resume compares: the scene file, every file it reads (meshes, an OBJ's .mtl, a
// glTF's buffers), and the options that change pixels (not threads, tile size or order: the
// output is bit-identical for any of them), with the heatmap's mode and scale.
std::string resumeConfig(const RenderArgs& a, const Job& j) {
  uint64_t h = fnv1a64("tegel-resume-1");
  auto add = [&h](std::string_view s) {
    h = fnv1a64(std::to_string(s.size()) + ":", h);
    h = fnv1a64(s, h);
  };
  add(readTextFile(j.file));
  for (const SceneInput& in : j.scene.inputs) add(readTextFile(in.path));
  const RenderOptions& o = j.opt;
  char buf[512];
  std::snprintf(buf, sizeof buf, "%s %d %d %d %d %d %d %d %d %d %d %d %a %d %d %d %d",
                o.backend.c_str(), int(o.shading), int(o.shadingForced), int(o.specular), o.maxDepth, o.spp,
                int(o.cull), int(o.aa), o.width, o.height, int(o.effectsAll), int(o.math), o.minWeight,
                o.cropX, o.cropY, o.cropW, o.cropH);
  add(buf);
  if (o.aovs) add("aov " + aovListString(o.aovs));
  for (const auto& [name, value] : o.knobs) add(name + "=" + std::to_string(value));  // backend knobs
  add(j.heatmapPattern.empty() ? std::string("-") : a.heatmapMode + " " + a.heatmapScale);
  return hex64(h);
}

void renderJob(const RenderArgs& a, Job& j, HeatmapMode heatmapMode, const HeatmapOptions& heatmapOpt,
               Clock::time_point t0, Progress& progress, StagedOutputs* staged, ResumeManifest* manifest) {
  const RenderOptions& opt = j.opt;
  TraceRecorder trace(t0);
  trace.complete("load", "phase", trace.micros(j.loadStart), secondsBetween(j.loadStart, j.loadEnd) * 1e6,
                 {{"scene", j.file}, {"triangles", j.scene.triangleCount()}, {"spheres", j.scene.spheres.size()}});

  // --resume: the frames whose files match the manifest are done
  auto frameFiles = [&j](int f) {
    std::vector<std::string> files{substituteFrame(j.imagePattern, f)};
    for (const std::filesystem::path& side : aovSidecars(files[0], j.opt.aovs)) files.push_back(side.string());
    if (!j.heatmapPattern.empty()) files.push_back(substituteFrame(j.heatmapPattern, f));
    return files;
  };
  std::vector<int> todo;
  for (int f = j.firstFrame; f <= j.lastFrame; ++f)
    if (!manifest || !manifest->done(f, frameFiles(f))) todo.push_back(f);
  const bool distributed = dist::active(), rank0 = dist::rank() == 0;
  if (distributed) dist::broadcast(todo);  // rank 0's manifest decides
  const int frames = int(todo.size());
  // distributed (docs/distributed.md): the tiles of each frame or whole frames across ranks
  // AOV layers travel only with whole frames (tile blocks carry colour, depth and cost)
  const bool framesMode = distributed && (a.distributed == "frames" || opt.aovs ||
                                          (a.distributed == "auto" && frames >= dist::size()));
  if (distributed && rank0 && opt.aovs && a.distributed == "tiles" && !a.quiet)
    std::cerr << "tegel render: warning: --aov: tiles mode carries no AOV layers; each rank renders whole "
                 "frames (--distributed frames)\n";
  const bool tilesMode = distributed && !framesMode;
  if ((manifest || distributed) && frames == 0) {
    if (!a.quiet)
      std::cerr << "tegel render: --resume: every frame of " << j.file << " is already done ("
                << manifest->path().string() << "); nothing rendered\n";
    return;
  }
  if (manifest && !a.quiet)
    std::cerr << "tegel render: --resume: " << (j.lastFrame - j.firstFrame + 1 - frames) << " of "
              << (j.lastFrame - j.firstFrame + 1) << " frames of " << j.file << " already done ("
              << manifest->path().string() << ")\n";
  auto profiled = std::make_unique<ProfilingBackend>(createBackend(opt));
  ProfilingBackend* prof = profiled.get();
  Renderer renderer(j.scene, opt, std::move(profiled));
  // warnings past the scene's (printed when it was loaded): dropped effects, and those the
  // frames add (the rasterizer's culled objects); each once
  std::set<std::string> warned(j.scene.warnings.begin(), j.scene.warnings.end());
  auto printWarnings = [&warned](const std::vector<std::string>& ws) {
    for (const std::string& w : ws)
      if (warned.insert(w).second) std::cerr << "tegel render: warning: " << w << "\n";
  };
  printWarnings(renderer.baseStats().warnings);
  trace.complete("prepare", "phase", trace.micros(prof->prepareStart()),
                 secondsBetween(prof->prepareStart(), prof->prepareEnd()) * 1e6,
                 {{"backend", renderer.baseStats().backend},
                  {"what", findBackend(opt.backend)->prepareWhat},
                  {"extra", renderer.baseStats().extra}});

  const TileGrid grid = TileGrid::make(opt.width, opt.height, opt.tile, opt.tileOrder);
  progress.start(frames, int64_t(grid.tiles.size()), "tegel render " + j.stem + ":");

  Framebuffer fb;
  RenderStats stats;
  nlohmann::json frameList = nlohmann::json::array();
  const bool tracing = !j.tracePath.empty();
  size_t framesRendered = 0;
  double renderSum = 0, writeSum = 0;
  Counters total;
  // frames mode: rank 0 deals the frames (to itself too); otherwise every rank takes them in order
  std::optional<dist::FrameDealer> frameDealer;
  if (framesMode) frameDealer.emplace(dist::nextStep(), todo);
  size_t cursor = 0;
  dist::FrameDone lastDone;
  bool haveDone = false;
  uint64_t remoteRays = 0, remoteSamples = 0;
  // rank 0: another rank's finished frame (frames mode): recorded as if rendered here
  auto onRemoteFrame = [&](const dist::FrameDone& d) {
    const std::string img = substituteFrame(j.imagePattern, d.frame);
    if (manifest) manifest->record(d.frame, frameFiles(d.frame));
    if (staged)
      for (const std::string& file : frameFiles(d.frame)) staged->adopt(file, dist::pidOf(d.rank));
    renderSum += d.renderSeconds;
    writeSum += d.writeSeconds;
    remoteRays += d.rays;
    remoteSamples += d.samples;
    if (!j.statsPath.empty())
      frameList.push_back({{"frame", d.frame},
                           {"output", img},
                           {"rank", d.rank},
                           {"seconds", {{"render", d.renderSeconds}, {"write", d.writeSeconds}}},
                           {"rays", d.rays},
                           {"samples_shaded", d.samples}});
    progress.frameDone(d.frame, img, d.renderSeconds + d.writeSeconds);
  };
  auto nextFrame = [&]() -> int {
    if (!frameDealer) return cursor < todo.size() ? todo[cursor++] : -1;
    const int f = frameDealer->next(haveDone ? &lastDone : nullptr);
    if (rank0)
      for (const dist::FrameDone& d : frameDealer->drain()) onRemoteFrame(d);
    return f;
  };
  for (int f = nextFrame(); f >= 0; f = nextFrame()) {
    const Camera cam = j.animated ? j.scene.cameraAtFrame(f) : j.scene.camera;
    const auto fs = Clock::now();
    const double idleBefore = dist::localStats().idleSeconds;
    std::unique_ptr<TileSource> tileSource;
    dist::TileDealer* tileDealer = nullptr;
    if (tilesMode) {
      const int step = dist::nextStep();
      if (rank0) {
        auto d = std::make_unique<dist::TileDealer>(step, renderer.scheduler().threads(), &progress);
        tileDealer = d.get();
        tileSource = std::move(d);
      } else {
        tileSource = std::make_unique<dist::TileWorker>(step, renderer.scheduler().threads(), &prof->tileCpuSeconds());
      }
    }
    if (distributed && rank0)  // a failure another rank reported ends this frame too
      renderer.renderFrame(cam, fb, stats, [&progress] { progress.tileDone(); dist::checkFailure(); }, tileSource.get());
    else
      renderer.renderFrame(cam, fb, stats, [&progress] { progress.tileDone(); }, tileSource.get());
    const auto fe = Clock::now();
    if (distributed) {
      dist::localStats().busySeconds += secondsBetween(fs, fe) - (dist::localStats().idleSeconds - idleBefore);
    }
    if (tilesMode && !rank0) {  // this rank's tiles went to rank 0, which writes the frame
      ++framesRendered;
      if (tracing) {
        trace.complete("render", "phase", trace.micros(fs), secondsBetween(fs, fe) * 1e6,
                       {{"frame", f}, {"tiles", stats.tiles.size()}, {"rank", dist::rank()}});
        if (!stats.tiles.empty())
          trace.tiles(stats.tiles, trace.micros(prof->schedulerStart(stats.tiles)), f, prof->tileCounters(),
                      prof->tileCpuSeconds(), stats.counterGroup);
      }
      continue;
    }
    printWarnings(stats.warnings);

    // heatmap first: a cost map the backend cannot give is an input error, before writing
    std::optional<HeatmapImage> heat;
    if (!j.heatmapPattern.empty()) {
      if (heatmapMode == HeatmapMode::Tile) {
        heat = makeTileHeatmap(fb.width, fb.height, stats.tiles, &fb, heatmapOpt);
      } else if (heatmapMode == HeatmapMode::TileCpu) {
        std::vector<TileRecord> cpu = stats.tiles;
        std::vector<double> cpuSeconds = prof->tileCpuSeconds();
        if (tileDealer)  // the other ranks' tiles
          for (const auto& [index, sec] : tileDealer->remoteCpu())
            if (size_t(index) < cpuSeconds.size()) cpuSeconds[size_t(index)] = sec;
        for (TileRecord& r : cpu)
          if (size_t(r.index) < cpuSeconds.size()) r.seconds = cpuSeconds[r.index];
        HeatmapOptions o = heatmapOpt;
        o.tileUnit = "cpu ms/tile";
        heat = makeTileHeatmap(fb.width, fb.height, cpu, &fb, o);
      } else {
        heat = makeCostHeatmap(fb, costUnit(stats), "--heatmap-mode cost", heatmapOpt);
      }
    }
    const std::string img = substituteFrame(j.imagePattern, f);
    const auto ws = Clock::now();
    try {
      // staged: renamed into place together at the end; --resume: each file now, then recorded
      writeImage(img, fb, staged);
      if (heat) writeHeatmap(substituteFrame(j.heatmapPattern, f), *heat, staged);
      if (manifest) manifest->record(f, frameFiles(f));
    } catch (const InputError& e) {
      if (!j.animated) throw;
      throw InputError(j.file + " frame " + std::to_string(f) + ": " + e.what() +
                       (manifest ? " (the frames before it are kept: rerun with --resume)"
                                 : " (no frame is kept: the outputs of a call appear together or not at all)"));
    }
    const auto we = Clock::now();

    // trace: render phase (with the frame setup nested in it), tiles, write. Recorded only for
    // --trace, and the per-frame stats only for --stats: a 10,000-frame run kept them all
    // (RSS 141 MB at frame 100, 242 MB at frame 10,000, scripts/long_run.py)
    ++framesRendered;
    if (tracing) {
      const nlohmann::json counters = countersToJson(stats.counters, stats.counterGroup);
      std::vector<TileRecord> mine = stats.tiles;  // the other ranks trace their own tiles
      std::erase_if(mine, [](const TileRecord& r) { return r.rank != 0; });
      trace.complete("render", "phase", trace.micros(fs), secondsBetween(fs, fe) * 1e6,
                     {{"frame", f}, {"tiles", stats.tiles.size()}, {"counters", counters}});
      trace.complete("setup", "phase", trace.micros(prof->setupStart()),
                     secondsBetween(prof->setupStart(), prof->setupEnd()) * 1e6,
                     {{"frame", f}, {"what", "beginFrame: vertex stage, binning (camera-dependent work)"}});
      if (!mine.empty())
        trace.tiles(mine, trace.micros(prof->schedulerStart(mine)), f, prof->tileCounters(), prof->tileCpuSeconds(),
                    stats.counterGroup);
      trace.complete("write", "phase", trace.micros(ws), secondsBetween(ws, we) * 1e6,
                     {{"frame", f}, {"file", img}});
      trace.counter("rays", trace.micros(fe), {{"rays", stats.counters.rays()}});
      trace.counter("samples_shaded", trace.micros(fe), {{"samples", stats.counters.samplesShaded}});
    }

    renderSum += stats.seconds.render;
    writeSum += secondsBetween(ws, we);
    total += stats.counters;
    if (!j.statsPath.empty())
      frameList.push_back({{"frame", f},
                           {"output", img},
                           {"seconds", {{"render", stats.seconds.render}, {"write", secondsBetween(ws, we)}}},
                           {"rays", stats.counters.rays()},
                           {"samples_shaded", stats.counters.samplesShaded}});
    progress.frameDone(f, img, secondsBetween(fs, we));
    lastDone = {dist::rank(), f, stats.seconds.render, secondsBetween(ws, we), stats.counters.rays(),
                stats.counters.samplesShaded};
    haveDone = true;
  }
  if (frameDealer && rank0) {  // the other ranks' last frames
    frameDealer->wait();
    for (const dist::FrameDone& d : frameDealer->drain()) onRemoteFrame(d);
  }
  progress.finish();
  // every rank's counts and trace to rank 0 (--stats "distributed", one trace process per rank)
  nlohmann::json distSection;
  std::vector<nlohmann::json> rankTraces;
  if (distributed) {
    nlohmann::json mine;
    if (tracing && !rank0) {
      trace.nameThreads(renderer.scheduler().threads(), "tegel render " + j.file + " rank " + std::to_string(dist::rank()));
      mine = trace.toJson()["traceEvents"];
    }
    rankTraces = dist::gatherJob(mine, &distSection, framesMode ? "frames" : "tiles");
    if (!rank0) return;
    std::sort(frameList.begin(), frameList.end(),
              [](const nlohmann::json& x, const nlohmann::json& y) { return x["frame"] < y["frame"]; });
  }

  stats.seconds.load = secondsBetween(j.loadStart, j.loadEnd);
  stats.seconds.render = renderSum;
  stats.seconds.write = writeSum;
  stats.seconds.total = secondsBetween(j.loadStart, Clock::now());
  if (!j.printScenePath.empty()) writeTextAtomic(j.printScenePath, resolvedSceneJson(j.scene, opt), staged);
  if (!j.statsPath.empty()) {
    nlohmann::json s = stats.toJson();
    if (j.animated) {
      // counters and tiles above are the last frame's; seconds sum over all frames
      s["frames"] = frameList;
      s["frame_range"] = {j.firstFrame, j.lastFrame};
      s["rays_all_frames"] = total.rays() + remoteRays;
      s["samples_shaded_all_frames"] = total.samplesShaded + remoteSamples;
    }
    if (distributed) s["distributed"] = distSection;
    writeTextAtomic(j.statsPath, s.dump(2) + "\n", staged);
  }
  if (!j.tracePath.empty()) {
    trace.nameThreads(renderer.scheduler().threads(), "tegel render " + j.file);
    trace.setMetadata("scene", j.file);
    trace.setMetadata("backend", stats.backend);
    trace.setMetadata("threads", stats.threads);
    trace.setMetadata("width", opt.width);
    trace.setMetadata("height", opt.height);
    trace.setMetadata("tile", opt.tile);
    trace.setMetadata("frames", framesRendered);
    nlohmann::json t = trace.toJson();
    if (distributed) {  // pid 1 + rank: one process per rank in Perfetto
      trace.setMetadata("ranks", dist::size());
      t = trace.toJson();
      for (size_t r = 1; r < rankTraces.size(); ++r)
        for (nlohmann::json& ev : rankTraces[r]) {
          ev["pid"] = int(r) + 1;
          t["traceEvents"].push_back(std::move(ev));
        }
    }
    writeTextAtomic(j.tracePath, t.dump() + "\n", staged);
  }
  if (!a.quiet) {
    const std::string what = j.animated ? std::to_string(frames) + " frames " + j.imagePattern
                                        : substituteFrame(j.imagePattern, j.firstFrame);
    std::cerr << "tegel render: " << what << " (" << opt.width << "x" << opt.height << ", " << stats.backend
              << ", " << stats.threads << " threads"
              << (distributed ? " x " + std::to_string(dist::size()) + " ranks, " + (framesMode ? "frames" : "tiles")
                              : std::string())
              << ") in " << stats.seconds.total << " s\n";
  }
}

int runRender(const RenderArgs& given) {
  RenderArgs a = given;
  if (dist::rank() != 0) a.quiet = true;  // rank 0 reports for the job
  dist::barrier();  // every rank's clock starts here (the trace's timelines line up)
  const auto t0 = Clock::now();
  HeatmapMode heatmapMode = HeatmapMode::Tile;
  HeatmapOptions heatmapOpt;
  // distributed: rank 0 loads and checks; the others load from its bytes, with no output checks
  Plan plan;
  dist::planEverywhere([&](bool rank0) { plan = planJobs(a, heatmapMode, heatmapOpt, rank0); });
  ProgressConfig pc;
  pc.quiet = a.quiet;
  pc.terminal = ::isatty(::fileno(stderr)) != 0;
  Progress progress(stderr, pc);
  if (!a.resume.empty()) {
    // --resume: every frame is committed on its own and recorded in its job's manifest; each
    // manifest is checked (a changed scene or option refused) before the first frame renders
    if (a.resume != "on" && a.resume != "force")
      throw InputError("--resume: unknown value '" + a.resume + "' (--resume, or --resume=force)");
    std::vector<std::filesystem::path> finals = plan.outputs;
    std::vector<ResumeManifest> manifests;
    if (dist::rank() == 0) {  // the manifests are rank 0's; the others only render
      for (const Job& j : plan.jobs) {
        manifests.emplace_back(resumeManifestPath(j.imagePattern), resumeConfig(a, j));
        finals.push_back(manifests.back().path());
      }
      removeStaleTemporaries(finals);  // what killed runs left (SIGKILL runs no handler)
      for (ResumeManifest& m : manifests) m.open(a.resume == "force");
    }
    dist::barrier();
    for (size_t i = 0; i < plan.jobs.size(); ++i)
      renderJob(a, plan.jobs[i], heatmapMode, heatmapOpt, t0, progress, nullptr,
                manifests.empty() ? nullptr : &manifests[i]);
    dist::barrier();
    return 0;
  }
  // every output goes to its temporary and is renamed into place after the last one: a write
  // failing at frame 900 leaves no 899 frames that look like a finished run (files.h)
  // Distributed: rank 0 also removes, on failure, what the other ranks wrote (frames mode),
  // and renames those files into place once every rank has handed its temporaries over.
  std::vector<int> otherPids;
  if (dist::rank() == 0)
    for (int r = 1; r < dist::size(); ++r) otherPids.push_back(dist::pidOf(r));
  StagedOutputs staged(plan.outputs, otherPids);
  for (Job& j : plan.jobs) renderJob(a, j, heatmapMode, heatmapOpt, t0, progress, &staged, nullptr);
  if (dist::rank() != 0) staged.release();
  dist::barrier();
  if (dist::rank() == 0) staged.commit();
  return 0;
}

}  // namespace

void registerRenderCommand(CLI::App& app, int& exitCode) {
  auto args = std::make_shared<RenderArgs>();
  auto* cmd = app.add_subcommand("render", "render one or more scenes (stills or animations) to images");
  cmd->add_option("scene", args->scenes, "scene file(s): tegel JSON, or .gltf .glb .obj .ply .fbx .nff (docs/scene-format.md)")->required()->check(nonEmpty());
  cmd->add_option("-o,--output", args->output,
                  "output image (" + imageFormatList() + "). Patterns: {scene} = the "
                  "scene file's stem, %04d (or %d) = the frame number. Several scenes without {scene}: "
                  "_<stem> is inserted before the extension; an animated scene without %d: _%04d is "
                  "inserted. Outputs that would collide are an error (exit 2)")
      ->required()
      ->check(nonEmpty());
  cmd->add_option("--stats", args->statsPath,
                  "write render statistics as JSON (one file per scene; {scene} as for -o; an animation's "
                  "file lists every frame)")
      ->check(nonEmpty());
  cmd->add_option("--trace", args->tracePath,
                  "write a Chrome trace-event JSON (Perfetto, chrome://tracing): phases and one event per "
                  "tile on its worker's track (one file per scene)")
      ->check(nonEmpty());
  cmd->add_option("--heatmap", args->heatmapPath,
                  "write a cost heatmap image of the frame's size with a legend (per frame, like -o)")
      ->check(nonEmpty());
  cmd->add_option("--heatmap-mode", args->heatmapMode,
                  "tile (wall ms per tile, default) | tile-cpu (the worker's CPU ms per tile: not "
                  "inflated by other processes) | cost (per-pixel work: rays per pixel in the ray "
                  "tracers; an error where the backend records none)")
      ->check(nonEmpty());
  cmd->add_option("--heatmap-scale", args->heatmapScale,
                  "linear (0..max, default) | p95 (linear to the 95th percentile, slower saturate) | log")
      ->check(nonEmpty());
  cmd->add_option("--frames", args->frames, "render only frames A-B (inclusive, 0-based; or one frame A) of each animated scene; "
                  "a still scene or a range outside the animation is an error (exit 2). Splits a "
                  "sequence across jobs, e.g. a Slurm array")
      ->check(nonEmpty());
  cmd->add_option("--aov", args->aov,
                  "AOV layers, comma-separated: depth,normal,albedo,cost,object_id,triangle_id (at the "
                  "pixel centres; docs/aov.md). An .exr output holds them as channels Z, N.X N.Y N.Z, "
                  "albedo.R/G/B, cost, object_id, triangle_id; any other format gets one file per "
                  "layer beside it (out.png -> out.depth.png, ...)")
      ->check(nonEmpty());
  cmd->add_flag("-q,--quiet", args->quiet, "no progress or summary on stderr");
  cmd->add_option("--print-scene", args->printScene,
                  "also write the resolved scene (an imported file's camera, lights and materials, the "
                  "flags' overrides) as tegel JSON, to edit and render again ({scene} as for --stats; "
                  "`tegel info FILE --print-scene OUT` writes it without rendering)")
      ->check(nonEmpty());
  cmd->add_flag("--resume{on}", args->resume,
                "resumable batch: each frame is renamed into place as it finishes and recorded in a "
                "manifest beside the outputs (.<name>.tegel-resume); the same command run again skips "
                "the frames whose files match it and renders the rest. A changed scene, mesh or "
                "render option is refused (exit 2) unless --resume=force. Without it a call's outputs "
                "appear together or not at all");
  cmd->add_option("--distributed", args->distributed,
                  "under mpirun (docs/distributed.md): tiles (each frame's tiles dealt across the ranks; "
                  "rank 0 writes), frames (whole frames dealt; each rank writes its own, so the output "
                  "folder must be shared) or auto (frames when there are at least as many frames as "
                  "ranks, default). Ignored in one process")
      ->check(nonEmpty());
  args->flags.add(*cmd);
  cmd->callback([args, &exitCode] { exitCode = dist::runRanked("render", [&] { return runRender(*args); }); });
}

}  // namespace tegel

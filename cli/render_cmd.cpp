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
#include "options.h"
#include "resources.h"

#include "core/files.h"
#include "core/heatmap.h"
#include "core/image_io.h"
#include "core/progress.h"
#include "core/trace.h"

#include <chrono>
#include <cstdio>
#include <iostream>
#include <map>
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

Plan planJobs(const RenderArgs& a, HeatmapMode& heatmapMode, HeatmapOptions& heatmapOpt) {
  if (a.scenes.empty()) throw InputError("render: no scene file given");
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
      if (f == j.firstFrame) checkOutputPath(img);
      claim(img, "-o", who);
      if (!j.heatmapPattern.empty()) {
        const std::string heat = substituteFrame(j.heatmapPattern, f);
        if (f == j.firstFrame) checkOutputPath(heat);
        claim(heat, "--heatmap", who);
      }
    }
    if (!j.statsPath.empty()) {
      checkFolder(j.statsPath, "--stats");
      claim(j.statsPath, "--stats", file);
    }
    if (!j.tracePath.empty()) {
      checkFolder(j.tracePath, "--trace");
      claim(j.tracePath, "--trace", file);
    }
    if (!a.printScene.empty()) {
      j.printScenePath = outputPattern(a.printScene, j.stem, several, false, false, "--print-scene");
      checkFolder(j.printScenePath, "--print-scene");
      claim(j.printScenePath, "--print-scene", file);
    }
    for (const std::string& w : j.scene.warnings) std::cerr << "tegel render: warning: " << w << "\n";
    jobs.push_back(std::move(j));
  }
  // after every scene is loaded: a later scene's meshes are inputs for an earlier one's --stats
  for (const Claim& c : claims) {
    checkNotInput(c.path, c.flag, jobs);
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
    if (!j.heatmapPattern.empty()) files.push_back(substituteFrame(j.heatmapPattern, f));
    return files;
  };
  std::vector<int> todo;
  for (int f = j.firstFrame; f <= j.lastFrame; ++f)
    if (!manifest || !manifest->done(f, frameFiles(f))) todo.push_back(f);
  const int frames = int(todo.size());
  if (manifest && frames == 0) {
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
  for (const auto& d : renderer.baseStats().effects.dropped)
    std::cerr << "tegel render: warning: " << effectName(d.first) << " not simulated: " << d.second << "\n";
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
  for (const int f : todo) {
    const Camera cam = j.animated ? j.scene.cameraAtFrame(f) : j.scene.camera;
    const auto fs = Clock::now();
    renderer.renderFrame(cam, fb, stats, [&progress] { progress.tileDone(); });
    const auto fe = Clock::now();

    // heatmap first: a cost map the backend cannot give is an input error, before writing
    std::optional<HeatmapImage> heat;
    if (!j.heatmapPattern.empty()) {
      if (heatmapMode == HeatmapMode::Tile) {
        heat = makeTileHeatmap(fb.width, fb.height, stats.tiles, &fb, heatmapOpt);
      } else if (heatmapMode == HeatmapMode::TileCpu) {
        std::vector<TileRecord> cpu = stats.tiles;
        for (TileRecord& r : cpu)
          if (size_t(r.index) < prof->tileCpuSeconds().size()) r.seconds = prof->tileCpuSeconds()[r.index];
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
      trace.complete("render", "phase", trace.micros(fs), secondsBetween(fs, fe) * 1e6,
                     {{"frame", f}, {"tiles", stats.tiles.size()}, {"counters", counters}});
      trace.complete("setup", "phase", trace.micros(prof->setupStart()),
                     secondsBetween(prof->setupStart(), prof->setupEnd()) * 1e6,
                     {{"frame", f}, {"what", "beginFrame: vertex stage, binning (camera-dependent work)"}});
      trace.tiles(stats.tiles, trace.micros(prof->schedulerStart(stats.tiles)), f, prof->tileCounters(),
                  prof->tileCpuSeconds(), stats.counterGroup);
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
  }
  progress.finish();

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
      s["rays_all_frames"] = total.rays();
      s["samples_shaded_all_frames"] = total.samplesShaded;
    }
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
    writeTextAtomic(j.tracePath, trace.toJson().dump() + "\n", staged);
  }
  if (!a.quiet) {
    const std::string what = j.animated ? std::to_string(frames) + " frames " + j.imagePattern
                                        : substituteFrame(j.imagePattern, j.firstFrame);
    std::cerr << "tegel render: " << what << " (" << opt.width << "x" << opt.height << ", " << stats.backend
              << ", " << stats.threads << " threads) in " << stats.seconds.total << " s\n";
  }
}

int runRender(const RenderArgs& a) {
  const auto t0 = Clock::now();
  HeatmapMode heatmapMode = HeatmapMode::Tile;
  HeatmapOptions heatmapOpt;
  Plan plan = planJobs(a, heatmapMode, heatmapOpt);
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
    for (const Job& j : plan.jobs) {
      manifests.emplace_back(resumeManifestPath(j.imagePattern), resumeConfig(a, j));
      finals.push_back(manifests.back().path());
    }
    removeStaleTemporaries(finals);  // what killed runs left (SIGKILL runs no handler)
    for (ResumeManifest& m : manifests) m.open(a.resume == "force");
    for (size_t i = 0; i < plan.jobs.size(); ++i)
      renderJob(a, plan.jobs[i], heatmapMode, heatmapOpt, t0, progress, nullptr, &manifests[i]);
    return 0;
  }
  // every output goes to its temporary and is renamed into place after the last one: a write
  // failing at frame 900 leaves no 899 frames that look like a finished run (files.h)
  StagedOutputs staged(plan.outputs);
  for (Job& j : plan.jobs) renderJob(a, j, heatmapMode, heatmapOpt, t0, progress, &staged, nullptr);
  staged.commit();
  return 0;
}

}  // namespace

void registerRenderCommand(CLI::App& app, int& exitCode) {
  auto args = std::make_shared<RenderArgs>();
  auto* cmd = app.add_subcommand("render", "render one or more scenes (stills or animations) to images");
  cmd->add_option("scene", args->scenes, "scene file(s): tegel JSON, or .gltf .glb .obj .ply .fbx .nff (docs/scene-format.md)")->required()->check(nonEmpty());
  cmd->add_option("-o,--output", args->output,
                  "output image (.png .jpg .ppm sRGB 8-bit; .exr .tif linear). Patterns: {scene} = the "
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
  args->flags.add(*cmd);
  cmd->callback([args, &exitCode] { exitCode = runGuarded("render", [&] { return runRender(*args); }); });
}

}  // namespace tegel

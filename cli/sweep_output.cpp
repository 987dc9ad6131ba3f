// The sweep's output files: results.csv, results.json and results.md (cli/sweep.h).
#include "sweep_internal.h"

#include "core/files.h"

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <sstream>

namespace tegel::sweep_detail {
namespace fs = std::filesystem;

std::string joinNames(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
  return s;
}

std::string fmt(const char* f, double v) {
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

namespace {

// A knob's value in a point's options, as the outputs show it (its default where the
// point's backend leaves it unset or has no such knob).
std::string knobText(const RenderOptions& o, const BackendKnob& k) {
  const auto it = o.knobs.find(k.name);
  return it == o.knobs.end() ? k.defaultText : std::to_string(it->second);
}

std::string shadingText(const RenderOptions& o) {
  return o.shadingForced ? std::string(toString(o.shading)) : std::string("scene:") + toString(o.shading);
}

std::string describeOptions(const RenderOptions& o) {
  std::ostringstream s;
  s << "backend " << o.backend << ", shading " << shadingText(o) << ", specular " << toString(o.specular)
    << ", spp " << o.spp << ", max_depth " << o.maxDepth << ", min_weight " << fmt("%g", o.minWeight);
  for (const BackendKnob* k : knobAxes()) s << ", " << k->name << " " << knobText(o, *k);
  s << ", math " << toString(o.math) << ", tile " << o.tile;
  return s.str();
}

nlohmann::json finiteOrNull(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

}  // namespace

void writeOutputs(const SweepConfig& cfg, const SweepResult& res, const std::string& cpu, int reps) {
  // CSV: measured points only, so that every row has a time and every metric
  std::ostringstream csv;
  csv << "series,label,backend,shading,specular,spp,max_depth,min_weight,";
  for (const BackendKnob* k : knobAxes()) csv << k->name << ',';
  csv << "math,tile,threads,width,height,reps,prepare_s,render_s,render_min_s,total_s,flip_mean,psnr_db,mre,"
         "max_error,diff2,pareto,map\n";
  for (const SweepPoint& p : res.points) {
    if (p.skipped) continue;
    const RenderOptions& o = p.opt;
    csv << p.series << ',' << p.label << ',' << o.backend << ',' << shadingText(o) << ','
        << toString(o.specular) << ',' << o.spp << ',' << o.maxDepth << ',' << fmt("%g", o.minWeight) << ',';
    for (const BackendKnob* k : knobAxes()) csv << knobText(o, *k) << ',';
    csv << toString(o.math) << ',' << o.tile << ','
        << res.threads << ',' << o.width << ',' << o.height << ',' << p.reps << ','
        << fmt("%.6g", p.prepareSeconds) << ',' << fmt("%.6g", p.renderSeconds) << ','
        << fmt("%.6g", p.renderMinSeconds) << ','
        << fmt("%.6g", p.totalSeconds) << ',' << fmt("%.6f", p.metrics.flipMean) << ','
        << fmt("%.4f", p.metrics.simple.psnr) << ',' << fmt("%.6f", p.metrics.simple.mre) << ','
        << fmt("%.6f", p.metrics.simple.maxError) << ',' << fmt("%.6f", p.metrics.simple.diff2) << ','
        << (p.pareto ? 1 : 0) << ',' << p.mapFile << '\n';
  }
  writeTextAtomic(cfg.out / "results.csv", csv.str());

  nlohmann::json j;
  j["scene"] = res.scene;
  j["width"] = res.width;
  j["height"] = res.height;
  j["threads"] = res.threads;
  j["reps"] = reps;
  j["cpu"] = cpu;
  j["hardware_threads"] = hardwareThreads();
  j["ppd"] = cfg.ppd;
  j["load_average"] = {{"start", res.loadStart}, {"end", res.loadEnd}};
  j["mode"] = cfg.grid ? "grid" : "one-axis";
  j["truth"] = {{"file", res.truthFile}, {"settings", res.truthSettings},
                {"render_s", res.truthSeconds < 0 ? nlohmann::json(nullptr) : nlohmann::json(res.truthSeconds)}};
  j["base"] = describeOptions(res.baseOptions);
  j["points"] = nlohmann::json::array();
  for (const SweepPoint& p : res.points) {
    nlohmann::json q;
    q["series"] = p.series;
    q["label"] = p.label;
    q["settings"] = nlohmann::json::object();
    for (const auto& [k, v] : p.settings) q["settings"][k] = v;
    q["options"] = describeOptions(p.opt);
    if (!p.note.empty()) q["note"] = p.note;
    q["base"] = p.base;
    if (p.skipped) {
      q["skipped"] = p.skipReason;
    } else {
      q["reps"] = p.reps;
      q["prepare_s"] = p.prepareSeconds;
      q["render_s"] = p.renderSeconds;
      q["render_min_s"] = p.renderMinSeconds;
      q["total_s"] = p.totalSeconds;
      q["flip_mean"] = p.metrics.flipMean;
      q["psnr_db"] = finiteOrNull(p.metrics.simple.psnr);
      q["mre"] = p.metrics.simple.mre;
      q["max_error"] = p.metrics.simple.maxError;
      q["diff2"] = p.metrics.simple.diff2;
      q["pareto"] = p.pareto;
      if (!p.mapFile.empty()) q["map"] = p.mapFile;
      if (!p.dropped.empty()) q["dropped_effects"] = p.dropped;
    }
    j["points"].push_back(q);
  }
  writeTextAtomic(cfg.out / "results.json", j.dump(2) + "\n");

  std::ostringstream md;
  md << "# tegel sweep: " << fs::path(res.scene).filename().string() << " at " << res.width << "x"
     << res.height << "\n\n";
  md << "- Ground truth: " << res.truthSettings << " (`" << res.truthFile << "`"
     << (res.truthSeconds >= 0 ? ", rendered in " + fmt("%.2f", res.truthSeconds) + " s" : ", from the cache")
     << ").\n";
  md << "- Base settings (the scene's, with the sweep's flags): " << describeOptions(res.baseOptions) << ".\n";
  md << "- Times: median of " << reps << " runs, " << res.threads << " threads on " << cpu << " ("
     << hardwareThreads() << " hardware threads; 1-minute load average " << fmt("%.1f", res.loadStart) << " at the start, "
     << fmt("%.1f", res.loadEnd) << " at the end); render = one frame after a warm-up frame (min = fastest run), "
        "the time of plot.png and of the Pareto front; prepare = backend set-up (BVH build etc.), timed "
        "separately.\n";
  md << "- Error against the ground truth: mean LDR-FLIP at " << fmt("%.4f", cfg.ppd)
     << " ppd, PSNR on sRGB 8-bit values, MRE = mean |t-r|/(r+0.01), max = largest channel "
        "difference (linear, clamped), diff>2 = pixels with an 8-bit channel off by more than 2.\n";
  md << "- **P** marks the Pareto front (no other point is both faster and more accurate).\n\n";
  md << "| axis | setting | render ms | min ms | prepare ms | mean FLIP | PSNR dB | MRE | max err | diff>2 % | P |\n";
  md << "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|:-:|\n";
  for (const SweepPoint& p : res.points) {
    std::string setting = p.label;
    if (!p.note.empty()) setting += " (" + p.note + ")";
    if (p.base && p.series != "base") setting += " (= base settings)";
    if (p.skipped) {
      md << "| " << p.series << " | " << setting << " | skipped: " << p.skipReason << " | | | | | | | | |\n";
      continue;
    }
    md << "| " << p.series << " | " << setting << " | " << fmt("%.2f", 1e3 * p.renderSeconds) << " | "
       << fmt("%.2f", 1e3 * p.renderMinSeconds) << " | "
       << fmt("%.2f", 1e3 * p.prepareSeconds) << " | " << fmt("%.4f", p.metrics.flipMean) << " | "
       << fmt("%.2f", p.metrics.simple.psnr) << " | " << fmt("%.4f", p.metrics.simple.mre) << " | "
       << fmt("%.3f", p.metrics.simple.maxError) << " | " << fmt("%.2f", 100.0 * p.metrics.simple.diff2)
       << " | " << (p.pareto ? "**P**" : "") << " |\n";
  }
  bool anyDropped = false;
  for (const SweepPoint& p : res.points)
    if (!p.skipped && !p.dropped.empty()) {
      if (!anyDropped) md << "\nEffects not simulated by a point's backend (they count as error):\n\n";
      anyDropped = true;
      md << "- " << p.label << ": " << joinNames(p.dropped) << "\n";
    }
  writeTextAtomic(cfg.out / "results.md", md.str());
}

}  // namespace tegel::sweep_detail

// Profiling outputs of a render: a Chrome trace-event recorder (`tegel render --trace`) and
// a backend decorator that measures what the Renderer does not (per-frame setup such as
// binning, per-tile counters, absolute tile times).
//
// Trace format: the JSON object form of the Chrome trace-event format
// (https://docs.google.com/document/d/1CvAClvFfyA5R-PhYUmn5OOQtYMH4h6I0nSsKchNAySU),
// which Perfetto (ui.perfetto.dev) and chrome://tracing open directly:
//   {"traceEvents": [...], "displayTimeUnit": "ms", "otherData": {...}}
// Conventions: timestamps `ts` and durations `dur` are microseconds since the recorder was
// created (steady clock); pid 1 is the process. tid 0 is the main thread (phase events:
// load, prepare, setup, render, write); tile events ("ph": "X", cat "tile") use
// tid = 1 + the scheduler's worker slot, so each worker gets its own track. Thread names
// are given with "M" (metadata) events; counters (rays, samples) go into each event's args.
#pragma once

#include "backend.h"

#include <nlohmann/json.hpp>

#include <chrono>
#include <memory>
#include <string>
#include <vector>

namespace tegel {

// Counters as a flat JSON object (only the non-zero ones, to keep traces small); the
// backend's own slots under the names its counter group gives them.
nlohmann::json countersToJson(const Counters& c, const CounterGroup* group = nullptr);

class TraceRecorder {
 public:
  using Clock = std::chrono::steady_clock;
  TraceRecorder();
  explicit TraceRecorder(Clock::time_point origin);

  Clock::time_point origin() const { return origin_; }
  // Microseconds from the origin to `t`.
  double micros(Clock::time_point t) const;
  double nowMicros() const { return micros(Clock::now()); }

  // A complete event ("ph": "X") on the main thread (tid 0) or on a worker track.
  void complete(const std::string& name, const std::string& category, double startUs, double durUs,
                nlohmann::json args = nlohmann::json::object(), int tid = 0);
  // A counter event ("ph": "C"): a track of named values over time.
  void counter(const std::string& name, double tsUs, nlohmann::json values);
  // One "X" event per tile on tid 1 + worker slot. `schedulerStartUs` is the time the
  // scheduler started the frame (TileRecord::start is relative to it); `tileCounters` and
  // `tileCpuSeconds` (grid index order, may be empty) become each tile's args.
  void tiles(const std::vector<TileRecord>& tiles, double schedulerStartUs, int frame,
             const std::vector<Counters>& tileCounters, const std::vector<double>& tileCpuSeconds = {},
             const CounterGroup* group = nullptr);
  // Names the tracks (main + one per worker slot) and the process; call once before dump.
  void nameThreads(int workers, const std::string& process);
  void setMetadata(const std::string& key, nlohmann::json value) { other_[key] = std::move(value); }

  size_t eventCount() const { return events_.size(); }
  nlohmann::json toJson() const;

 private:
  Clock::time_point origin_;
  std::vector<nlohmann::json> events_;
  nlohmann::json other_ = nlohmann::json::object();
};

// Forwards every call to the wrapped backend and records, per frame: when beginFrame
// (vertex stage, binning) ran, each tile's counters, absolute start time and the CPU time
// its thread spent in it (CLOCK_THREAD_CPUTIME_ID: unlike wall time, not inflated when
// another process preempts the worker). Tiles write only their own slot, so no locking is
// needed (slots are sized in beginFrame).
class ProfilingBackend : public Backend {
 public:
  using Clock = std::chrono::steady_clock;
  explicit ProfilingBackend(std::unique_ptr<Backend> inner);

  const char* name() const override { return inner_->name(); }
  void prepare(const Scene& scene, const RenderOptions& opt, EffectSet& effects,
               RenderStats& stats) override;
  void beginFrame(const CameraFrame& cam, Scheduler& sched, RenderStats& stats) override;
  void renderTile(const Tile& tile, Framebuffer& fb, Counters& counters) override;
  void endFrame(RenderStats& stats) override;
  uint32_t unclearedChannels() const override { return inner_->unclearedChannels(); }
  bool supportsAov() const override { return inner_->supportsAov(); }
  void renderAov(const Tile& tile, Framebuffer& fb, Counters& counters) override {
    inner_->renderAov(tile, fb, counters);
  }

  Backend& inner() { return *inner_; }
  // Last prepare() and last frame.
  Clock::time_point prepareStart() const { return prepareStart_; }
  Clock::time_point prepareEnd() const { return prepareEnd_; }
  Clock::time_point setupStart() const { return setupStart_; }
  Clock::time_point setupEnd() const { return setupEnd_; }
  Clock::time_point endFrameStart() const { return endStart_; }
  Clock::time_point endFrameEnd() const { return endEnd_; }
  const std::vector<Counters>& tileCounters() const { return tileCounters_; }
  const std::vector<double>& tileCpuSeconds() const { return tileCpu_; }  // grid index order
  // Estimated scheduler start of the last frame: the earliest absolute tile start minus the
  // scheduler's own relative start for that tile (both clocks are the steady clock).
  Clock::time_point schedulerStart(const std::vector<TileRecord>& records) const;

 private:
  std::unique_ptr<Backend> inner_;
  int tileSize_ = 32;
  Clock::time_point prepareStart_, prepareEnd_, setupStart_, setupEnd_, endStart_, endEnd_;
  std::vector<Counters> tileCounters_;
  std::vector<Clock::time_point> tileStart_;
  std::vector<double> tileCpu_;
};

}  // namespace tegel

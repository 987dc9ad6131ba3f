#include "trace.h"

#include <algorithm>
#include <ctime>

namespace tegel {

using nlohmann::json;

json countersToJson(const Counters& c, const CounterGroup* group) {
  json j = json::object();
  auto put = [&](const char* k, uint64_t v) {
    if (v) j[k] = v;
  };
  put("rays_primary", c.raysPrimary);
  put("rays_shadow", c.raysShadow);
  put("rays_reflect", c.raysReflect);
  put("rays_refract", c.raysRefract);
  put("nodes_visited", c.nodesVisited);
  put("triangle_tests", c.triangleTests);
  put("sphere_tests", c.sphereTests);
  put("samples_shaded", c.samplesShaded);
  if (group)
    for (size_t i = 0; i < group->slots.size(); ++i) put(group->slots[i].c_str(), c.backend.at(i));
  return j;
}

TraceRecorder::TraceRecorder() : origin_(Clock::now()) {}
TraceRecorder::TraceRecorder(Clock::time_point origin) : origin_(origin) {}

double TraceRecorder::micros(Clock::time_point t) const {
  return std::chrono::duration<double, std::micro>(t - origin_).count();
}

void TraceRecorder::complete(const std::string& name, const std::string& category, double startUs,
                             double durUs, json args, int tid) {
  events_.push_back({{"name", name},
                     {"cat", category},
                     {"ph", "X"},
                     {"ts", startUs},
                     {"dur", std::max(0.0, durUs)},
                     {"pid", 1},
                     {"tid", tid},
                     {"args", std::move(args)}});
}

void TraceRecorder::counter(const std::string& name, double tsUs, json values) {
  events_.push_back(
      {{"name", name}, {"ph", "C"}, {"ts", tsUs}, {"pid", 1}, {"tid", 0}, {"args", std::move(values)}});
}

void TraceRecorder::tiles(const std::vector<TileRecord>& tiles, double schedulerStartUs, int frame,
                          const std::vector<Counters>& tileCounters, const std::vector<double>& tileCpuSeconds,
                          const CounterGroup* group) {
  for (const TileRecord& r : tiles) {
    json args = {{"frame", frame},
                 {"tile", r.index},
                 {"x0", r.x0},
                 {"y0", r.y0},
                 {"x1", r.x1},
                 {"y1", r.y1},
                 {"worker", r.thread},
                 {"ms", r.seconds * 1e3}};
    if (size_t(r.index) < tileCpuSeconds.size()) args["cpu_ms"] = tileCpuSeconds[r.index] * 1e3;
    if (size_t(r.index) < tileCounters.size()) args["counters"] = countersToJson(tileCounters[r.index], group);
    complete("tile " + std::to_string(r.index), "tile", schedulerStartUs + r.start * 1e6, r.seconds * 1e6,
             std::move(args), 1 + r.thread);
  }
}

void TraceRecorder::nameThreads(int workers, const std::string& process) {
  auto meta = [&](const char* what, int tid, json args) {
    events_.push_back({{"name", what}, {"ph", "M"}, {"pid", 1}, {"tid", tid}, {"args", std::move(args)}});
  };
  meta("process_name", 0, {{"name", process}});
  meta("thread_name", 0, {{"name", "main (phases)"}});
  meta("thread_sort_index", 0, {{"sort_index", 0}});
  for (int w = 0; w < workers; ++w) {
    meta("thread_name", 1 + w, {{"name", "worker " + std::to_string(w)}});
    meta("thread_sort_index", 1 + w, {{"sort_index", 1 + w}});
  }
}

json TraceRecorder::toJson() const {
  json j;
  j["traceEvents"] = events_;
  j["displayTimeUnit"] = "ms";
  j["otherData"] = other_;
  return j;
}

ProfilingBackend::ProfilingBackend(std::unique_ptr<Backend> inner) : inner_(std::move(inner)) {}

void ProfilingBackend::prepare(const Scene& scene, const RenderOptions& opt, EffectSet& effects,
                               RenderStats& stats) {
  tileSize_ = std::max(1, opt.tile);
  prepareStart_ = Clock::now();
  inner_->prepare(scene, opt, effects, stats);
  prepareEnd_ = Clock::now();
}

void ProfilingBackend::beginFrame(const CameraFrame& cam, Scheduler& sched, RenderStats& stats) {
  const size_t cols = size_t((cam.width + tileSize_ - 1) / tileSize_);
  const size_t rows = size_t((cam.height + tileSize_ - 1) / tileSize_);
  tileCounters_.assign(cols * rows, Counters{});
  tileStart_.assign(cols * rows, Clock::time_point::max());
  tileCpu_.assign(cols * rows, 0.0);
  setupStart_ = Clock::now();
  inner_->beginFrame(cam, sched, stats);
  setupEnd_ = Clock::now();
}

namespace {
double threadCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}
}  // namespace

void ProfilingBackend::renderTile(const Tile& tile, Framebuffer& fb, Counters& counters) {
  const auto t = Clock::now();
  const double c0 = threadCpuSeconds();
  inner_->renderTile(tile, fb, counters);
  const double c1 = threadCpuSeconds();
  if (size_t(tile.index) < tileCounters_.size()) {
    tileStart_[tile.index] = t;
    tileCounters_[tile.index] = counters;
    tileCpu_[tile.index] = c1 - c0;
  }
}

void ProfilingBackend::endFrame(RenderStats& stats) {
  endStart_ = Clock::now();
  inner_->endFrame(stats);
  endEnd_ = Clock::now();
}

ProfilingBackend::Clock::time_point ProfilingBackend::schedulerStart(
    const std::vector<TileRecord>& records) const {
  Clock::time_point best = setupEnd_;
  bool found = false;
  for (const TileRecord& r : records) {
    if (size_t(r.index) >= tileStart_.size() || tileStart_[r.index] == Clock::time_point::max()) continue;
    const auto rel = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(r.start));
    const Clock::time_point s = tileStart_[r.index] - rel;
    if (!found || s < best) best = s;
    found = true;
  }
  // never before the end of beginFrame (clock-read jitter)
  return std::max(best, setupEnd_);
}

}  // namespace tegel

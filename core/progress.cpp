#include "progress.h"

#include <algorithm>
#include <cmath>

namespace tegel {

std::string formatDuration(double s) {
  char buf[48];
  if (!std::isfinite(s) || s < 0) return "?";
  if (s < 60) std::snprintf(buf, sizeof buf, "%.1f s", s);
  else if (s < 3600) std::snprintf(buf, sizeof buf, "%d min %02d s", int(s) / 60, int(s) % 60);
  else std::snprintf(buf, sizeof buf, "%d h %02d min", int(s) / 3600, (int(s) / 60) % 60);
  return buf;
}

std::string formatProgress(int64_t done, int64_t total, double elapsed, int framesDone, int framesTotal,
                           int barWidth) {
  const double frac = total > 0 ? std::clamp(double(done) / double(total), 0.0, 1.0) : 0.0;
  const int filled = int(std::floor(frac * barWidth));
  std::string line = "[";
  line.append(size_t(filled), '#');
  line.append(size_t(std::max(0, barWidth - filled)), '.');
  line += "] ";
  char buf[160];
  std::snprintf(buf, sizeof buf, "%3d%%  %lld/%lld tiles", int(std::floor(frac * 100)), (long long)done,
                (long long)total);
  line += buf;
  if (framesTotal > 1) {
    std::snprintf(buf, sizeof buf, "  frame %d/%d", std::min(framesDone + 1, framesTotal), framesTotal);
    line += buf;
  }
  if (elapsed > 0 && done > 0) {
    const double rate = double(done) / elapsed;
    if (framesTotal > 1 && framesDone > 0)
      std::snprintf(buf, sizeof buf, "  %.2f frames/s", framesDone / elapsed);
    else
      std::snprintf(buf, sizeof buf, "  %.0f tiles/s", rate);
    line += buf;
    line += "  ETA " + formatDuration(double(total - done) / rate);
  }
  return line;
}

Progress::Progress(std::FILE* out, const ProgressConfig& cfg) : out_(out), cfg_(cfg), start_(Clock::now()) {}

Progress::~Progress() { finish(); }

void Progress::start(int framesTotal, int64_t tilesPerFrame, const std::string& label) {
  finish();
  label_ = label;
  framesTotal_ = std::max(1, framesTotal);
  total_ = int64_t(framesTotal_) * std::max<int64_t>(0, tilesPerFrame);
  done_ = 0;
  framesDone_ = 0;
  lastDrawNs_ = 0;
  start_ = Clock::now();
}

void Progress::tileDone() {
  done_.fetch_add(1, std::memory_order_relaxed);
  if (cfg_.quiet || !cfg_.terminal || !out_) return;
  const auto now = Clock::now();
  const int64_t ns = std::chrono::duration_cast<std::chrono::nanoseconds>(now - start_).count();
  if (ns < int64_t(cfg_.delaySeconds * 1e9)) return;
  if (ns - lastDrawNs_.load(std::memory_order_relaxed) < int64_t(cfg_.intervalSeconds * 1e9)) return;
  bool expected = false;
  if (!drawing_.compare_exchange_strong(expected, true)) return;  // another worker draws
  lastDrawNs_ = ns;
  draw(now);
  drawing_ = false;
}

void Progress::draw(Clock::time_point now) {
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  const std::string line =
      formatProgress(done_.load(), total_, elapsed, framesDone_.load(), framesTotal_, cfg_.barWidth);
  std::fprintf(out_, "\r%s%s\x1b[K", label_.empty() ? "" : (label_ + " ").c_str(), line.c_str());
  std::fflush(out_);
  drawn_ = true;
}

void Progress::frameDone(int frameNumber, const std::string& output, double seconds) {
  const int n = ++framesDone_;
  if (cfg_.quiet || !out_) return;
  if (cfg_.terminal) {
    const auto now = Clock::now();
    if (std::chrono::duration<double>(now - start_).count() >= cfg_.delaySeconds) draw(now);
    return;
  }
  if (framesTotal_ > 1) {
    const double elapsed = std::chrono::duration<double>(Clock::now() - start_).count();
    const double left = n > 0 ? elapsed / n * (framesTotal_ - n) : 0;
    std::fprintf(out_, "%sframe %d (%d/%d) %s in %.3f s, ETA %s\n", label_.empty() ? "" : (label_ + " ").c_str(),
                 frameNumber, n, framesTotal_, output.c_str(), seconds, formatDuration(left).c_str());
    std::fflush(out_);
  }
}

void Progress::finish() {
  if (drawn_.exchange(false) && out_) {
    std::fprintf(out_, "\r\x1b[K");
    std::fflush(out_);
  }
}

}  // namespace tegel

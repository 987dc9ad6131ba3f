// Progress reporting for long renders, on stderr (or any FILE*).
// On a terminal: a bar redrawn in place ("\r" + erase to end of line) at most every 100 ms,
// shown only once the job has run for more than a second, with tiles (and frames) done of
// the total, the rate and the estimated time left. Not on a terminal (logs, CI, a Slurm
// job): no bar, one line per finished frame of an animation. Quiet: nothing.
// tileDone() is called concurrently from the scheduler's workers: it only increments an
// atomic counter, and the worker that wins a try-lock (an atomic flag) redraws the bar.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <string>

namespace tegel {

struct ProgressConfig {
  bool quiet = false;          // --quiet: nothing at all
  bool terminal = false;       // the stream is a terminal (isatty)
  double delaySeconds = 1.0;   // the bar appears only after this long
  double intervalSeconds = 0.1;  // between redraws
  int barWidth = 24;
};

// The bar line, e.g. "[#########...............]  412/1200 tiles  frame 2/5  830 tiles/s  ETA 0.9 s"
// (framesTotal <= 1 leaves the frame part out). Pure, for tests.
std::string formatProgress(int64_t done, int64_t total, double elapsedSeconds, int framesDone,
                           int framesTotal, int barWidth);
// "1.2 s", "3 min 05 s", "1 h 02 min" for ETAs.
std::string formatDuration(double seconds);

class Progress {
 public:
  using Clock = std::chrono::steady_clock;
  Progress(std::FILE* out, const ProgressConfig& cfg);
  ~Progress();
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  // A job of `framesTotal` frames of `tilesPerFrame` tiles each; resets the counters.
  void start(int framesTotal, int64_t tilesPerFrame, const std::string& label);
  // One tile finished (thread-safe).
  void tileDone();
  // A frame finished (main thread): the bar moves on, or one log line when not a terminal.
  void frameDone(int frameNumber, const std::string& output, double seconds);
  // Erases the bar (if one was drawn) so that the next message starts on a clean line.
  void finish();

  bool barShown() const { return drawn_.load(); }
  int64_t tilesDone() const { return done_.load(); }

 private:
  void draw(Clock::time_point now);

  std::FILE* out_;
  ProgressConfig cfg_;
  std::string label_;
  int framesTotal_ = 1;
  std::atomic<int> framesDone_{0};
  int64_t total_ = 0;
  std::atomic<int64_t> done_{0};
  std::atomic<int64_t> lastDrawNs_{0};
  std::atomic<bool> drawing_{false};
  std::atomic<bool> drawn_{false};
  Clock::time_point start_;
};

}  // namespace tegel

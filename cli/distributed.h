// Distributed rendering over MPI (docs/distributed.md): `mpirun -n N tegel render ...`.
//
// One program on every rank. Rank 0 reads and validates the scenes and the files they read
// (core/file_source.h records them) and broadcasts their bytes; the other ranks load the same
// scenes from memory, so no shared file system is needed for inputs. Every rank prepares the
// backend itself. Then either
//  - tiles mode: rank 0 deals batches of tiles of each frame on demand (a communication
//    thread answers the other ranks while rank 0 renders batches too); finished tiles come
//    back as pixel blocks (colour, depth, cost where non-zero) and rank 0 writes the image;
//  - frames mode: rank 0 deals whole frames on demand; every rank writes its frames to its
//    temporaries (files.h StagedOutputs, which then needs an output folder every rank sees)
//    and rank 0 renames them all into place at the end.
// Failures: a rank that throws sends its message to rank 0, which prints it naming the rank,
// removes the temporaries and ends the job with MPI_Abort; a rank that crashes or is killed
// makes mpirun end the job (every rank's SIGTERM handler removes its temporaries, rank 0's
// those of the other ranks too). Every wait for a message polls with a deadline
// (TEGEL_MPI_TIMEOUT seconds, default 600), so a stuck rank cannot hang the job.
//
// Without MPI (built with TEGEL_MPI=OFF) or without a launcher, size() is 1 and nothing here
// changes what a command does.
#pragma once

#include "core/render.h"

#include <nlohmann/json.hpp>

#include <atomic>
#include <functional>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

namespace tegel {
class Progress;
}

namespace tegel::dist {

// MPI_Init_thread when the process was started by an MPI launcher (mpirun, srun), else nothing.
void init(int& argc, char**& argv);
// Ends MPI: MPI_Finalize after a run every rank agreed on (success, or bad input found by
// rank 0), MPI_Abort(exitCode) after any other failure, so no rank is left waiting.
// Returns the exit code to return from main.
int finish(int exitCode);
int rank();
int size();
inline bool active() { return size() > 1; }
// Marks a non-zero exit code as agreed by every rank (finish() then finalizes normally).
void agreedExit();
double timeoutSeconds();
// Hosts and pids of every rank (rank 0 knows them after init; the others their own).
int pidOf(int r);

// Thrown on the other ranks when rank 0 found bad input (it prints the message): the
// command ends with `code` and says nothing.
struct SilentExit {
  int code;
};
// Worker threads for each rank when --threads is not given: the node's cores shared by the
// ranks on it (OMPI_COMM_WORLD_LOCAL_SIZE, SLURM_NTASKS_PER_NODE), at least 1.
int threadsPerRank();

// A failure of another rank, reported on rank 0.
struct RankFailure : std::runtime_error {
  RankFailure(const std::string& what, int code) : std::runtime_error(what), code(code) {}
  int code;
};
// Rank 0: throws the RankFailure a worker reported, if one did (cheap: an atomic read when none).
void checkFailure();

// Runs a command's body. Rank 0 (and a single process): as runGuarded. Another rank: an
// exception is sent to rank 0 (which prints it once and ends the job); nothing is printed here.
int runRanked(const char* command, const std::function<int()>& body);

// Loads the inputs of a command on every rank: rank 0 runs plan(true) while every file it
// reads is recorded (core/file_source.h), then sends the outcome and the files' bytes; the
// other ranks run plan(false) on those bytes (bad input: rank 0 throws it, the others throw
// SilentExit). One process: plan(true).
void planEverywhere(const std::function<void(bool rank0)>& plan);

// Deals the items 0..n-1 on demand across the ranks (rank 0 takes items too) and returns,
// on rank 0, every item's result in item order (empty elsewhere). work(i) runs on the rank
// that takes item i.
std::vector<std::string> dealItems(int n, const std::function<std::string(int)>& work);

// Rank 0's result of a step every rank waits for (loading the scenes): `code` from rank 0
// (0 = go on) on every rank.
int shareOutcome(int code);
// Rank 0's bytes on every rank.
void broadcast(std::string& bytes);
void broadcast(std::vector<int>& values);
// A barrier with the timeout.
void barrier();

// Test-only fault injection: with TEGEL_TEST_FAIL_RANK=r (and r > 0), rank r fails at its
// first fail point (or its TEGEL_TEST_FAIL_AFTER-th: tiles mode has one at the start of each
// frame and one at each batch it is given; frames mode one at each request for a frame), as
// TEGEL_TEST_FAIL_MODE says: throw (an exception, the
// default), abort (SIGABRT), kill (SIGKILL to itself), hang (sleeps: the timeouts end it).
void failPoint();

// What one rank did (the --stats "distributed" section).
struct RankStats {
  int64_t tiles = 0, frames = 0, batches = 0;
  double busySeconds = 0, idleSeconds = 0;
  uint64_t bytesSent = 0, bytesReceived = 0;
};
RankStats& localStats();
// Rank 0: the section {"mode", "ranks", "per_rank": [...], "load_imbalance"} from every
// rank's stats and `extra` (each rank's own JSON: its trace events...); others send theirs.
// Returns the other ranks' `extra`, by rank (rank 0 only; empty elsewhere).
std::vector<nlohmann::json> gatherJob(const nlohmann::json& extra, nlohmann::json* section, const std::string& mode);

// The sequence number of the next distributed step (a frame in tiles mode, a job in frames
// mode): same on every rank, as every rank runs the same steps; it picks the message tag.
int nextStep();

// Tiles mode, rank 0: deals the tiles of one frame, to itself (the Renderer) and to the other
// ranks (a communication thread); progress counts the other ranks' tiles too.
class TileDealer : public TileSource {
 public:
  TileDealer(int step, int threads, Progress* progress);
  ~TileDealer() override;
  void begin(const TileGrid& grid) override;
  std::vector<int> next() override;
  void rendered(const std::vector<int>&, const TileGrid&, const Framebuffer&, const std::vector<TileRecord>&,
                const std::vector<Counters>&) override {}
  void finish(const TileGrid& grid, Framebuffer& fb, std::vector<TileRecord>& records,
              std::vector<Counters>& perTile) override;
  bool assembles() const override { return true; }
  // CPU seconds of the other ranks' tiles (grid index, value), after finish().
  const std::vector<std::pair<int, double>>& remoteCpu() const { return remoteCpu_; }

 private:
  void serve();
  std::vector<int> take(int threads);  // under mutex_

  int step_;
  size_t total_ = 0;
  int threads_;
  int outstanding_ = 0;  // batches dealt to other ranks and not back yet
  Progress* progress_;
  std::mutex mutex_;
  size_t nextTile_ = 0;
  std::vector<std::string> results_;  // the other ranks' messages, decoded in finish()
  std::vector<std::pair<int, double>> remoteCpu_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
  std::exception_ptr error_;
};

// Tiles mode, another rank: asks rank 0 for batches and sends back their pixels.
class TileWorker : public TileSource {
 public:
  TileWorker(int step, int threads, const std::vector<double>* tileCpu);
  void begin(const TileGrid&) override { failPoint(); }
  std::vector<int> next() override;
  void rendered(const std::vector<int>& batch, const TileGrid& grid, const Framebuffer& fb,
                const std::vector<TileRecord>& records, const std::vector<Counters>& perTile) override;
  void finish(const TileGrid&, Framebuffer&, std::vector<TileRecord>&, std::vector<Counters>&) override {}
  bool assembles() const override { return false; }

 private:
  int step_, threads_;
  const std::vector<double>* tileCpu_;
  std::string pending_;  // the last batch's pixel blocks, sent with the next request
  bool done_ = false;
};

// Frames mode: whole frames dealt on demand. On rank 0 a communication thread answers the
// other ranks; next() gives rank 0 its own frames. A finished frame of another rank arrives
// as a FrameDone, collected by drain().
struct FrameDone {
  int rank = 0, frame = 0;
  double renderSeconds = 0, writeSeconds = 0;
  uint64_t rays = 0, samples = 0;
};
class FrameDealer {
 public:
  FrameDealer(int step, std::vector<int> frames);
  ~FrameDealer();
  // The next frame to render here, or -1 when there is none left. `done`: what this rank did
  // with the one before (sent to rank 0 by the other ranks).
  int next(const FrameDone* done);
  // Rank 0: the other ranks' finished frames since the last call.
  std::vector<FrameDone> drain();
  // Rank 0: waits until every other rank has finished; then drain() has the rest.
  void wait();
  // Rank 0: which rank rendered each frame given to the constructor (after wait()).
  int rankOf(int frame) const;

 private:
  void serve();
  int tag_;
  std::vector<int> frames_;
  size_t next_ = 0;
  std::vector<int> owner_;
  std::mutex mutex_;
  std::vector<FrameDone> done_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
  std::exception_ptr error_;
};

}  // namespace tegel::dist

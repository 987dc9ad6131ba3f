#include "distributed.h"

#include "commands.h"

#include "core/file_source.h"
#include "core/progress.h"
#include "core/types.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <unistd.h>

#if TEGEL_HAVE_MPI
#include <mpi.h>
#endif

namespace tegel::dist {
namespace {

using Clock = std::chrono::steady_clock;

int gRank = 0, gSize = 1;
bool gAgreed = false;
#if TEGEL_HAVE_MPI
bool gInitialized = false;
#endif
// Tiles mode on rank 0: the last frame (step) whose tiles are all in, the requests of ranks
// already at a later frame than rank 0, and whether a TileDealer's thread answers requests
// now (otherwise rank 0's waits answer the late ones: answerLateTiles).
std::atomic<int> gTilesDoneStep{-1};
std::atomic<bool> gDealerActive{false};
std::mutex gTilesMutex;
std::vector<std::pair<int, std::string>> gDeferred;  // (from, request) for a later step
std::vector<int> gPids;
RankStats gStats;
int gStep = 0;
std::atomic<bool> gFailed{false};
std::mutex gFailMutex;
std::string gFailWhat;
int gFailCode = 1;

double secondsSince(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

[[maybe_unused]] void setFailure(const std::string& what, int code) {
  std::lock_guard lock(gFailMutex);
  if (gFailed.load()) return;
  gFailWhat = what;
  gFailCode = code;
  gFailed.store(true);
}

double envSeconds(const char* name, double fallback) {
  const char* v = std::getenv(name);
  if (!v || !*v) return fallback;
  char* end = nullptr;
  const double d = std::strtod(v, &end);
  return end && *end == '\0' && d > 0 ? d : fallback;
}

// Byte buffer helpers for the messages (host order: every rank runs the same build).
struct Writer {
  std::string out;
  template <class T>
  void put(const T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    out.append(reinterpret_cast<const char*>(&v), sizeof v);
  }
  void bytes(const void* p, size_t n) { out.append(static_cast<const char*>(p), n); }
  void str(const std::string& s) {
    put<uint64_t>(s.size());
    out += s;
  }
};
struct Reader {
  std::string_view in;
  size_t at = 0;
  template <class T>
  T get() {
    T v;
    need(sizeof v);
    std::memcpy(&v, in.data() + at, sizeof v);
    at += sizeof v;
    return v;
  }
  const char* bytes(size_t n) {
    need(n);
    const char* p = in.data() + at;
    at += n;
    return p;
  }
  std::string str() {
    const uint64_t n = get<uint64_t>();
    return std::string(bytes(n), n);
  }
  void need(size_t n) const {
    if (in.size() - at < n) throw std::runtime_error("distributed: a damaged message");
  }
};

#if TEGEL_HAVE_MPI
constexpr int kTagError = 1, kTagTiles = 4, kTagTilesReply = 5;

void answerLateTiles();

void check(int rc, const char* what) {
  if (rc == MPI_SUCCESS) return;
  char text[MPI_MAX_ERROR_STRING];
  int n = 0;
  MPI_Error_string(rc, text, &n);
  throw std::runtime_error(std::string("rank ") + std::to_string(gRank) + ": " + what + ": " + std::string(text, n));
}

int tagOf(int step) { return 100 + step % 30000; }

// Rank 0: a worker's error report, if one is waiting; recorded as the failure.
void pollErrors() {
  if (gRank != 0) return;
  int flag = 0;
  MPI_Status st;
  check(MPI_Iprobe(MPI_ANY_SOURCE, kTagError, MPI_COMM_WORLD, &flag, &st), "MPI_Iprobe");
  if (!flag) return;
  int n = 0;
  MPI_Get_count(&st, MPI_BYTE, &n);
  std::string buf(size_t(n), '\0');
  check(MPI_Recv(buf.data(), n, MPI_BYTE, st.MPI_SOURCE, kTagError, MPI_COMM_WORLD, MPI_STATUS_IGNORE), "MPI_Recv");
  Reader r{buf};
  const int code = r.get<int>();
  const std::string what = r.str();
  setFailure("rank " + std::to_string(st.MPI_SOURCE) + " (pid " + std::to_string(pidOf(st.MPI_SOURCE)) +
                 ") failed: " + what,
             code);
}

// Sleeps between polls: short right after a message, up to 1 ms when nothing comes (a
// blocking MPI receive would spin a core that the rank's render threads need).
struct Backoff {
  int us = 20;
  void reset() { us = 20; }
  void wait() {
    ::usleep(useconds_t(us));
    us = std::min(us * 2, 1000);
  }
};

// Rank 0 while no TileDealer runs: a rank asking for tiles of a frame that is finished gets
// "none" (it was still preparing while the others rendered it); one asking for a later frame
// waits for that frame's dealer.
void answerLateTiles() {
  if (gRank != 0 || gSize == 1 || gDealerActive.load()) return;
  std::unique_lock lock(gTilesMutex, std::try_to_lock);
  if (!lock.owns_lock() || gDealerActive.load()) return;
  for (;;) {
    int flag = 0;
    MPI_Status st;
    check(MPI_Iprobe(MPI_ANY_SOURCE, kTagTiles, MPI_COMM_WORLD, &flag, &st), "MPI_Iprobe");
    if (!flag) return;
    int n = 0;
    MPI_Get_count(&st, MPI_BYTE, &n);
    std::string msg(size_t(n), '\0');
    check(MPI_Recv(msg.data(), n, MPI_BYTE, st.MPI_SOURCE, kTagTiles, MPI_COMM_WORLD, MPI_STATUS_IGNORE), "MPI_Recv");
    gStats.bytesReceived += size_t(n);
    const int step = Reader{msg}.get<int>();
    if (step > gTilesDoneStep.load()) {
      gDeferred.emplace_back(st.MPI_SOURCE, std::move(msg));
      continue;
    }
    const int none = 0;
    check(MPI_Send(&none, sizeof none, MPI_BYTE, st.MPI_SOURCE, kTagTilesReply, MPI_COMM_WORLD), "MPI_Send");
    gStats.bytesSent += sizeof none;
  }
}

std::string timeoutMessage(const std::string& what) {
  return "rank " + std::to_string(gRank) + ": " + what + " for " + std::to_string(int(timeoutSeconds())) +
         " s (TEGEL_MPI_TIMEOUT): a rank is stuck or gone";
}

// Waits for a request with the deadline; rank 0 watches for error reports meanwhile.
void waitRequest(MPI_Request& req, const std::string& what, const std::atomic<bool>* stop = nullptr) {
  const auto t0 = Clock::now();
  Backoff b;
  for (;;) {
    int flag = 0;
    check(MPI_Test(&req, &flag, MPI_STATUS_IGNORE), "MPI_Test");
    if (flag) return;
    pollErrors();
    answerLateTiles();
    checkFailure();
    if ((stop && stop->load()) || secondsSince(t0) > timeoutSeconds()) {
      MPI_Cancel(&req);
      if (stop && stop->load()) throw std::runtime_error("stopped");
      throw std::runtime_error(timeoutMessage("waited on " + what));
    }
    b.wait();
  }
}

void sendBytes(const std::string& bytes, int dest, int tag) {
  MPI_Request req;
  check(MPI_Isend(bytes.data(), int(bytes.size()), MPI_BYTE, dest, tag, MPI_COMM_WORLD, &req), "MPI_Isend");
  waitRequest(req, "a send to rank " + std::to_string(dest));
  gStats.bytesSent += bytes.size();
}

// A message from `source` (or MPI_ANY_SOURCE) with `tag`; false if `stop` was set first.
// Throws on the deadline, and (rank 0) when a worker reported a failure.
bool recvBytes(int source, int tag, std::string& out, int* from, const std::atomic<bool>* stop = nullptr,
               double* waited = nullptr) {
  const auto t0 = Clock::now();
  Backoff b;
  for (;;) {
    pollErrors();
    checkFailure();
    if (tag != kTagTiles) answerLateTiles();
    int flag = 0;
    MPI_Status st;
    check(MPI_Iprobe(source, tag, MPI_COMM_WORLD, &flag, &st), "MPI_Iprobe");
    if (flag) {
      int n = 0;
      MPI_Get_count(&st, MPI_BYTE, &n);
      out.assign(size_t(n), '\0');
      check(MPI_Recv(out.data(), n, MPI_BYTE, st.MPI_SOURCE, tag, MPI_COMM_WORLD, MPI_STATUS_IGNORE), "MPI_Recv");
      gStats.bytesReceived += size_t(n);
      if (from) *from = st.MPI_SOURCE;
      if (waited) *waited += secondsSince(t0);
      return true;
    }
    if (stop && stop->load()) return false;
    if (secondsSince(t0) > timeoutSeconds())
      throw std::runtime_error(timeoutMessage(
          "no message from " + (source == MPI_ANY_SOURCE ? std::string("any rank") : "rank " + std::to_string(source))));
    b.wait();
  }
}
#endif

[[maybe_unused]] void onTerminate(int sig) {
  static const char msg[] =
      "tegel: rank 0: the job was ended by the MPI launcher (SIGTERM): another rank failed (mpirun names it "
      "and the cause); no output is kept\n";
  [[maybe_unused]] const ssize_t n = ::write(2, msg, sizeof msg - 1);
  ::signal(sig, SIG_DFL);
  ::raise(sig);
}

}  // namespace

// ---------------------------------------------------------------------------------------
// lifetime

void init(int& argc, char**& argv) {
#if TEGEL_HAVE_MPI
  // only under a launcher: a plain `tegel render` stays a plain process (no MPI start-up)
  const bool launched = std::getenv("OMPI_COMM_WORLD_SIZE") || std::getenv("PMIX_RANK") ||
                        std::getenv("PMI_RANK") || std::getenv("PMI_SIZE");
  if (!launched) return;
  int provided = 0;
  if (MPI_Init_thread(&argc, &argv, MPI_THREAD_MULTIPLE, &provided) != MPI_SUCCESS) {
    std::cerr << "tegel: MPI_Init_thread failed\n";
    std::exit(1);
  }
  gInitialized = true;
  // errors come back as return codes (check() turns them into exceptions), not a silent abort
  MPI_Comm_set_errhandler(MPI_COMM_WORLD, MPI_ERRORS_RETURN);
  MPI_Comm_rank(MPI_COMM_WORLD, &gRank);
  MPI_Comm_size(MPI_COMM_WORLD, &gSize);
  if (gSize > 1 && provided < MPI_THREAD_SERIALIZED) {
    if (gRank == 0) std::cerr << "tegel: the MPI library gives no thread support (MPI_THREAD_SERIALIZED needed)\n";
    MPI_Abort(MPI_COMM_WORLD, 1);
  }
  if (gRank == 0 && gSize > 1) {
    // mpirun ends the job with SIGTERM when another rank crashes or is killed: say so here too
    // (StagedOutputs' handler, installed later, removes the temporaries first, then this runs)
    struct sigaction sa {};
    sa.sa_handler = &onTerminate;
    sigemptyset(&sa.sa_mask);
    ::sigaction(SIGTERM, &sa, nullptr);
  }
  gPids.assign(size_t(gSize), 0);
  int pid = int(::getpid());
  MPI_Gather(&pid, 1, MPI_INT, gPids.data(), 1, MPI_INT, 0, MPI_COMM_WORLD);
  gPids[size_t(gRank)] = pid;
#else
  (void)argc;
  (void)argv;
#endif
}

int finish(int exitCode) {
#if TEGEL_HAVE_MPI
  if (!gInitialized) return exitCode;
  if (exitCode != 0 && gSize > 1 && !gAgreed) {
    std::cerr << std::flush;
    MPI_Abort(MPI_COMM_WORLD, exitCode);
  }
  MPI_Finalize();
#endif
  return exitCode;
}

int threadsPerRank() {
  int local = 1;
  for (const char* v : {"OMPI_COMM_WORLD_LOCAL_SIZE", "SLURM_NTASKS_PER_NODE", "MPI_LOCALNRANKS"})
    if (const char* e = std::getenv(v); e && std::atoi(e) > 0) {
      local = std::atoi(e);
      break;
    }
  return std::max(1, hardwareThreads() / local);
}

int rank() { return gRank; }
int size() { return gSize; }
void agreedExit() { gAgreed = true; }
double timeoutSeconds() {
  static const double t = envSeconds("TEGEL_MPI_TIMEOUT", 600);
  return t;
}
int pidOf(int r) { return r >= 0 && size_t(r) < gPids.size() ? gPids[size_t(r)] : 0; }
RankStats& localStats() { return gStats; }
int nextStep() { return gStep++; }

void checkFailure() {
  if (!gFailed.load(std::memory_order_relaxed)) return;
  std::lock_guard lock(gFailMutex);
  throw RankFailure(gFailWhat, gFailCode);
}

int runRanked(const char* command, const std::function<int()>& body) {
  if (gRank == 0)
    return runGuarded(command, [&]() -> int {
      try {
        return body();
      } catch (const RankFailure& e) {
        std::cerr << "tegel " << command << ": error: " << e.what()
                  << " (the job is ended; no output is kept)\n";
        return e.code;
      }
    });
#if TEGEL_HAVE_MPI
  int code = 1;
  std::string what;
  try {
    return body();
  } catch (const SilentExit& e) {
    return e.code;
  } catch (const InputError& e) {
    code = 2;
    what = std::string("error: ") + e.what();
  } catch (const std::exception& e) {
    what = std::string("internal error: ") + e.what();
  }
  // to rank 0, which prints it and ends the job (MPI_Abort); this rank waits to be ended
  Writer w;
  w.put<int>(code);
  w.str(what);
  MPI_Send(w.out.data(), int(w.out.size()), MPI_BYTE, 0, kTagError, MPI_COMM_WORLD);
  const auto t0 = Clock::now();
  while (secondsSince(t0) < timeoutSeconds()) ::usleep(10000);
  std::cerr << "tegel " << command << ": rank " << gRank << ": " << what << " (rank 0 did not end the job)\n";
  MPI_Abort(MPI_COMM_WORLD, code);
  return code;
#else
  return runGuarded(command, body);
#endif
}

void planEverywhere(const std::function<void(bool)>& plan) {
  if (gSize == 1) return plan(true);
  if (gRank == 0) {
    file_source::startRecording();
    int code = 0;
    std::exception_ptr error;
    try {
      plan(true);
    } catch (const InputError&) {
      code = 2;
      error = std::current_exception();
    } catch (...) {
      code = 1;
      error = std::current_exception();
    }
    const FileSet files = file_source::stopRecording();
    shareOutcome(code);
    if (error) {
      agreedExit();  // every rank ends with `code`; rank 0 alone prints the message
      std::rethrow_exception(error);
    }
    std::string bytes = file_source::pack(files);
    broadcast(bytes);
    return;
  }
  const int code = shareOutcome(0);
  if (code != 0) {
    agreedExit();
    throw SilentExit{code};
  }
  std::string bytes;
  broadcast(bytes);
  file_source::startReplay(file_source::unpack(bytes));
  try {
    plan(false);
  } catch (...) {
    file_source::reset();
    throw;
  }
  file_source::reset();
}

std::vector<std::string> dealItems(int n, const std::function<std::string(int)>& work) {
  std::vector<std::string> results;
  if (gSize == 1) {
    for (int i = 0; i < n; ++i) results.push_back(work(i));
    return results;
  }
#if TEGEL_HAVE_MPI
  const int tag = tagOf(nextStep());
  if (gRank != 0) {
    // request (i32 the item done, -1 none; its result), reply: i32 the next item or -1
    int done = -1;
    std::string result;
    for (;;) {
      failPoint();
      Writer w;
      w.put<int>(done);
      w.str(result);
      sendBytes(w.out, 0, tag);
      std::string msg;
      recvBytes(0, tag, msg, nullptr, nullptr, &gStats.idleSeconds);
      done = Reader{msg}.get<int>();
      if (done < 0) return results;
      const auto t0 = Clock::now();
      result = work(done);
      gStats.busySeconds += secondsSince(t0);
      ++gStats.frames;
    }
  }
  results.assign(size_t(n), std::string());
  std::mutex m;
  int next = 0;
  std::atomic<bool> stop{false};
  std::exception_ptr error;
  std::thread comm([&] {
    try {
      for (int finished = 0; finished < gSize - 1;) {
        std::string msg;
        int from = 0;
        if (!recvBytes(MPI_ANY_SOURCE, tag, msg, &from, &stop)) return;
        Reader r{msg};
        const int done = r.get<int>();
        std::string result = r.str();
        int item = -1;
        {
          std::lock_guard lock(m);
          if (done >= 0 && done < n) results[size_t(done)] = std::move(result);
          if (next < n) item = next++;
        }
        Writer w;
        w.put<int>(item);
        sendBytes(w.out, from, tag);
        if (item < 0) ++finished;
      }
    } catch (...) {
      std::lock_guard lock(m);
      if (!stop.load()) error = std::current_exception();
    }
  });
  struct Join {
    std::thread& t;
    std::atomic<bool>& stop;
    ~Join() {
      stop.store(true);
      if (t.joinable()) t.join();
    }
  };
  {
    Join join{comm, stop};
    for (;;) {
      int item;
      {
        std::lock_guard lock(m);
        if (error) std::rethrow_exception(error);
        item = next < n ? next++ : -1;
      }
      checkFailure();
      if (item < 0) break;
      const auto t0 = Clock::now();
      std::string r = work(item);
      gStats.busySeconds += secondsSince(t0);
      ++gStats.frames;
      std::lock_guard lock(m);
      results[size_t(item)] = std::move(r);
    }
    const auto t0 = Clock::now();
    comm.join();  // the other ranks' last items
    gStats.idleSeconds += secondsSince(t0);
  }
  checkFailure();
  if (error) std::rethrow_exception(error);
#endif
  return results;
}

int shareOutcome(int code) {
#if TEGEL_HAVE_MPI
  if (gSize == 1) return code;
  MPI_Request req;
  check(MPI_Ibcast(&code, 1, MPI_INT, 0, MPI_COMM_WORLD, &req), "MPI_Ibcast");
  waitRequest(req, "rank 0's scenes");
#endif
  return code;
}

void broadcast(std::string& bytes) {
#if TEGEL_HAVE_MPI
  if (gSize == 1) return;
  uint64_t n = bytes.size();
  MPI_Request req;
  check(MPI_Ibcast(&n, 1, MPI_UINT64_T, 0, MPI_COMM_WORLD, &req), "MPI_Ibcast");
  waitRequest(req, "a broadcast from rank 0");
  if (gRank != 0) bytes.assign(n, '\0');
  constexpr uint64_t kChunk = uint64_t(1) << 30;  // MPI counts are ints
  for (uint64_t at = 0; at < n; at += kChunk) {
    const int part = int(std::min(kChunk, n - at));
    check(MPI_Ibcast(bytes.data() + at, part, MPI_BYTE, 0, MPI_COMM_WORLD, &req), "MPI_Ibcast");
    waitRequest(req, "a broadcast from rank 0");
  }
  if (gRank == 0) gStats.bytesSent += n * uint64_t(gSize - 1);
  else gStats.bytesReceived += n;
#else
  (void)bytes;
#endif
}

void broadcast(std::vector<int>& values) {
  std::string b;
  if (gRank == 0) b.assign(reinterpret_cast<const char*>(values.data()), values.size() * sizeof(int));
  broadcast(b);
  if (gRank != 0) {
    values.resize(b.size() / sizeof(int));
    std::memcpy(values.data(), b.data(), values.size() * sizeof(int));
  }
}

void barrier() {
#if TEGEL_HAVE_MPI
  if (gSize == 1) return;
  MPI_Request req;
  check(MPI_Ibarrier(MPI_COMM_WORLD, &req), "MPI_Ibarrier");
  waitRequest(req, "a barrier");
#endif
}

void failPoint() {
  static int calls = 0;
  const char* r = std::getenv("TEGEL_TEST_FAIL_RANK");
  if (!r || std::atoi(r) != gRank || gRank == 0) return;
  const char* after = std::getenv("TEGEL_TEST_FAIL_AFTER");  // fail at this batch or frame (1 = first)
  if (++calls != std::max(1, after ? std::atoi(after) : 1)) return;
  const char* m = std::getenv("TEGEL_TEST_FAIL_MODE");
  const std::string mode = m ? m : "throw";
  if (mode == "abort") std::abort();
  if (mode == "kill") ::raise(SIGKILL);
  if (mode == "hang") {
    for (;;) ::sleep(1);
  }
  throw std::runtime_error("TEGEL_TEST_FAIL_RANK: rank " + std::to_string(gRank) + " fails on purpose");
}

std::vector<nlohmann::json> gatherJob(const nlohmann::json& extra, nlohmann::json* section, const std::string& mode) {
  std::vector<nlohmann::json> others;
#if TEGEL_HAVE_MPI
  const int tag = tagOf(nextStep());
  auto mine = [&] {
    return nlohmann::json{{"rank", gRank},
                          {"pid", pidOf(gRank)},
                          {"tiles", gStats.tiles},
                          {"frames", gStats.frames},
                          {"batches", gStats.batches},
                          {"busy_seconds", gStats.busySeconds},
                          {"idle_seconds", gStats.idleSeconds},
                          {"bytes_sent", gStats.bytesSent},
                          {"bytes_received", gStats.bytesReceived}};
  };
  if (gRank != 0) {
    sendBytes(nlohmann::json{{"stats", mine()}, {"extra", extra}}.dump(), 0, tag);
    gStats = RankStats{};
    return others;
  }
  others.assign(size_t(gSize), nlohmann::json());
  nlohmann::json per = nlohmann::json::array();
  per.push_back(mine());
  std::vector<nlohmann::json> byRank(static_cast<size_t>(gSize));
  for (int i = 1; i < gSize; ++i) {
    std::string b;
    int from = 0;
    recvBytes(MPI_ANY_SOURCE, tag, b, &from);
    nlohmann::json j = nlohmann::json::parse(b);
    byRank[size_t(from)] = j["stats"];
    others[size_t(from)] = std::move(j["extra"]);
  }
  for (int i = 1; i < gSize; ++i) per.push_back(byRank[size_t(i)]);
  if (section) {
    double maxBusy = 0, sumBusy = 0;
    uint64_t moved = 0;
    for (const auto& p : per) {
      maxBusy = std::max(maxBusy, p["busy_seconds"].get<double>());
      sumBusy += p["busy_seconds"].get<double>();
      moved += p["bytes_received"].get<uint64_t>();
    }
    const double mean = sumBusy / gSize;
    *section = {{"mode", mode},
                {"ranks", gSize},
                {"per_rank", per},
                {"bytes_moved", moved},
                // the busiest rank's time over the mean: 1 is perfectly balanced
                {"load_imbalance", mean > 0 ? maxBusy / mean : 1.0}};
  }
  gStats = RankStats{};
#else
  (void)extra;
  (void)section;
  (void)mode;
#endif
  return others;
}

// ---------------------------------------------------------------------------------------
// tiles mode
//
// worker -> rank 0 (the frame's tag): i32 threads, i32 tile count, then per tile the
// TileRecord, the Counters, the CPU seconds, a flags byte (1: cost follows) and the pixel
// block: rgb floats, depth floats, cost words. It is also the request for the next batch
// (the first one has no tiles). rank 0 -> worker: i32 count and the positions in grid.tiles
// (0: nothing left; the worker's results are all in).

namespace {
// Guided self-scheduling: a share of what is left, at least a tile per worker thread, so a
// slow rank takes fewer tiles and the last batches are small.
size_t batchSize(size_t left, int ranks, int threads) {
  const size_t share = left / size_t(std::max(1, 4 * ranks));
  return std::min(left, std::max<size_t>(size_t(std::max(1, threads)), share));
}
}  // namespace

TileDealer::TileDealer(int step, int threads, Progress* progress)
    : step_(step), threads_(threads), progress_(progress) {}

void TileDealer::begin(const TileGrid& grid) {
  total_ = grid.tiles.size();
  nextTile_ = 0;
  if (gSize > 1) {
    {
      std::lock_guard lock(gTilesMutex);  // answerLateTiles is not running after this
      gDealerActive.store(true);
    }
    thread_ = std::thread([this] { serve(); });
  }
}

TileDealer::~TileDealer() {
  stop_.store(true);
  if (thread_.joinable()) thread_.join();
  gDealerActive.store(false);
}

std::vector<int> TileDealer::take(int threads) {
  const size_t n = batchSize(total_ - nextTile_, gSize, threads);
  std::vector<int> batch(n);
  for (size_t i = 0; i < n; ++i) batch[i] = int(nextTile_ + i);
  nextTile_ += n;
  return batch;
}

std::vector<int> TileDealer::next() {
  checkFailure();
  std::lock_guard lock(mutex_);
  if (error_) std::rethrow_exception(error_);
  std::vector<int> b = take(threads_);
  if (!b.empty()) {
    gStats.tiles += int64_t(b.size());
    ++gStats.batches;
  }
  return b;
}

// request (kTagTiles): i32 step, i32 threads, i32 tile count, the tiles (TileWorker::rendered);
// reply (kTagTilesReply): i32 count and the positions (0: none left in that frame).
void TileDealer::serve() {
#if TEGEL_HAVE_MPI
  try {
    std::vector<std::pair<int, std::string>> queue;
    {
      std::lock_guard lock(gTilesMutex);
      queue.swap(gDeferred);
    }
    for (;;) {
      std::string msg;
      int from = 0;
      if (!queue.empty()) {
        from = queue.front().first;
        msg = std::move(queue.front().second);
        queue.erase(queue.begin());
      } else if (!recvBytes(MPI_ANY_SOURCE, kTagTiles, msg, &from, &stop_)) {
        return;
      }
      Reader r{msg};
      const int step = r.get<int>();
      const int threads = r.get<int>();
      const int n = r.get<int>();
      if (step > step_) {  // a rank already at a later frame: that frame's dealer answers it
        std::lock_guard lock(gTilesMutex);
        gDeferred.emplace_back(from, std::move(msg));
        continue;
      }
      std::vector<int> batch;
      {
        std::lock_guard lock(mutex_);
        if (step == step_ && n > 0) {
          results_.push_back(std::move(msg));  // decoded by finish(), on the main thread
          --outstanding_;
        }
        if (step == step_) batch = take(threads);  // an earlier frame: "none"
        if (!batch.empty()) ++outstanding_;
      }
      if (step == step_ && n > 0 && progress_)
        for (int i = 0; i < n; ++i) progress_->tileDone();
      Writer w;
      w.put<int>(int(batch.size()));
      w.bytes(batch.data(), batch.size() * sizeof(int));
      sendBytes(w.out, from, kTagTilesReply);
    }
  } catch (...) {
    std::lock_guard lock(mutex_);
    if (!stop_.load()) error_ = std::current_exception();
  }
#endif
}

void TileDealer::finish(const TileGrid&, Framebuffer& fb, std::vector<TileRecord>& records,
                        std::vector<Counters>& perTile) {
  const auto t0 = Clock::now();
  // every tile dealt (rank 0's own are done) and every batch of the other ranks back, or the
  // failure the thread saw (a rank's report, a timeout); a rank that took no tile of this
  // frame is not waited for
  for (;;) {
    checkFailure();
    {
      std::lock_guard lock(mutex_);
      if (error_ || (nextTile_ >= total_ && outstanding_ == 0)) break;
    }
    std::this_thread::sleep_for(std::chrono::microseconds(100));
  }
  stop_.store(true);
  if (thread_.joinable()) thread_.join();
  gTilesDoneStep.store(step_);
  gDealerActive.store(false);
  gStats.idleSeconds += secondsSince(t0);
  checkFailure();
  if (error_) std::rethrow_exception(error_);
  for (const std::string& msg : results_) {
    Reader r{msg};
    r.get<int>();  // step
    r.get<int>();  // threads
    const int n = r.get<int>();
    for (int i = 0; i < n; ++i) {
      TileRecord rec = r.get<TileRecord>();
      const Counters c = r.get<Counters>();
      const double cpu = r.get<double>();
      const uint8_t flags = r.get<uint8_t>();
      if (rec.index < 0 || size_t(rec.index) >= perTile.size() || rec.x0 < 0 || rec.y0 < 0 || rec.x1 > fb.width ||
          rec.y1 > fb.height || rec.x0 >= rec.x1 || rec.y0 >= rec.y1)
        throw std::runtime_error("distributed: a tile outside the frame");
      const size_t w = size_t(rec.x1 - rec.x0);
      for (int y = rec.y0; y < rec.y1; ++y)
        std::memcpy(&fb.rgb[3 * (size_t(y) * fb.width + rec.x0)], r.bytes(3 * w * sizeof(float)), 3 * w * sizeof(float));
      for (int y = rec.y0; y < rec.y1; ++y)
        std::memcpy(&fb.depth[size_t(y) * fb.width + rec.x0], r.bytes(w * sizeof(float)), w * sizeof(float));
      for (int y = rec.y0; y < rec.y1; ++y) {
        uint32_t* dst = &fb.cost[size_t(y) * fb.width + rec.x0];
        if (flags & 1) std::memcpy(dst, r.bytes(w * sizeof(uint32_t)), w * sizeof(uint32_t));
        else std::fill_n(dst, w, 0u);
      }
      perTile[size_t(rec.index)] = c;
      records.push_back(rec);
      remoteCpu_.push_back({rec.index, cpu});
    }
  }
}

TileWorker::TileWorker(int step, int threads, const std::vector<double>* tileCpu)
    : step_(step), threads_(threads), tileCpu_(tileCpu) {}

std::vector<int> TileWorker::next() {
  std::vector<int> batch;
#if TEGEL_HAVE_MPI
  if (done_) return batch;
  if (pending_.empty()) {
    Writer w;
    w.put<int>(step_);
    w.put<int>(threads_);
    w.put<int>(0);
    pending_ = std::move(w.out);
  }
  sendBytes(pending_, 0, kTagTiles);
  pending_.clear();
  std::string msg;
  recvBytes(0, kTagTilesReply, msg, nullptr, nullptr, &gStats.idleSeconds);
  Reader r{msg};
  const int n = r.get<int>();
  batch.resize(size_t(n));
  if (n > 0) std::memcpy(batch.data(), r.bytes(size_t(n) * sizeof(int)), size_t(n) * sizeof(int));
  if (n == 0) done_ = true;
  else {
    failPoint();
    gStats.tiles += n;
    ++gStats.batches;
  }
#endif
  return batch;
}

void TileWorker::rendered(const std::vector<int>& batch, const TileGrid& grid, const Framebuffer& fb,
                          const std::vector<TileRecord>& records, const std::vector<Counters>& perTile) {
  Writer w;
  w.put<int>(step_);
  w.put<int>(threads_);
  w.put<int>(int(records.size()));
  (void)batch;
  (void)grid;
  for (TileRecord rec : records) {
    rec.rank = gRank;
    w.put(rec);
    w.put(perTile[size_t(rec.index)]);
    const double cpu = tileCpu_ && size_t(rec.index) < tileCpu_->size() ? (*tileCpu_)[size_t(rec.index)] : 0.0;
    w.put(cpu);
    const size_t width = size_t(rec.x1 - rec.x0);
    bool cost = false;
    for (int y = rec.y0; y < rec.y1 && !cost; ++y)
      for (size_t x = 0; x < width && !cost; ++x) cost = fb.cost[size_t(y) * fb.width + rec.x0 + x] != 0;
    w.put<uint8_t>(cost ? 1 : 0);
    for (int y = rec.y0; y < rec.y1; ++y) w.bytes(&fb.rgb[3 * (size_t(y) * fb.width + rec.x0)], 3 * width * sizeof(float));
    for (int y = rec.y0; y < rec.y1; ++y) w.bytes(&fb.depth[size_t(y) * fb.width + rec.x0], width * sizeof(float));
    if (cost)
      for (int y = rec.y0; y < rec.y1; ++y) w.bytes(&fb.cost[size_t(y) * fb.width + rec.x0], width * sizeof(uint32_t));
  }
  pending_ = std::move(w.out);
}

// ---------------------------------------------------------------------------------------
// frames mode
//
// worker -> rank 0 (the job's tag): i32 the frame it finished (-1: none yet) and its
// FrameDone; rank 0 -> worker: i32 the next frame (-1: none left).

FrameDealer::FrameDealer(int step, std::vector<int> frames)
#if TEGEL_HAVE_MPI
    : tag_(tagOf(step)),
#else
    : tag_(step),
#endif
      frames_(std::move(frames)),
      owner_(frames_.size(), 0) {
  if (gRank == 0 && gSize > 1) thread_ = std::thread([this] { serve(); });
}

FrameDealer::~FrameDealer() {
  stop_.store(true);
  if (thread_.joinable()) thread_.join();
}

int FrameDealer::next(const FrameDone* done) {
#if TEGEL_HAVE_MPI
  if (gRank != 0) {
    failPoint();
    Writer w;
    w.put<int>(done ? done->frame : -1);
    if (done) w.put(*done);
    sendBytes(w.out, 0, tag_);
    std::string msg;
    recvBytes(0, tag_, msg, nullptr, nullptr, &gStats.idleSeconds);
    Reader r{msg};
    const int f = r.get<int>();
    if (f >= 0) ++gStats.frames;
    return f;
  }
#endif
  (void)done;
  checkFailure();
  std::lock_guard lock(mutex_);
  if (error_) std::rethrow_exception(error_);
  if (next_ >= frames_.size()) return -1;
  ++gStats.frames;
  owner_[next_] = 0;
  return frames_[next_++];
}

void FrameDealer::serve() {
#if TEGEL_HAVE_MPI
  try {
    int finished = 0;
    while (finished < gSize - 1) {
      std::string msg;
      int from = 0;
      if (!recvBytes(MPI_ANY_SOURCE, tag_, msg, &from, &stop_)) return;
      Reader r{msg};
      const int doneFrame = r.get<int>();
      int f = -1;
      {
        std::lock_guard lock(mutex_);
        if (doneFrame >= 0) {
          FrameDone d = r.get<FrameDone>();
          d.rank = from;
          done_.push_back(d);
        }
        if (next_ < frames_.size()) {
          owner_[next_] = from;
          f = frames_[next_++];
        }
      }
      Writer w;
      w.put<int>(f);
      sendBytes(w.out, from, tag_);
      if (f < 0) ++finished;
    }
  } catch (...) {
    std::lock_guard lock(mutex_);
    if (!stop_.load()) error_ = std::current_exception();
  }
#endif
}

std::vector<FrameDone> FrameDealer::drain() {
  std::lock_guard lock(mutex_);
  if (error_) std::rethrow_exception(error_);
  return std::exchange(done_, {});
}

void FrameDealer::wait() {
  const auto t0 = Clock::now();
  if (thread_.joinable()) thread_.join();
  gStats.idleSeconds += secondsSince(t0);
  checkFailure();
  std::lock_guard lock(mutex_);
  if (error_) std::rethrow_exception(error_);
}

int FrameDealer::rankOf(int frame) const {
  for (size_t i = 0; i < frames_.size(); ++i)
    if (frames_[i] == frame) return owner_[i];
  return 0;
}

}  // namespace tegel::dist

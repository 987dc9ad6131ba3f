#include "files.h"

#include "file_source.h"

#include "types.h"

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <fstream>
#include <signal.h>
#include <sstream>
#include <unistd.h>

namespace tegel {
namespace fs = std::filesystem;

namespace {
// The StagedOutputs whose temporaries a signal removes, and the handlers it stood in for
// (restored afterwards, and by the handler before it re-raises the signal).
std::atomic<const StagedOutputs*> gStaged{nullptr};
constexpr int kCleanupSignals[] = {SIGINT, SIGTERM, SIGHUP};
constexpr size_t kCleanupSignalCount = sizeof kCleanupSignals / sizeof kCleanupSignals[0];
struct sigaction gPrevious[kCleanupSignalCount];
bool gInstalled[kCleanupSignalCount];
}  // namespace

void checkWritable(const fs::path& p) {
  const fs::path dir = p.has_parent_path() ? p.parent_path() : fs::path(".");
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw InputError(p.string() + ": folder does not exist");
  if (fs::is_directory(p, ec)) throw InputError(p.string() + ": is a folder, not a file");
  std::string probeName = ".";  // += as in temporaryFor (GCC bug 105329)
  probeName += p.filename().string();
  probeName += ".probe";
  probeName += std::to_string(::getpid());
  const fs::path probe = dir / probeName;
  const int fd = ::open(probe.c_str(), O_WRONLY | O_CREAT | O_EXCL, 0644);
  if (fd < 0) {
    const int err = errno;
    if (err == EEXIST) return;  // a leftover probe of an earlier process with this pid: writable
    throw InputError(p.string() + ": cannot create a file in " + dir.string() + ": " + std::strerror(err));
  }
  ::close(fd);
  ::unlink(probe.c_str());
}

fs::path temporaryFor(const fs::path& p) { return temporaryFor(p, int(::getpid())); }

fs::path temporaryFor(const fs::path& p, int pid) {
  const fs::path dir = p.has_parent_path() ? p.parent_path() : fs::path(".");
  std::string name = ".";  // built with += : GCC 12 warns falsely on operator+ (bug 105329)
  name += p.filename().string();
  name += ".tmp";
  name += std::to_string(pid);
  name += p.extension().string();
  return dir / name;
}

void renameOver(const fs::path& tmp, const fs::path& p) {
  std::error_code ec;
  fs::rename(tmp, p, ec);
  if (ec) {
    const std::string why = ec.message();  // before remove() overwrites ec
    fs::remove(tmp, ec);
    throw InputError(p.string() + ": cannot rename temporary file: " + why);
  }
}

void writeTextAtomic(const fs::path& p, const std::string& text, StagedOutputs* staged) {
  checkWritable(p);
  const fs::path tmp = staged ? staged->temporary(p) : temporaryFor(p);
  {
    std::ofstream f(tmp, std::ios::binary);
    f << text;
    f.close();
    if (!f) {
      std::error_code ec;
      fs::remove(tmp, ec);
      throw InputError(p.string() + ": cannot write file");
    }
  }
  if (!staged) renameOver(tmp, p);
}

StagedOutputs::StagedOutputs(const std::vector<fs::path>& finals, const std::vector<int>& otherPids)
    : otherPids_(otherPids) {
  entries_.reserve(finals.size());
  for (const fs::path& f : finals) {
    index_.emplace(f.string(), entries_.size());
    Entry e{f, temporaryFor(f), false, {}, -1};
    for (const int pid : otherPids_) e.foreign.push_back(temporaryFor(f, pid));
    entries_.push_back(std::move(e));
  }
  const StagedOutputs* none = nullptr;
  if (!gStaged.compare_exchange_strong(none, this)) throw std::logic_error("StagedOutputs: one at a time");
  for (size_t i = 0; i < kCleanupSignalCount; ++i) {
    gInstalled[i] = false;
    // an ignored signal stays ignored (SIGHUP under nohup: the run goes on, so do its files)
    if (::sigaction(kCleanupSignals[i], nullptr, &gPrevious[i]) != 0 || gPrevious[i].sa_handler == SIG_IGN) continue;
    struct sigaction sa {};
    sa.sa_handler = &StagedOutputs::onSignal;
    sigemptyset(&sa.sa_mask);
    gInstalled[i] = ::sigaction(kCleanupSignals[i], &sa, nullptr) == 0;
  }
}

StagedOutputs::~StagedOutputs() {
  if (!committed_) removeTemporaries();
  for (size_t i = 0; i < kCleanupSignalCount; ++i)
    if (gInstalled[i]) ::sigaction(kCleanupSignals[i], &gPrevious[i], nullptr);
  gStaged.store(nullptr);
}

fs::path StagedOutputs::temporary(const fs::path& final) {
  const auto it = index_.find(final.string());
  if (it == index_.end()) throw std::logic_error("StagedOutputs: " + final.string() + " is not a planned output");
  Entry& e = entries_[it->second];
  e.used = true;
  return e.tmp;
}

void StagedOutputs::adopt(const fs::path& final, int pid) {
  const auto it = index_.find(final.string());
  const auto p = std::find(otherPids_.begin(), otherPids_.end(), pid);
  if (it == index_.end() || p == otherPids_.end())
    throw std::logic_error("StagedOutputs: " + final.string() + " of pid " + std::to_string(pid) + " is not planned");
  entries_[it->second].adopted = int(p - otherPids_.begin());
}

void StagedOutputs::commit() {
  size_t renamed = 0, used = 0;
  for (const Entry& e : entries_) used += e.used || e.adopted >= 0 ? 1 : 0;
  for (const Entry& e : entries_) {
    if (!e.used && e.adopted < 0) continue;
    try {
      renameOver(e.adopted >= 0 ? e.foreign[size_t(e.adopted)] : e.tmp, e.final);
    } catch (const InputError& err) {
      // a rename in the same folder needs no space for data; this is rare, and not undone
      throw InputError(std::string(err.what()) + " (" + std::to_string(renamed) + " of " + std::to_string(used) +
                       " outputs were renamed into place before it)");
    }
    ++renamed;
  }
  committed_ = true;
}

void StagedOutputs::removeTemporaries() const {
  for (const Entry& e : entries_) {
    ::unlink(e.tmp.c_str());  // the unused ones do not exist: ENOENT
    for (const fs::path& f : e.foreign) ::unlink(f.c_str());
  }
}

void StagedOutputs::onSignal(int sig) {
  const int savedErrno = errno;
  if (const StagedOutputs* s = gStaged.load()) s->removeTemporaries();
  // the previous disposition (the default: end the process) takes the signal, which is
  // blocked until this handler returns
  for (size_t i = 0; i < kCleanupSignalCount; ++i)
    if (kCleanupSignals[i] == sig) ::sigaction(sig, &gPrevious[i], nullptr);
  ::raise(sig);
  errno = savedErrno;
}

// through core/file_source.h, so that a distributed render's other ranks read what rank 0 read
std::string readTextFile(const fs::path& p) { return file_source::read(p); }

}  // namespace tegel

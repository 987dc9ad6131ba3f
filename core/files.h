// Small file helpers: atomic writes (temporary file + rename), outputs that appear together
// or not at all, reading whole files.
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace tegel {

class StagedOutputs;

// Writes `text` to a temporary file beside `p` and renames it over `p`; InputError on failure.
// With `staged`, the temporary stays until staged->commit() renames it.
void writeTextAtomic(const std::filesystem::path& p, const std::string& text, StagedOutputs* staged = nullptr);
// Checks, before anything is rendered, that a file can be written at `p`: its folder exists
// and takes a new file (a probe file is created and removed), and `p` is not a folder.
// InputError naming `p` otherwise.
void checkWritable(const std::filesystem::path& p);
// Reads a whole file; InputError naming the file when it cannot be read.
std::string readTextFile(const std::filesystem::path& p);

// The temporary file `p` is written to before the rename: ".<name>.tmp<pid><ext>" in p's
// folder (the same file system, so the rename cannot fail for space; the extension kept, as
// OIIO picks its writer by it).
std::filesystem::path temporaryFor(const std::filesystem::path& p);
// The same for the process `pid` (another rank of a distributed render).
std::filesystem::path temporaryFor(const std::filesystem::path& p, int pid);
// Renames the written temporary `tmp` over `p`; InputError naming `p` (and `tmp` removed)
// when that fails.
void renameOver(const std::filesystem::path& tmp, const std::filesystem::path& p);

// Outputs that appear together or not at all: `tegel render` writes every frame, heatmap,
// stats and trace file of a call to its temporary and renames them all into place after the
// last one is written, so a write that fails part way (a full disk at frame 900 of 1000)
// leaves nothing behind, not 899 frames that look like a finished, shorter run. Only names
// are held in memory; the temporaries take the disk space of the finished outputs. They are
// removed when the object goes without commit() (an error unwinding past it) and on
// SIGINT, SIGTERM and SIGHUP (the handler removes them, then the signal ends the process as
// it would have); only SIGKILL can leave them behind. One StagedOutputs at a time.
class StagedOutputs {
 public:
  // `finals`: every file the call may write, known before the first one is (the signal
  // handler reads this list, so it never changes afterwards).
  // `otherPids`: other processes (ranks of a distributed render) that write some of these
  // outputs to their own temporaries (temporaryFor(final, pid)); those are removed with this
  // object's own, and adopt() commits them.
  explicit StagedOutputs(const std::vector<std::filesystem::path>& finals, const std::vector<int>& otherPids = {});
  ~StagedOutputs();
  StagedOutputs(const StagedOutputs&) = delete;
  StagedOutputs& operator=(const StagedOutputs&) = delete;

  // The temporary to write `final` into (temporaryFor); commit() renames it. std::logic_error
  // for a path not given to the constructor.
  std::filesystem::path temporary(const std::filesystem::path& final);
  // Renames every temporary asked for over its final path, in the constructor's order.
  // InputError naming the file if a rename fails (the outputs renamed before it stay).
  void commit();
  // `final` was written by the other process `pid` (one of otherPids): commit() renames its
  // temporary. std::logic_error for a path or pid not given to the constructor.
  void adopt(const std::filesystem::path& final, int pid);
  // Hands the written temporaries over to the process that adopts them: they are neither
  // renamed nor removed here.
  void release() { committed_ = true; }

 private:
  struct Entry {
    std::filesystem::path final, tmp;
    bool used = false;
    std::vector<std::filesystem::path> foreign;  // temporaryFor(final, otherPids_[i])
    int adopted = -1;                            // index into foreign, or -1
  };
  std::vector<int> otherPids_;
  static void onSignal(int sig);  // the handler (files.cpp keeps the previous ones)
  void removeTemporaries() const;  // async-signal-safe: unlink() only

  std::vector<Entry> entries_;
  std::map<std::string, size_t> index_;  // final path as given -> entries_
  bool committed_ = false;
};

}  // namespace tegel

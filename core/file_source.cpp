#include "file_source.h"

#include "types.h"

#include <cstring>
#include <fstream>
#include <mutex>
#include <sstream>
#include <stdexcept>

namespace tegel::file_source {
namespace fs = std::filesystem;

namespace {
std::mutex gMutex;
Mode gMode = Mode::Disk;
FileSet gFiles;  // recorded (Record) or replayed (Replay)

std::string readDisk(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  if (!f) throw InputError(p.string() + ": cannot open file");
  std::ostringstream ss;
  ss << f.rdbuf();
  if (f.bad()) throw InputError(p.string() + ": cannot read file");
  return ss.str();
}
}  // namespace

Mode mode() {
  std::lock_guard lock(gMutex);
  return gMode;
}

void startRecording() {
  std::lock_guard lock(gMutex);
  gMode = Mode::Record;
  gFiles.clear();
}

FileSet stopRecording() {
  std::lock_guard lock(gMutex);
  FileSet out = std::move(gFiles);
  gFiles.clear();
  gMode = Mode::Disk;
  return out;
}

void startReplay(FileSet files) {
  std::lock_guard lock(gMutex);
  gFiles = std::move(files);
  gMode = Mode::Replay;
}

void reset() {
  std::lock_guard lock(gMutex);
  gFiles.clear();
  gMode = Mode::Disk;
}

Kind stat(const fs::path& p, uintmax_t* size) {
  {
    std::lock_guard lock(gMutex);
    if (gMode == Mode::Replay) {
      const auto it = gFiles.find(p.string());
      if (it == gFiles.end()) return Kind::Missing;
      if (size) *size = it->second.size();
      return Kind::File;
    }
  }
  std::error_code ec;
  if (!fs::exists(p, ec)) return Kind::Missing;
  if (!fs::is_regular_file(p, ec)) return Kind::NotRegular;
  if (size) {
    *size = fs::file_size(p, ec);
    if (ec) *size = 0;
  }
  return Kind::File;
}

std::string read(const fs::path& p) {
  std::unique_lock lock(gMutex);
  if (gMode == Mode::Replay) {
    const auto it = gFiles.find(p.string());
    if (it == gFiles.end()) throw InputError(p.string() + ": cannot open file (not among the files rank 0 sent)");
    return it->second;
  }
  const bool recording = gMode == Mode::Record;
  lock.unlock();
  std::string bytes = readDisk(p);
  if (recording) {
    lock.lock();
    gFiles[p.string()] = bytes;
  }
  return bytes;
}

void note(const fs::path& p) {
  {
    std::lock_guard lock(gMutex);
    if (gMode != Mode::Record || gFiles.count(p.string())) return;
  }
  std::string bytes = readDisk(p);
  std::lock_guard lock(gMutex);
  gFiles[p.string()] = std::move(bytes);
}

const std::string* replayed(const std::string& p) {
  std::lock_guard lock(gMutex);
  if (gMode != Mode::Replay) return nullptr;
  const auto it = gFiles.find(p);
  return it == gFiles.end() ? nullptr : &it->second;  // entries never move while replaying
}

// Layout: u64 count, then per file u64 name size, name, u64 data size, data (host order:
// every rank of a job runs the same build).
std::string pack(const FileSet& files) {
  std::string out;
  auto u64 = [&out](uint64_t v) { out.append(reinterpret_cast<const char*>(&v), sizeof v); };
  u64(files.size());
  for (const auto& [name, data] : files) {
    u64(name.size());
    out += name;
    u64(data.size());
    out += data;
  }
  return out;
}

FileSet unpack(std::string_view b) {
  size_t at = 0;
  auto u64 = [&]() {
    uint64_t v;
    if (b.size() - at < sizeof v) throw std::runtime_error("file set: truncated");
    std::memcpy(&v, b.data() + at, sizeof v);
    at += sizeof v;
    return v;
  };
  auto str = [&]() {
    const uint64_t n = u64();
    if (b.size() - at < n) throw std::runtime_error("file set: truncated");
    std::string s(b.substr(at, n));
    at += n;
    return s;
  };
  FileSet files;
  for (uint64_t i = 0, n = u64(); i < n; ++i) {
    std::string name = str();
    files[name] = str();
  }
  if (at != b.size()) throw std::runtime_error("file set: trailing bytes");
  return files;
}

}  // namespace tegel::file_source

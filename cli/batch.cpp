#include "batch.h"

#include "core/files.h"
#include "core/types.h"

#include <fcntl.h>
#include <nlohmann/json.hpp>
#include <unistd.h>

#include <cerrno>
#include <climits>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <regex>
#include <set>

namespace tegel {
namespace {
const std::regex& framePatternRe() {
  static const std::regex re("%(0?[0-9]{0,2})d");
  return re;
}
}  // namespace

int countFramePatterns(const std::string& p) {
  return int(std::distance(std::sregex_iterator(p.begin(), p.end(), framePatternRe()), std::sregex_iterator()));
}

bool hasScenePlaceholder(const std::string& p) { return p.find("{scene}") != std::string::npos; }

std::string insertBeforeExtension(const std::string& p, const std::string& insert) {
  const std::filesystem::path path(p);
  const std::string ext = path.extension().string();
  if (ext.empty()) return p + insert;
  return p.substr(0, p.size() - ext.size()) + insert + ext;
}

std::string substituteScene(const std::string& p, const std::string& stem) {
  std::string r = p;
  for (size_t i = r.find("{scene}"); i != std::string::npos; i = r.find("{scene}", i + stem.size()))
    r.replace(i, 7, stem);
  return r;
}

std::string substituteFrame(const std::string& p, int frame) {
  std::smatch m;
  if (!std::regex_search(p, m, framePatternRe())) return p;
  char buf[128];  // the widest pattern, %099d, is 99 characters (64 cut it: every frame one name)
  std::string spec(1, '%');  // built piecewise: GCC 12 warns (-Wrestrict) on "%" + str + "d"
  spec.append(m[1].first, m[1].second);
  spec.push_back('d');
  std::snprintf(buf, sizeof buf, spec.c_str(), frame);
  std::string out = m.prefix().str();
  out.append(buf);
  out.append(m.suffix().first, m.suffix().second);
  return out;
}

std::string outputPattern(const std::string& given, const std::string& sceneStem, bool severalScenes,
                          bool animated, bool perFrame, const std::string& flag) {
  const int patterns = countFramePatterns(given);
  if (patterns > 1) throw InputError(flag + ": '" + given + "' has more than one frame pattern (%d)");
  if (!perFrame && patterns > 0)
    throw InputError(flag + ": '" + given + "' is one file per scene (all frames); it takes no frame pattern");
  std::string p = given;
  if (severalScenes && !hasScenePlaceholder(p)) p = insertBeforeExtension(p, "_{scene}");
  if (perFrame && animated && patterns == 0) p = insertBeforeExtension(p, "_%04d");
  return substituteScene(p, sceneStem);
}

FrameRange parseFrameRange(const std::string& s, const std::string& where) {
  static const std::regex re("^([0-9]{1,9})(?:-([0-9]{1,9}))?$");
  std::smatch m;
  if (!std::regex_match(s, m, re))
    throw InputError(where + ": expected A-B (inclusive frame numbers) or A, got '" + s + "'");
  FrameRange r;
  r.first = std::stoi(m[1].str());
  r.last = m[2].matched ? std::stoi(m[2].str()) : r.first;
  if (r.last < r.first)
    throw InputError(where + ": empty range '" + s + "' (the last frame is before the first)");
  return r;
}

// ---------------------------------------------------------------------------------------
// --resume

uint64_t fnv1a64(std::string_view data, uint64_t h) {
  for (unsigned char c : data) {
    h ^= c;
    h *= 0x100000001b3ull;
  }
  return h;
}

std::string hex64(uint64_t h) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

std::filesystem::path resumeManifestPath(const std::string& imagePattern) {
  const std::filesystem::path p(imagePattern);
  std::string name = std::regex_replace(p.filename().string(), framePatternRe(), "#");
  return p.parent_path() / ("." + name + ".tegel-resume");
}

size_t removeStaleTemporaries(const std::vector<std::filesystem::path>& finals) {
  namespace fs = std::filesystem;
  std::map<fs::path, std::set<std::string>> byFolder;  // folder -> final file names
  for (const fs::path& f : finals) byFolder[f.parent_path()].insert(f.filename().string());
  size_t removed = 0;
  for (const auto& [folder, names] : byFolder) {
    std::error_code ec;
    for (fs::directory_iterator it(folder.empty() ? fs::path(".") : folder, ec), end; !ec && it != end;
         it.increment(ec)) {
      // ".<name>.tmp<digits><ext>", <ext> the extension of <name>
      const std::string n = it->path().filename().string();
      if (n.size() < 6 || n[0] != '.') continue;
      const size_t t = n.rfind(".tmp");
      if (t == std::string::npos || t < 2) continue;
      const std::string name = n.substr(1, t - 1);
      if (!names.count(name)) continue;
      const std::string ext = fs::path(name).extension().string();
      const std::string rest = n.substr(t + 4);
      if (rest.size() < ext.size() || rest.compare(rest.size() - ext.size(), ext.size(), ext) != 0) continue;
      const std::string pid = rest.substr(0, rest.size() - ext.size());
      if (pid.empty() || pid.find_first_not_of("0123456789") != std::string::npos) continue;
      if (fs::remove(it->path(), ec)) ++removed;
    }
  }
  return removed;
}

namespace {
// size and hash of a file as it is on disk; false when it cannot be read
bool fileDigest(const std::string& file, uint64_t& size, std::string& hash) {
  std::ifstream f(file, std::ios::binary);
  if (!f) return false;
  uint64_t h = 0xcbf29ce484222325ull;
  size = 0;
  char buf[65536];
  while (f) {
    f.read(buf, sizeof buf);
    const std::streamsize n = f.gcount();
    if (n <= 0) break;
    h = fnv1a64(std::string_view(buf, size_t(n)), h);
    size += uint64_t(n);
  }
  if (f.bad()) return false;
  hash = hex64(h);
  return true;
}
}  // namespace

ResumeManifest::ResumeManifest(std::filesystem::path path, std::string config)
    : path_(std::move(path)), config_(std::move(config)) {}

void ResumeManifest::open(bool force) {
  frames_.clear();
  std::ifstream in(path_, std::ios::binary);
  if (in) {
    std::string line;
    bool header = true;
    while (std::getline(in, line)) {
      nlohmann::json j = nlohmann::json::parse(line, nullptr, false);
      if (j.is_discarded() || !j.is_object()) continue;  // a torn line (killed during the append)
      if (header) {
        header = false;
        if (!j.contains("tegel_resume") || !j.contains("config") || !j["config"].is_string())
          throw InputError("--resume: " + path_.string() + " is not a tegel resume manifest (delete it to start over)");
        if (j["config"].get<std::string>() != config_ && !force)
          throw InputError("--resume: " + path_.string() +
                           " records frames of another scene or options (the scene file, a file it reads or a "
                           "render option changed since); --resume=force keeps those frames anyway, deleting "
                           "the manifest renders every frame again");
        continue;
      }
      if (!j.contains("frame") || !j["frame"].is_number_integer() || !j.contains("files") || !j["files"].is_array())
        continue;
      std::vector<FileRecord> files;
      for (const auto& f : j["files"]) {
        if (!f.is_object() || !f.contains("file") || !f["file"].is_string() || !f.contains("size") ||
            !f["size"].is_number_unsigned() || !f.contains("hash") || !f["hash"].is_string())
          continue;
        files.push_back({f["file"].get<std::string>(), f["size"].get<uint64_t>(), f["hash"].get<std::string>()});
      }
      frames_[j["frame"].get<int>()] = std::move(files);  // a later record of a frame wins
    }
  }
  // rewritten with the header of this run and the records of frames still on disk as recorded
  std::string text = nlohmann::json({{"tegel_resume", 1}, {"config", config_}}).dump() + "\n";
  for (auto it = frames_.begin(); it != frames_.end();) {
    std::vector<std::string> names;
    for (const FileRecord& r : it->second) names.push_back(r.file);
    if (!done(it->first, names)) {
      it = frames_.erase(it);
      continue;
    }
    nlohmann::json files = nlohmann::json::array();
    for (const FileRecord& r : it->second) files.push_back({{"file", r.file}, {"size", r.size}, {"hash", r.hash}});
    text += nlohmann::json({{"frame", it->first}, {"files", files}}).dump() + "\n";
    ++it;
  }
  writeTextAtomic(path_, text);
}

bool ResumeManifest::done(int frame, const std::vector<std::string>& files) const {
  const auto it = frames_.find(frame);
  if (it == frames_.end() || it->second.size() != files.size()) return false;
  for (size_t i = 0; i < files.size(); ++i) {
    const FileRecord& r = it->second[i];
    uint64_t size = 0;
    std::string hash;
    if (r.file != files[i] || !fileDigest(files[i], size, hash) || size != r.size || hash != r.hash) return false;
  }
  return true;
}

void ResumeManifest::record(int frame, const std::vector<std::string>& files) {
  std::vector<FileRecord> recs;
  nlohmann::json arr = nlohmann::json::array();
  for (const std::string& f : files) {
    FileRecord r;
    r.file = f;
    if (!fileDigest(f, r.size, r.hash)) throw InputError(f + ": cannot read back the frame just written");
    arr.push_back({{"file", r.file}, {"size", r.size}, {"hash", r.hash}});
    recs.push_back(std::move(r));
  }
  // one write(2) of one line with O_APPEND: a kill leaves the line whole or not there at all
  // (a power cut may tear it: open() skips a torn line, and checks every file's hash anyway)
  const std::string line = nlohmann::json({{"frame", frame}, {"files", arr}}).dump() + "\n";
  const int fd = ::open(path_.c_str(), O_WRONLY | O_APPEND | O_CLOEXEC);
  if (fd < 0) throw InputError(path_.string() + ": cannot append to the resume manifest: " + std::strerror(errno));
  const ssize_t n = ::write(fd, line.data(), line.size());
  const int err = errno;
  ::close(fd);
  if (n != ssize_t(line.size()))
    throw InputError(path_.string() + ": cannot append to the resume manifest: " +
                     (n < 0 ? std::strerror(err) : "short write"));
  frames_[frame] = std::move(recs);
}

}  // namespace tegel

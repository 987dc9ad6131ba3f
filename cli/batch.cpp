#include "batch.h"

#include "core/types.h"

#include <climits>
#include <cstdio>
#include <filesystem>
#include <regex>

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

}  // namespace tegel

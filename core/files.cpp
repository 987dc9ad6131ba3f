#include "files.h"

#include "types.h"

#include <fstream>
#include <sstream>
#include <unistd.h>

namespace tegel {
namespace fs = std::filesystem;

void writeTextAtomic(const fs::path& p, const std::string& text) {
  const fs::path dir = p.has_parent_path() ? p.parent_path() : fs::path(".");
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw InputError(p.string() + ": folder does not exist");
  std::string tmpName = ".";  // built with += : GCC 12 warns falsely on operator+ (bug 105329)
  tmpName += p.filename().string();
  tmpName += ".tmp";
  tmpName += std::to_string(::getpid());
  const fs::path tmp = dir / tmpName;
  {
    std::ofstream f(tmp, std::ios::binary);
    f << text;
    f.close();
    if (!f) {
      fs::remove(tmp, ec);
      throw InputError(p.string() + ": cannot write file");
    }
  }
  fs::rename(tmp, p, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw InputError(p.string() + ": cannot rename temporary file: " + ec.message());
  }
}

std::string readTextFile(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  if (!f) throw InputError(p.string() + ": cannot open file");
  std::ostringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

}  // namespace tegel

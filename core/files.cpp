#include "files.h"

#include "types.h"

#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <fstream>
#include <sstream>
#include <unistd.h>

namespace tegel {
namespace fs = std::filesystem;

void checkWritable(const fs::path& p) {
  const fs::path dir = p.has_parent_path() ? p.parent_path() : fs::path(".");
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw InputError(p.string() + ": folder does not exist");
  if (fs::is_directory(p, ec)) throw InputError(p.string() + ": is a folder, not a file");
  std::string probeName = ".";  // += as in writeTextAtomic (GCC bug 105329)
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

void writeTextAtomic(const fs::path& p, const std::string& text) {
  checkWritable(p);
  const fs::path dir = p.has_parent_path() ? p.parent_path() : fs::path(".");
  std::error_code ec;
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
    const std::string why = ec.message();  // before remove() overwrites ec
    fs::remove(tmp, ec);
    throw InputError(p.string() + ": cannot rename temporary file: " + why);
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

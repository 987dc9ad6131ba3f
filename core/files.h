// Small file helpers: atomic text writes (temporary file + rename), reading whole files.
#pragma once

#include <filesystem>
#include <string>

namespace tegel {

// Writes `text` to a temporary file beside `p` and renames it over `p`; InputError on failure.
void writeTextAtomic(const std::filesystem::path& p, const std::string& text);
// Checks, before anything is rendered, that a file can be written at `p`: its folder exists
// and takes a new file (a probe file is created and removed), and `p` is not a folder.
// InputError naming `p` otherwise.
void checkWritable(const std::filesystem::path& p);
// Reads a whole file; InputError naming the file when it cannot be read.
std::string readTextFile(const std::filesystem::path& p);

}  // namespace tegel

// Shared by the fuzz targets: the input written to a file of a chosen extension (mesh and
// image readers take paths and pick their parser by extension), in a folder of this process.
#pragma once

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

namespace tegel::fuzz {

inline std::filesystem::path scratchDir() {
  static const std::filesystem::path d = [] {
    const std::filesystem::path p =
        std::filesystem::temp_directory_path() / ("tegel_fuzz_" + std::to_string(::getpid()));
    std::filesystem::create_directories(p);
    return p;
  }();
  return d;
}

inline std::filesystem::path writeInput(const std::string& name, const uint8_t* data, size_t size) {
  const std::filesystem::path p = scratchDir() / name;
  std::ofstream(p, std::ios::binary | std::ios::trunc).write(reinterpret_cast<const char*>(data), std::streamsize(size));
  return p;
}

}  // namespace tegel::fuzz

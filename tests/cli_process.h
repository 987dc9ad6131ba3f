// Test helper for the end-to-end CLI tests: runs the built `tegel` binary as a user would
// (a shell command line), capturing its output and exit status, and makes fresh temporary
// folders. (tests/cli_run.h runs subcommands in-process instead.)
#pragma once

#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <string>

namespace tegel::testing {

struct ProcessResult {
  int exitCode = -1;
  std::string output;  // stdout and stderr together
};

// Runs the tegel binary with `args` (a shell word list); captures output and exit status.
inline ProcessResult runTegelProcess(const std::string& args) {
  const std::string cmd = std::string("'") + TEGEL_BINARY_DIR + "/tegel' " + args + " 2>&1";
  ProcessResult r;
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return r;
  char buf[4096];
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) r.output.append(buf, n);
  const int status = pclose(p);
  r.exitCode = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

// An empty folder tegel_<suite>_<name>_<pid> in the temporary directory.
inline std::filesystem::path freshTempDir(const std::string& suite, const std::string& name) {
  namespace fs = std::filesystem;
  const fs::path d = fs::temp_directory_path() / ("tegel_" + suite + "_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

}  // namespace tegel::testing

// Subcommands of the `tegel` program. Each registers itself on the CLI11 app and, when
// chosen, runs and stores its exit code (0 ok, 2 bad input or usage, 1 internal error).
#pragma once

#include <CLI/CLI.hpp>

namespace tegel {
void registerRenderCommand(CLI::App& app, int& exitCode);
void registerBenchCommand(CLI::App& app, int& exitCode);
void registerSweepCommand(CLI::App& app, int& exitCode);
void registerCompareCommand(CLI::App& app, int& exitCode);
// Runs `body`, mapping InputError to exit 2 and other exceptions to exit 1 (message on stderr).
int runGuarded(const char* command, const std::function<int()>& body);
}  // namespace tegel

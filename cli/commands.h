// Subcommands of the `tegel` program. Each registers itself on the CLI11 app and, when
// chosen, runs and stores its exit code (0 ok, 2 bad input or usage, 1 internal error).
#pragma once

#include <CLI/CLI.hpp>

#include <string>

namespace tegel {
void registerRenderCommand(CLI::App& app, int& exitCode);
void registerBenchCommand(CLI::App& app, int& exitCode);
void registerSweepCommand(CLI::App& app, int& exitCode);
void registerCompareCommand(CLI::App& app, int& exitCode);
void registerInfoCommand(CLI::App& app, int& exitCode);  // info_cmd.cpp
// The resolved scene (the options' overrides applied) as tegel JSON, for --print-scene
// (info_cmd.cpp; core/scene_import.h sceneToJson).
struct Scene;
struct RenderOptions;
std::string resolvedSceneJson(const Scene& scene, const RenderOptions& opt);
// Runs `body`, mapping InputError to exit 2 and other exceptions to exit 1 (message on stderr).
int runGuarded(const char* command, const std::function<int()>& body);
}  // namespace tegel

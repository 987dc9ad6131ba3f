// Placeholder: `tegel bench` lands with its issue (this file is owned by it).
#include "commands.h"

#include <iostream>

namespace tegel {
void registerBenchCommand(CLI::App& app, int& exitCode) {
  auto* cmd = app.add_subcommand("bench", "(not available yet)");
  cmd->allow_extras();
  cmd->callback([&exitCode] {
    std::cerr << "tegel bench: not available yet\n";
    exitCode = 1;
  });
}
}  // namespace tegel

// Placeholder: `tegel sweep` lands with its issue (this file is owned by it).
#include "commands.h"

#include <iostream>

namespace tegel {
void registerSweepCommand(CLI::App& app, int& exitCode) {
  auto* cmd = app.add_subcommand("sweep", "(not available yet)");
  cmd->allow_extras();
  cmd->callback([&exitCode] {
    std::cerr << "tegel sweep: not available yet\n";
    exitCode = 1;
  });
}
}  // namespace tegel

// Placeholder: `tegel compare` lands with its issue (this file is owned by it).
#include "commands.h"

#include <iostream>

namespace tegel {
void registerCompareCommand(CLI::App& app, int& exitCode) {
  auto* cmd = app.add_subcommand("compare", "(not available yet)");
  cmd->allow_extras();
  cmd->callback([&exitCode] {
    std::cerr << "tegel compare: not available yet\n";
    exitCode = 1;
  });
}
}  // namespace tegel

// tegel: tile-based multithreaded CPU renderer. Thin main: subcommands live in cli/*_cmd.cpp.
#include "commands.h"

int main(int argc, char** argv) {
  CLI::App app{"tegel: tile-based multithreaded CPU renderer (raster, ray, reference backends)"};
  app.require_subcommand(1);
  int exitCode = 0;
  tegel::registerRenderCommand(app, exitCode);
  tegel::registerBenchCommand(app, exitCode);
  tegel::registerSweepCommand(app, exitCode);
  tegel::registerCompareCommand(app, exitCode);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : 2;
  }
  return exitCode;
}

// Development driver for the activity commands until the `ambulo` CLI wires them in.
#include <CLI/CLI.hpp>

#include "clients/activity/commands.h"

int main(int argc, char** argv) {
  CLI::App app{"ambulo activity commands (development driver)"};
  app.require_subcommand(1);
  ambulo::cli::activity::RegisterActivityCommands(app);
  CLI11_PARSE(app, argc, argv);
  return 0;
}

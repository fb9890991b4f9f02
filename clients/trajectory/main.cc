// ambulo-trajectory-cli: the trajectory and orientation commands of `ambulo` on their own.
#include <CLI/CLI.hpp>

#include "clients/trajectory/commands.h"

int main(int argc, char** argv) {
  CLI::App app{"Ambulo orientation and trajectory tools"};
  app.require_subcommand(1);
  ambulo::cli::trajectory::RegisterTrajectoryCommands(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  return 0;
}

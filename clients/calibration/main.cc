// ambulo-calibration-cli: the virtual-IMU and calibration commands of `ambulo` on their own.
#include <CLI/CLI.hpp>

#include "clients/calibration/commands.h"

int main(int argc, char** argv) {
  CLI::App app{"Ambulo virtual IMU and calibration tools"};
  app.require_subcommand(1);
  ambulo::cli::calibration::RegisterCalibrationCommands(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  return 0;
}

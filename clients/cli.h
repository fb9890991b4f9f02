// The `ambulo` command line (issue 2, point 6):
//
//   ambulo up [--data-dir DIR] [--port PORT] [--json]     start the local stack (stack.h)
//   ambulo down [--data-dir DIR]                           stop it
//   ambulo device add --patient P [--study S] [--timezone Z] [--device-id D] [--gateway ADDR]
//                     [--admin-token T] [--json]           create a device, print its token
//   ambulo upload <session-dir> --gateway ADDR --token T [--chunk-frames N] [--json]
//   ambulo status <session-id> [--gateway ADDR] [--token T] [--json]
//   ambulo export <session-id> <out-dir> [--gateway ADDR] [--token T]
//   ambulo migrate [--database-url URL] [--json]
//   ambulo simulate <out-root> [--patients N] [--days D] [--seed S] [--session-minutes M] [--json]
//
// plus the commands of clients/activity, clients/context, clients/trajectory and
// clients/calibration when they are
// built in. Every option --foo-bar also reads AMBULO_FOO_BAR (services/common/config.h); the
// data directory defaults to $AMBULO_DATA_DIR or ./.ambulo, the gateway to the local stack's,
// the admin token to DIR/admin.token. Machine-readable output (--json) is one JSON object on
// stdout; progress and errors go to stderr. Exit code 0 on success, 1 on failure, 2 on usage
// errors.
#pragma once

#include <CLI/CLI.hpp>

namespace ambulo::cli {

// Adds every subcommand to `app`. Each command stores its exit code in `*exit_code`.
void RegisterCommands(CLI::App& app, int* exit_code);

// Parses and runs; returns the process exit code.
int Main(int argc, char** argv);

}  // namespace ambulo::cli

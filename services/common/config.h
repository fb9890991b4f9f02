// Configuration from flags and environment: every option "--foo-bar" of a CLI11 app also reads
// the environment variable AMBULO_FOO_BAR; a flag on the command line wins.
#pragma once

#include <string>

#include <CLI/CLI.hpp>

namespace ambulo::services {

// Call after all options are added and before parsing. Recurses into subcommands.
void BindEnvironment(CLI::App& app);

// "foo-bar" -> "AMBULO_FOO_BAR".
std::string EnvName(const std::string& option_name);

}  // namespace ambulo::services

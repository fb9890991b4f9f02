#include "services/common/config.h"

#include <cctype>

namespace ambulo::services {

std::string EnvName(const std::string& option_name) {
  std::string env = "AMBULO_";
  for (char c : option_name) {
    if (c == '-') {
      env += '_';
    } else {
      env += static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
    }
  }
  return env;
}

void BindEnvironment(CLI::App& app) {
  for (CLI::Option* opt : app.get_options()) {
    const std::string& name = opt->get_single_name();
    if (opt->get_lnames().empty() || name == "help" || name == "help-all") continue;
    if (opt->get_envname().empty()) opt->envname(EnvName(opt->get_lnames().front()));
  }
  for (CLI::App* sub : app.get_subcommands({})) BindEnvironment(*sub);
}

}  // namespace ambulo::services

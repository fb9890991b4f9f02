// `ambulo` subcommands for context classification (thesis ch. 2 §III.2–§IV):
//
//   ambulo import uci-wifi|ujiindoorloc|extrasensory <dataset-dir> <out-root>
//   ambulo train context <root> -o model.pb [committee options]
//   ambulo eval context <root> [--protocol per-user|louo|kfold] [--json] [committee options]
//   ambulo eval context <root> --model model.pb [--json]
//   ambulo eval energy <session-or-root> [--model model.pb] [--profile FILE] [--json]
//
// `<root>` is a folder of session directories (shared/design/session-format.md). Imported
// context datasets have no IMU files (see importers.h). Machine-readable output is one JSON
// object on stdout; progress goes to stderr. Options are documented in docs/evaluation-context.md.
#pragma once

#include <CLI/CLI.hpp>
#include <string>

#include "motion/context/committee.h"
#include "motion/core/status.h"

namespace ambulo::cli::context {

// Adds the subcommands above to `app`, reusing existing "import", "train" and "eval" parents.
void RegisterContextCommands(CLI::App& app);

// A model file is an ambulo.v1.Model (kind "context", schema_version = the payload's schema)
// whose payload is motion::context::SerializeContextModel's bytes and whose version is
// "context/<schema>:<FNV-1a-64 of the payload>".
std::string ContextModelFileBytes(const motion::context::ContextModel& model,
                                  const std::string& report_json);
motion::StatusOr<motion::context::ContextModel> ParseContextModelFile(const std::string& bytes);

}  // namespace ambulo::cli::context

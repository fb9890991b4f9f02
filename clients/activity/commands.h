// `ambulo` subcommands for activity classification (thesis ch. 2):
//
//   ambulo import dsads <dsads-dir> <out-root>
//   ambulo train activity <root> -o model.pb [--sensors LIST] [--structure FILE]
//   ambulo classify <session> --model model.pb [--json]
//   ambulo eval activity <root> --protocol loso [--personalize SECONDS] [--baselines] [--json]
//   ambulo eval activity <root> --model model.pb [--json]
//
// `<root>` is a folder of session directories (shared/design/session-format.md); `--dsads DIR`
// reads the DSADS .csv.xz files directly instead. Machine-readable output is one JSON object on
// stdout; progress goes to stderr.
#pragma once

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "motion/activity/evaluation.h"
#include "motion/activity/hybrid_tree.h"
#include "motion/activity/model.h"
#include "motion/core/status.h"

namespace ambulo::cli::activity {

// Adds the subcommands above to `app` (reusing existing "import", "train", "eval" parents).
void RegisterActivityCommands(CLI::App& app);

// Candidate structures from JSON: {"structures": [{"name": "...", "tree": NODE}, ...]} or a
// single {"name": ..., "tree": NODE}, where NODE is a class name (leaf) or
// {"name": "...", "children": [NODE, ...]}.
motion::StatusOr<std::vector<motion::activity::CandidateStructure>> ParseStructuresJson(
    const std::string& text);

// The JSON report of one metrics block: accuracy, macro_f1, per_class, confusion.
nlohmann::json MetricsJson(const motion::activity::EvalMetrics& m,
                           const std::vector<std::string>& class_names);

// A model file is an ambulo.v1.Model (kind "activity") whose payload is the model bytes.
std::string ModelFileBytes(const motion::activity::ActivityModel& model,
                           const std::string& report_json);
motion::StatusOr<motion::activity::ActivityModel> ParseModelFile(const std::string& bytes);

}  // namespace ambulo::cli::activity

// The edge between the activity library and the v1 API / files, shared by ActivityService and the
// CLI: ambulo.v1.Model wrapping of an ActivityModel, and the JSON inputs (training options,
// candidate structures, scenarios). Every parse error is InvalidArgument naming the field.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "ambulo/v1/common.pb.h"
#include "motion/activity/hybrid_tree.h"
#include "motion/activity/model.h"
#include "motion/activity/scenario.h"
#include "motion/core/status.h"

namespace ambulo::services::activity {

// kind "activity", or "activity_personalization" with patient_id when the model has one;
// version "activity/<schema>:<first 16 hex digits of SHA-256(payload)>".
ambulo::v1::Model ToModelProto(const motion::activity::ActivityModel& model,
                               const std::string& training_report_json);
// Checks kind and schema_version (FailedPrecondition naming `field` for another kind or an
// unsupported version), then parses the payload (DataLoss on corrupt bytes).
motion::StatusOr<motion::activity::ActivityModel> FromModelProto(const ambulo::v1::Model& model,
                                                                 const std::string& field = "model");
// The content version that ToModelProto would give.
std::string ModelVersion(const std::string& payload);

// Candidate structures: {"structures": [{"name": "...", "tree": NODE}, ...]} or one
// {"name": ..., "tree": NODE}; NODE is a class name (leaf) or {"name": "...", "children": [...]}.
motion::StatusOr<std::vector<motion::activity::CandidateStructure>> ParseStructuresJson(
    const std::string& text);

// A scenario: a built-in name ("thesis", "dsads", "none") or
// {"name": "...", "contexts": {"home": ["sitting", ...], ...}, "primary": {"sitting": "home"}}.
motion::StatusOr<motion::activity::Scenario> ParseScenarioJson(const nlohmann::json& j);

// Train options_json: {"feature_set": "standard", "window_s": 2, "hop_s": 1, "rules": "default",
// "th_err": 0.25, "max_features": 30, "scenario": "auto" | NAME | {...},
// "context_mode": "soft" | "hard"}. Unknown keys are rejected. Empty text → defaults.
motion::Status ApplyTrainOptionsJson(const std::string& text, motion::activity::TrainConfig& config);

// The JSON training report (chosen structure, per-structure node rules, errors and features,
// the context trees).
nlohmann::json TrainReportJson(const motion::activity::TrainReport& report,
                               const motion::activity::ActivityModel& model);

}  // namespace ambulo::services::activity

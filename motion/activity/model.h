// A trained activity model as a plain value, its deterministic byte encoding, and the
// session-level pipeline (sessions → windows → features → tree).
//
// The byte encoding ("AMBACT" + schema version, then little-endian fields; doubles as IEEE-754
// bits) is a pure function of the model, and training is deterministic, so the same sessions,
// options and seed give the same bytes. It is the `payload` of an ambulo.v1.Model with kind
// "activity" (or "activity_personalization" when patient_id is set).
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "motion/activity/dataset.h"
#include "motion/activity/features.h"
#include "motion/activity/hybrid_tree.h"
#include "motion/core/session.h"
#include "motion/core/status.h"

namespace ambulo::motion::activity {

inline constexpr std::uint32_t kActivityModelVersion = 1;

struct ActivityModel {
  std::uint32_t version = kActivityModelVersion;
  FeatureSetSpec feature_set;
  WindowParams window;
  std::vector<SensorInput> sensors;  // the sensors the features need, in feature order
  std::vector<std::string> feature_names;
  std::vector<std::string> class_names;
  HybridTree tree;
  std::uint64_t seed = 1;
  std::string patient_id;  // set on a personalized model
  bool operator==(const ActivityModel&) const = default;
};

std::string SerializeActivityModel(const ActivityModel& model);
// DataLoss on truncated or corrupt bytes; FailedPrecondition on another schema version.
StatusOr<ActivityModel> ParseActivityModel(std::string_view bytes);

// Sensors common to all sessions (in the first session's order).
std::vector<std::string> CommonSensors(const std::vector<Session>& sessions);

// Labelled windows of `sessions`; the group of a session is its patient_id. `inputs` receives
// the first session's sensor inputs.
StatusOr<Dataset> BuildDataset(const std::vector<Session>& sessions, const FeatureSetSpec& spec,
                               const WindowParams& window,
                               const std::vector<std::string>& sensor_ids,
                               std::vector<SensorInput>* inputs = nullptr);

struct TrainConfig {
  FeatureSetSpec feature_set;
  WindowParams window;
  std::vector<std::string> sensors;  // empty → CommonSensors
  // Empty → the DSADS default (if it covers the classes) and the automatic structure.
  std::vector<CandidateStructure> structures;
  TreeTrainOptions tree;
};

StatusOr<ActivityModel> TrainActivityModel(const std::vector<Session>& sessions,
                                           const TrainConfig& config, TrainReport* report);

struct WindowResult {
  double start_s = 0;
  double end_s = 0;
  int activity = 0;  // index into class_names
  double confidence = 0;
  std::vector<double> posterior;  // per class
};

// Per-window decisions. NotFound if the session lacks a sensor the model needs; InvalidArgument
// on NaN in a window or a model whose tree does not match its class list.
StatusOr<std::vector<WindowResult>> ClassifySession(const ActivityModel& model,
                                                    const Session& session);

// Personalizes the model for the patient of `sessions` using the first `seconds_per_activity`
// seconds of each labelled activity. A label that is not a class of the model → InvalidArgument.
StatusOr<ActivityModel> PersonalizeModel(const ActivityModel& model,
                                         const std::vector<Session>& sessions,
                                         double seconds_per_activity,
                                         const PersonalizeOptions& options = {});

}  // namespace ambulo::motion::activity

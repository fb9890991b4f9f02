// The all-features baseline: one random forest on the concatenation of everything the members
// see (time of day and day of week on the circle, the Wi-Fi vector with the floor for unheard
// access points, the audio features). Missing inputs become NaN, imputed with training medians.
#pragma once

#include <string>
#include <vector>

#include "motion/context/committee.h"
#include "motion/context/trees.h"
#include "motion/context/types.h"
#include "motion/core/status.h"

namespace ambulo::motion::context {

struct BaselineModel {
  std::vector<std::string> classes;
  std::array<bool, kNumMembers> use{};
  bool use_day_of_week = false;
  float wifi_floor_dbm = -100.0f;
  std::vector<std::string> bssids;
  std::vector<std::string> audio_names;
  ForestModel forest;
};

// Flattens one window: [cos, sin of day, cos, sin of week | one per BSSID | audio].
std::vector<float> BaselineFeatures(const BaselineModel& model, const std::vector<int>& audio_cols,
                                    const ContextWindow& window);

// Uses params.use, params.time.use_day_of_week and params.wifi.floor_dbm so that the baseline
// sees what the committee sees.
StatusOr<BaselineModel> TrainBaseline(const ContextData& data, const ContextParams& params,
                                      const ForestParams& forest);
StatusOr<std::vector<std::string>> PredictBaseline(const BaselineModel& model,
                                                   const ContextData& data);

}  // namespace ambulo::motion::context

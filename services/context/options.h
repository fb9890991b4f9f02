// TrainContextRequest.options_json -> committee parameters. The keys mirror the options of
// `ambulo train context` (docs/evaluation-context.md), so a model trained through the service
// and one trained by the CLI with the same options and seed are byte-identical:
//
//   {"members": "time,wifi,audio" | ["time", "wifi"], "rule": "vote|posterior|stacking",
//    "smoothing": "none|hysteresis|hmm", "unknown_below": 0.0, "hmm_dwell_s": 1200,
//    "window_s": 60, "time_k": 15, "day_of_week": false, "wifi_k": 3,
//    "wifi_distance": "euclidean|manhattan|sorensen",
//    "wifi_representation": "raw|exponential|powed", "wifi_floor_dbm": -100,
//    "boost_rounds": N, "boost_depth": N}
//
// Every key is optional; an unknown key, a wrong type or an out-of-range value is
// INVALID_ARGUMENT naming the key ("options_json.wifi_k: must be an integer >= 1").
#pragma once

#include <cstdint>
#include <string>

#include "motion/context/committee.h"
#include "motion/core/status.h"

namespace ambulo::services::context {

struct TrainOptions {
  motion::context::ContextParams params;
  double window_s = 60.0;
};

// `seed` 0 keeps the default seed (1), as the CLI's --seed default.
motion::StatusOr<TrainOptions> ParseTrainOptions(const std::string& options_json, std::uint64_t seed);

}  // namespace ambulo::services::context

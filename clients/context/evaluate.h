// `ambulo eval context`: protocols, the committee against each member and the all-features
// baseline, and the JSON report.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "clients/context/dataset.h"
#include "motion/context/baseline.h"
#include "motion/context/committee.h"
#include "motion/context/metrics.h"

namespace ambulo::cli::context {

struct EvalOptions {
  // "per-user": each user's first half (time order) trains, the second half tests (the thesis's
  // setting). "louo": leave one user out. "kfold": per class, its windows in time order are cut
  // into `folds` contiguous blocks; fold f tests block f of every class.
  std::string protocol = "per-user";
  int folds = 5;
  motion::context::ContextParams params;
  motion::context::ForestParams forest;
  bool baseline = true;
  int adapt_windows = 0;  // louo: the held-out user's first N windows adapt α, then are excluded
};

nlohmann::json ReportJson(const motion::context::ClassificationReport& r);

// Runs the protocol on `wd`. INVALID_ARGUMENT for an unknown protocol; FAILED_PRECONDITION when
// a split has nothing to train or test on.
motion::StatusOr<nlohmann::json> EvaluateProtocol(const WindowedData& wd, const EvalOptions& options);

// Classifies every labelled window of `wd` with a trained model (no training).
motion::StatusOr<nlohmann::json> EvaluateModel(const WindowedData& wd,
                                               const motion::context::ContextModel& model);

}  // namespace ambulo::cli::context

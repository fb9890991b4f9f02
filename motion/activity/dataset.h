// Windows of a session → feature rows, and labelled data sets grouped by subject.
#pragma once

#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "motion/activity/features.h"
#include "motion/core/session.h"
#include "motion/core/status.h"

namespace ambulo::motion::activity {

// Row-major rows × cols float matrix.
struct FeatureMatrix {
  int rows = 0;
  int cols = 0;
  std::vector<float> values;

  const float* row(int r) const { return values.data() + static_cast<std::ptrdiff_t>(r) * cols; }
  float* row(int r) { return values.data() + static_cast<std::ptrdiff_t>(r) * cols; }
  float at(int r, int c) const { return row(r)[c]; }
  bool operator==(const FeatureMatrix&) const = default;
};

// The features of every complete window of one session.
struct SessionWindows {
  FeatureMatrix features;
  std::vector<double> start_s;      // window start, s since session start
  std::vector<double> end_s;        // start + length
  std::vector<std::string> labels;  // the label covering the whole window, "" if none
};

// The extractor inputs for `sensor_ids` of `session` (its IMU streams with those ids). NotFound
// (FailedPrecondition) names the first sensor the session lacks.
StatusOr<std::vector<SensorInput>> SensorInputsFor(const Session& session,
                                                   std::span<const std::string> sensor_ids);

// Slides the extractor's window over the session. Windows start at the latest first timestamp
// of the used sensors and advance by hop_s; a window is kept when every sensor has its
// window_frames consecutive frames starting at the window start (the first within half a period
// of it) and they span at most the window length plus half a sample period (windows over a gap
// are skipped). NaN in a window →
// InvalidArgument naming the time of the window.
StatusOr<SessionWindows> ExtractSessionWindows(const Session& session, FeatureExtractor& extractor);

// Labelled windows of many sessions; `group` is the subject (patient) index, used for
// leave-one-subject-out protocols and subject weights.
struct Dataset {
  std::vector<std::string> feature_names;
  std::vector<std::string> class_names;
  std::vector<std::string> group_names;
  FeatureMatrix x;
  std::vector<int> y;
  std::vector<int> group;
  std::vector<double> start_s;  // window start within its session, s
  std::vector<int> session;     // index of the source session (in Append order)

  int num_classes() const { return static_cast<int>(class_names.size()); }
  int num_groups() const { return static_cast<int>(group_names.size()); }
  int ClassIndex(std::string_view name) const;  // -1 if unknown
  int GroupIndex(std::string_view name) const;  // -1 if unknown

  // Adds the labelled windows (unlabelled ones are skipped) of one session of subject
  // `group_name`. New class and group names are appended. Fails if the feature names differ
  // from those already in the set.
  Status Append(const SessionWindows& windows, const std::vector<std::string>& feature_names,
                std::string_view group_name);
  // The rows whose group is / is not `g`.
  std::vector<int> RowsOfGroup(int g) const;
  std::vector<int> RowsNotOfGroup(int g) const;
};

// Rows of `rows` with at most `per_cell` rows of each (group, class) cell, evenly spaced in time
// order (deterministic).
std::vector<int> SubsampleRows(const Dataset& data, std::span<const int> rows, int per_cell);

}  // namespace ambulo::motion::activity

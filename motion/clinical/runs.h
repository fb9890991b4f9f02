// Runs of the same label: consecutive labelled windows merged into bouts/segments.
//
// The classifiers emit one decision per window (activity) or per segment (context); the results
// tables store runs of the same label (activity_bouts, context_segments). Pure; times are seconds
// on any common timeline (the pipeline uses seconds since the session start).
#pragma once

#include <span>
#include <string>
#include <vector>

namespace ambulo::motion::clinical {

struct LabelledInterval {
  double start_s = 0.0;
  double end_s = 0.0;
  std::string label;
  double confidence = 0.0;  // [0, 1]
  std::string context;      // secondary label carried along (e.g. the context of an activity)
};

struct Run {
  double start_s = 0.0;
  double end_s = 0.0;
  std::string label;
  std::string context;      // the context covering most of the run ("" if none)
  double confidence = 0.0;  // duration-weighted mean of the merged intervals
  int intervals = 0;        // how many intervals were merged
};

// Merges consecutive intervals (sorted by start_s; overlapping windows allowed) with the same
// label while the next one starts no later than max_gap_s after the current run ends. A change of
// `context` does not split a run of the same label when split_on_context is false; with true, a
// run is also split where the context changes (activity bouts keep one context each).
// Overlapping windows are clipped so each second of time is counted once: a run ends where the
// next run begins.
std::vector<Run> MergeRuns(std::span<const LabelledInterval> intervals, double max_gap_s = 1.0,
                           bool split_on_context = false);

}  // namespace ambulo::motion::clinical

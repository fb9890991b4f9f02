#include "motion/clinical/runs.h"

#include <algorithm>
#include <map>

namespace ambulo::motion::clinical {

std::vector<Run> MergeRuns(std::span<const LabelledInterval> intervals, double max_gap_s,
                           bool split_on_context) {
  std::vector<Run> runs;
  std::map<std::string, double> context_time;  // of the current run
  double weighted_conf = 0.0;
  double weight = 0.0;
  auto close = [&] {
    if (runs.empty()) return;
    Run& r = runs.back();
    r.confidence = weight > 0.0 ? weighted_conf / weight : 0.0;
    double best = -1.0;
    for (const auto& [ctx, s] : context_time) {
      if (s > best) {
        best = s;
        r.context = ctx;
      }
    }
    context_time.clear();
    weighted_conf = 0.0;
    weight = 0.0;
  };
  for (const LabelledInterval& iv : intervals) {
    if (!(iv.end_s >= iv.start_s)) continue;  // NaN or reversed: not a usable interval
    const bool extend = !runs.empty() && runs.back().label == iv.label &&
                        iv.start_s <= runs.back().end_s + max_gap_s &&
                        (!split_on_context || runs.back().context == iv.context);
    // While a run is open, runs.back().context holds the context of its first interval (used by
    // split_on_context); close() replaces it by the majority context.
    if (extend) {
      Run& r = runs.back();
      const double from = std::max(iv.start_s, r.end_s);
      const double dur = std::max(0.0, iv.end_s - from);
      r.end_s = std::max(r.end_s, iv.end_s);
      r.intervals += 1;
      weighted_conf += iv.confidence * std::max(dur, 1e-9);
      weight += std::max(dur, 1e-9);
      if (!iv.context.empty()) context_time[iv.context] += dur;
      continue;
    }
    close();
    double start = iv.start_s;
    if (!runs.empty() && start < runs.back().end_s) {
      // Overlap with the previous run: the previous run ends where this one begins.
      runs.back().end_s = std::max(runs.back().start_s, start);
    }
    Run r;
    r.start_s = start;
    r.end_s = iv.end_s;
    r.label = iv.label;
    r.context = iv.context;
    r.intervals = 1;
    const double dur = std::max(iv.end_s - start, 1e-9);
    weighted_conf = iv.confidence * dur;
    weight = dur;
    if (!iv.context.empty()) context_time[iv.context] += iv.end_s - start;
    runs.push_back(std::move(r));
  }
  close();
  return runs;
}

}  // namespace ambulo::motion::clinical

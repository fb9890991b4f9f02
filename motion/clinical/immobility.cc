#include "motion/clinical/immobility.h"

#include <algorithm>

namespace ambulo::motion::clinical {
namespace {

bool StartsWith(std::string_view s, std::string_view prefix) {
  return s.substr(0, prefix.size()) == prefix;
}

bool IsStatic(Posture p) { return p == Posture::kLying || p == Posture::kSitting; }

struct StillRun {
  double start_s;
  double end_s;
  Posture posture;
  std::string context;
};

// Maximal runs of one static posture over bouts that pass `qualifies`.
template <typename Pred>
std::vector<StillRun> StillRuns(std::span<const TimelineBout> bouts, double max_gap_s,
                                Pred qualifies) {
  std::vector<StillRun> runs;
  bool open = false;
  StillRun cur{};
  for (const TimelineBout& b : bouts) {
    const Posture p = PostureOf(b.activity);
    const bool ok = IsStatic(p) && qualifies(b);
    if (open && ok && p == cur.posture && b.start_s <= cur.end_s + max_gap_s) {
      cur.end_s = std::max(cur.end_s, b.end_s);
      continue;
    }
    if (open) runs.push_back(cur);
    open = ok;
    if (ok) cur = {b.start_s, b.end_s, p, b.context};
  }
  if (open) runs.push_back(cur);
  return runs;
}

}  // namespace

Posture PostureOf(std::string_view a) {
  if (a == "lying_down" || a == "sleeping" || StartsWith(a, "lying")) return Posture::kLying;
  if (StartsWith(a, "sitting") || a == "writing" || a == "typing" || a == "eating") {
    return Posture::kSitting;
  }
  if (a == "standing") return Posture::kStanding;
  if (StartsWith(a, "walking") || a == "running" || a == "cycling" || a == "aerobic_exercise" ||
      a == "fall" || StartsWith(a, "jumping") || StartsWith(a, "ascending") ||
      StartsWith(a, "descending")) {
    return Posture::kMoving;
  }
  return Posture::kUnknown;
}

std::string_view PostureName(Posture p) {
  switch (p) {
    case Posture::kLying: return "lying";
    case Posture::kSitting: return "sitting";
    case Posture::kStanding: return "standing";
    case Posture::kMoving: return "moving";
    case Posture::kUnknown: break;
  }
  return "unknown";
}

std::vector<ImmobilityEvent> DetectImmobility(std::span<const TimelineBout> bouts,
                                              const ImmobilityParams& params) {
  auto in_context = [&](const TimelineBout& b) {
    return params.contexts.empty() ||
           std::find(params.contexts.begin(), params.contexts.end(), b.context) !=
               params.contexts.end();
  };
  std::vector<ImmobilityEvent> events;
  for (const StillRun& r : StillRuns(bouts, params.max_gap_s, in_context)) {
    if (r.end_s - r.start_s < params.max_still_s) continue;
    ImmobilityEvent e;
    e.start_s = r.start_s;
    e.end_s = r.end_s;
    e.alert_at_s = r.start_s + params.max_still_s;
    e.posture = r.posture;
    e.context = r.context;
    events.push_back(std::move(e));
  }
  return events;
}

double LongestStillSeconds(std::span<const TimelineBout> bouts, double max_gap_s) {
  double best = 0.0;
  for (const StillRun& r : StillRuns(bouts, max_gap_s, [](const TimelineBout&) { return true; })) {
    best = std::max(best, r.end_s - r.start_s);
  }
  return best;
}

}  // namespace ambulo::motion::clinical

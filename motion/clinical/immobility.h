// Immobility: no posture change for too long (issue 7 point 2; thesis ch. 2 Table 2.1, where the
// patient-room scenario watches lying and sitting patients).
//
// Pressure-injury prevention asks that bed- or chair-bound patients change position about every
// two hours; the rule flags a run of one static posture (lying or sitting) that lasts at least
// `max_still_s` while the patient is in one of the watched contexts. The input is the activity
// timeline (runs of the classified activity, e.g. activity_bouts), so the rule works on whatever
// the activity classifier recognises: each activity maps to a posture (PostureOf), and the
// posture, not the activity name, must stay the same (sitting_straight -> sitting_slouch is no
// posture change; sitting -> standing is).
#pragma once

#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace ambulo::motion::clinical {

enum class Posture { kLying, kSitting, kStanding, kMoving, kUnknown };

// lying_down/sleeping -> lying; sitting_*/writing/typing/eating -> sitting; standing ->
// standing; walking_*/running/cycling/aerobic_exercise/fall -> moving; anything else -> unknown.
Posture PostureOf(std::string_view activity);
std::string_view PostureName(Posture posture);  // "lying" | "sitting" | ...

// One interval of the activity timeline. Times in s on a common timeline.
struct TimelineBout {
  double start_s = 0.0;
  double end_s = 0.0;
  std::string activity;
  std::string context;  // "" or "unknown" when not known
};

struct ImmobilityParams {
  double max_still_s = 7200.0;  // 2 h without a posture change
  // Contexts in which the rule applies; empty = everywhere. A bout outside them ends a run.
  std::vector<std::string> contexts = {"patient_room", "home"};
  // A hole in the timeline longer than this ends a run (nobody knows what happened there).
  double max_gap_s = 300.0;
};

struct ImmobilityEvent {
  double start_s = 0.0;     // first second of the still posture (evidence start)
  double end_s = 0.0;       // last second seen in that posture (evidence end)
  double alert_at_s = 0.0;  // start_s + max_still_s: when the rule fired
  Posture posture = Posture::kUnknown;
  std::string context;      // the context at the start of the run
  double still_s() const { return end_s - start_s; }
};

// Runs of one static posture (lying or sitting) lasting >= max_still_s. `bouts` must be sorted
// by start_s; overlapping bouts are treated as contiguous. Returns events in time order.
std::vector<ImmobilityEvent> DetectImmobility(std::span<const TimelineBout> bouts,
                                              const ImmobilityParams& params = ImmobilityParams());

// The longest run of one static posture in `bouts` (any context), in s; 0 if none.
double LongestStillSeconds(std::span<const TimelineBout> bouts, double max_gap_s = 300.0);

}  // namespace ambulo::motion::clinical

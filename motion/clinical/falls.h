// Fall detection from one body-worn IMU (issue 7 point 2; thesis ch. 5 §V names falls among the
// events a monitoring system must report).
//
// What is implemented is the classic threshold scheme "impact, then posture, then inactivity" of
// the body-worn accelerometer literature:
//  - Bourke, O'Brien, Lyons, "Evaluation of a threshold-based tri-axial accelerometer fall
//    detection algorithm", Gait & Posture 26(2):194-199, 2007: the peak of the acceleration
//    magnitude |a| (signal vector magnitude) above an upper fall threshold marks an impact;
//  - Kangas et al., "Comparison of low-complexity fall detection algorithms for body attached
//    accelerometers", Gait & Posture 28(2):285-291, 2008: an impact alone gives many false
//    alarms; combining it with the posture after the impact (here: the change of the gravity
//    direction in the sensor frame between before and after) and with inactivity after it
//    (here: a small spread of |a| in a window that starts after the body settled) keeps the
//    sensitivity and removes most false alarms. An optional free-fall phase (|a| well below 1 g
//    just before the impact) can be required as well.
// Thresholds default to values in the ranges those papers report for trunk/waist sensors; they
// are parameters, not claims of clinical validity. Works on any sensor location; trunk (chest,
// waist) and thigh sensors give the clearest posture change.
#pragma once

#include <vector>

#include "motion/core/session.h"
#include "motion/core/status.h"

namespace ambulo::motion::clinical {

struct FallParams {
  double impact_threshold_mps2 = 2.5 * kStandardGravity;  // |a| peak that counts as an impact
  bool require_free_fall = false;                         // also require a free-fall phase
  double free_fall_threshold_mps2 = 0.6 * kStandardGravity;
  double free_fall_lookback_s = 1.0;  // free fall must occur this long before the impact
  double pre_gap_s = 1.0;             // the "before" window ends this long before the impact
  double pre_window_s = 2.0;          // length of the "before" window
  double settle_s = 2.0;              // time after the impact before the "after" window
  double still_window_s = 5.0;        // length of the "after" window
  double still_std_mps2 = 0.4;        // max standard deviation of |a| in the "after" window
  double min_tilt_deg = 45.0;         // min change of the gravity direction before -> after
  double refractory_s = 30.0;         // impacts this soon after a detected fall are the same fall
  double min_coverage = 0.5;          // windows need this fraction of their nominal frames
};

struct FallEvent {
  double impact_s = 0.0;        // time of the |a| peak
  double start_s = 0.0;         // evidence interval: start of the "before" window ...
  double end_s = 0.0;           // ... to the end of the "after" window
  double peak_mps2 = 0.0;       // the |a| peak
  double tilt_deg = 0.0;        // gravity direction change
  double post_std_mps2 = 0.0;   // |a| spread after the fall
  bool free_fall = false;       // a free-fall phase preceded the impact
};

// Falls in one IMU stream, in time order. INVALID_ARGUMENT for inconsistent parameters or an
// IMU without a positive nominal rate. Streams shorter than the windows give no events.
StatusOr<std::vector<FallEvent>> DetectFalls(const ImuStream& imu,
                                             const FallParams& params = FallParams());

}  // namespace ambulo::motion::clinical

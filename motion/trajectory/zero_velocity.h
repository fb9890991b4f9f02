// Zero-velocity (stance) detection for foot- or limb-mounted IMUs (thesis ch. 1 §IV).
//
// Three detectors, each returning one flag per frame (1 = stationary):
//
// * kAccMagnitude — the thesis's / x-io Gait-Tracking rule: the sensor moves while the
//   gravity-free world-frame acceleration |q ⊗ a ⊗ q* − g·z| exceeds acc_threshold_m_s2
//   (default 3 m/s², x-io's value); each moving period is widened by margin_s on both sides
//   (default 0.1 s). Needs an orientation per frame.
// * kAngularRate — angular-rate energy: stationary while the mean of |ω|² over a centred window
//   of window_s stays below gyro_threshold_rad_s². Orientation-free.
// * kShoe — the SHOE / GLRT detector of Skog, Händel, Nilsson, Rantakokko, "Zero-velocity
//   detection — an algorithm evaluation", IEEE TBME 57(11), 2010, Eq. (13):
//     T_k = 1/W Σ_{window} ( |a_i − g·ā/|ā||² / σ_a² + |ω_i|² / σ_ω² )
//   stationary while T_k < shoe_threshold. Skog et al.'s values (σ_a = 0.01 m/s²,
//   σ_ω = 0.1°/s, γ = 3·10⁵ at W = 3) are for a tactical grade IMU; the defaults below are for
//   MEMS IMUs of wearable class and were chosen on the x-io walks (docs/evaluation-trajectory.md).
//
// All detectors also drop stationary runs shorter than min_stationary_s (a single quiet sample
// mid-swing is not a stance).
#pragma once

#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "motion/core/session.h"
#include "motion/core/status.h"

namespace ambulo::motion::trajectory {

enum class ZuptDetector { kAccMagnitude, kAngularRate, kShoe };
std::string_view ZuptDetectorName(ZuptDetector d);  // "acc", "gyro", "shoe"
StatusOr<ZuptDetector> ParseZuptDetector(std::string_view name);

struct ZuptParams {
  ZuptDetector detector = ZuptDetector::kShoe;
  // kAccMagnitude
  double acc_threshold_m_s2 = 3.0;
  double margin_s = 0.1;
  // kAngularRate
  double gyro_threshold_rad_s = 0.8;   // RMS rate over the window
  // kAngularRate and kShoe
  double window_s = 0.05;
  // kShoe
  double shoe_sigma_acc_m_s2 = 0.4;
  double shoe_sigma_gyro_rad_s = 0.15;
  double shoe_threshold = 6.0;
  // all
  double min_stationary_s = 0.05;
};

// Flags for a stream. `q` (sensor -> world, one per frame) is needed by kAccMagnitude only;
// pass an empty span otherwise. Errors: INVALID_ARGUMENT when q has the wrong length.
StatusOr<std::vector<std::uint8_t>> DetectStationary(const ImuStream& imu,
                                                     std::span<const Eigen::Quaterniond> q,
                                                     const ZuptParams& params);

// Removes stationary runs shorter than min_s (they become moving).
void DropShortRuns(std::span<const double> t, std::vector<std::uint8_t>& stationary,
                   double min_s);

}  // namespace ambulo::motion::trajectory

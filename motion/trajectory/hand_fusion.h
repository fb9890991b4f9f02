// Fusion of a wrist IMU with a Leap-style hand tracker (thesis chapter 5, issue 6 point 2).
//
// The pipeline of the thesis's Fig. 5.1, with each block its own function so that tests and the
// evaluation can look at it:
//
//   1. IMU trajectory: ZUPT dead reckoning (Reconstruct, default eskf-rts) in the z-up world
//      frame; its orientations also give the IMU's vertical acceleration.
//   2. Clock offset (EstimateClockOffset): the tracker has its own clock, t_imu = t_tracker +
//      offset. Three taps on the box at the start and at the end of a session are a strong
//      vertical-acceleration signature in both records: the IMU's gravity-free vertical
//      acceleration and the second derivative of the tracker's height (its "up" axis, from
//      session.json) are low-passed identically and cross-correlated (normalised) over
//      ±max_offset_s, for the first and the last signature_window_s of the tracker record; the
//      peak is refined by a parabola.
//   3. Interpolation (InterpolateTracker): linear interpolation of the irregular tracker frames
//      onto the IMU timestamps; the confidence of an interpolated frame is the smaller of its two
//      neighbours', and 0 across a gap longer than max_interp_gap_s or outside the record.
//   4. Rigid transform IMU world -> tracker (Register): Horn's / Umeyama's closed-form least
//      squares (Eigen::umeyama, no scale) on the training segment (three squares traced at the
//      start), over the frames whose tracker confidence exceeds the gate.
//   5. Fusion:
//      * kThesis ("thesis"): the complementary filter of Eq. 5.1/5.2,
//          CF(t) = α·IMU(t) + (1 − α)·Leap(t)  if the tracker confidence > 0.1   (5.1)
//          CF(t) = IMU(t)                        otherwise                        (5.2)
//        with α ∈ [0, 1] chosen by exhaustive search (step 0.01) minimising the mean squared
//        error on the training segment, against the ground-truth pattern when one is given
//        (the thesis: the square marked on the box) and otherwise against the tracker itself
//        smoothed over 0.1 s (a jitter-free stand-in; documented as such).
//      * kKalman ("kalman", the default): per tracker axis a [position, velocity, acceleration
//        bias] Kalman filter driven by the IMU's gravity-free acceleration rotated into the
//        tracker frame, with tracker positions as measurements whose standard deviation is
//        σ₀ / confidence (σ₀: sigma_tracker_m or the jitter estimated on the training segment,
//        whichever is larger; frames at or below the gate are not used), innovations beyond a
//        χ² gate rejected as glitches, and zero-velocity pseudo-measurements during the IMU's
//        stationary runs of at least zupt_min_run_s while the tracker is unusable; a
//        Rauch–Tung–Striebel pass smooths it (offline).
//
// All positions of a FusedTrajectory are in the tracker frame on the IMU clock (session-format.md:
// "in the tracker's frame when fusing"). Bad input gives a clear status: a tracker record that
// never overlaps the IMU (FAILED_PRECONDITION), no tap signature, too few confident tracker frames
// in the training segment, and everything Reconstruct rejects (gaps, no initial rest).
//
// Pure: no I/O, clocks or threads. Thread-safe (functions of their arguments only).
#pragma once

#include <cstdint>
#include <limits>
#include <span>
#include <string_view>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "motion/core/session.h"
#include "motion/core/status.h"
#include "motion/trajectory/dead_reckoning.h"

namespace ambulo::motion::trajectory {

enum class FusionMode { kThesis, kKalman };
std::string_view FusionModeName(FusionMode m);  // "thesis", "kalman"
StatusOr<FusionMode> ParseFusionMode(std::string_view name);

struct ClockSyncParams {
  double max_offset_s = 10.0;         // the offset is searched in [−max, +max]
  double signature_window_s = 8.0;    // tap signature: first / last seconds of the tracker record
  double grid_rate_hz = 200.0;        // common resampling grid of the correlation
  double smoothing_s = 0.08;          // width of each of the two box filters (≈ 6 Hz low-pass)
  double min_correlation = 0.5;       // a window's normalised peak must reach this
  double max_disagreement_s = 0.05;   // start and end estimates farther apart: keep the better
};

struct ClockSync {
  double offset_s = 0.0;              // t_imu = t_tracker + offset_s
  double start_offset_s = std::numeric_limits<double>::quiet_NaN();
  double end_offset_s = std::numeric_limits<double>::quiet_NaN();
  double start_correlation = 0.0;     // normalised peak, [-1, 1]
  double end_correlation = 0.0;
  bool estimated = true;              // false when a fixed offset was given
};

// Tracker frames on the IMU timeline.
struct TrackerOnImu {
  std::vector<Eigen::Vector3d> position_m;  // tracker frame; meaningless where confidence is 0
  std::vector<float> confidence;            // [0, 1]
};

struct Registration {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();  // x_tracker = R x_world + t
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  double residual_rms_m = 0.0;   // over the pairs used
  std::size_t pairs = 0;
  Eigen::Vector3d Apply(const Eigen::Vector3d& x) const { return rotation * x + translation; }
};

struct KalmanFusionParams {
  double sigma_tracker_m = 0.002;       // position noise of a frame with confidence 1 (floor)
  // Also estimate that noise from the training segment (robust MAD of the confidence-scaled
  // residuals against the neighbouring frames within ±0.05 s) and use the larger of the two.
  bool estimate_tracker_noise = true;
  double acc_noise_m_s2_sqrt_hz = 0.05; // IMU acceleration noise incl. attitude errors
  double bias_walk_m_s2_sqrt_s = 0.02;  // random walk of the acceleration bias
  double init_bias_sigma_m_s2 = 0.2;
  double zupt_sigma_m_s = 0.01;
  bool zupt_when_tracked = false;       // ZUPT also on frames with a usable tracker position
  // Only stationary runs at least this long are used: a slow stroke's constant-velocity middle
  // can look like rest to the IMU for a fraction of a second, a real rest lasts longer.
  double zupt_min_run_s = 1.0;
  double glitch_chi2 = 16.27;           // 3-dof χ² at 0.999: larger innovations are rejected
};

// ZUPT dead reckoning tuned for a wrist tracing shapes (the foot defaults of ZuptParams see a
// slow stroke's constant-velocity middle as rest): SHOE with σ_a = 0.1 m/s², σ_ω = 0.02 rad/s
// over 0.2 s, γ = 6. Chosen on the simulator (docs/evaluation-trajectory.md); a pure translation
// at constant velocity stays undetectable by any IMU-only detector.
ReconstructOptions WristReconstructOptions();

struct FusionOptions {
  FusionMode mode = FusionMode::kKalman;
  ReconstructOptions imu = WristReconstructOptions();  // the IMU-only reconstruction (step 1)
  Eigen::Vector3d tracker_up = Eigen::Vector3d::UnitY();  // session.json hand_tracker.up
  ClockSyncParams sync;
  bool fixed_offset = false;            // use fixed_offset_s instead of estimating it
  double fixed_offset_s = 0.0;
  double max_interp_gap_s = 0.25;
  double confidence_gate = 0.1;         // usable tracker frames have confidence > gate (thesis)
  // Training segment on the IMU clock; NaN = the first default_training_s of the IMU record.
  double training_start_s = std::numeric_limits<double>::quiet_NaN();
  double training_end_s = std::numeric_limits<double>::quiet_NaN();
  double default_training_s = 30.0;
  std::size_t min_training_pairs = 50;
  // Ground-truth pattern of the training segment (closed polygon, tracker frame), for the α
  // search of kThesis; empty = smoothed tracker as the reference.
  std::vector<Eigen::Vector3d> training_pattern;
  double alpha_step = 0.01;
  double fixed_alpha = -1.0;            // in [0, 1]: skip the search
  KalmanFusionParams kalman;
};

struct FusedTrajectory {
  FusionMode mode = FusionMode::kKalman;
  Trajectory imu;                            // IMU-only, z-up world frame (step 1)
  ClockSync sync;
  Registration registration;
  TrackerOnImu tracker;                      // step 3
  std::vector<double> t;                     // = imu.t
  std::vector<Eigen::Vector3d> imu_in_tracker_m;  // registered IMU-only path
  std::vector<Eigen::Vector3d> position_m;   // fused, tracker frame
  std::vector<Eigen::Vector3d> velocity_m_s;
  double alpha = 0.0;                        // kThesis
  double usable_fraction = 0.0;              // frames with confidence > gate
  std::size_t rejected_glitches = 0;         // kKalman
  double tracker_sigma_m = 0.0;              // kKalman: the noise used (confidence 1)
  Eigen::Vector3d final_position_m = Eigen::Vector3d::Zero();
  double distance_m = 0.0;
};

// Step 2. `vertical_acc` is the IMU's gravity-free vertical acceleration (m/s², world z) per IMU
// frame. FAILED_PRECONDITION when the records cannot overlap within ±max_offset_s or no window
// shows the signature.
StatusOr<ClockSync> EstimateClockOffset(std::span<const double> imu_t,
                                        std::span<const double> vertical_acc,
                                        std::span<const HandSample> hand,
                                        const Eigen::Vector3d& tracker_up,
                                        const ClockSyncParams& params, double confidence_gate);

// Step 3.
TrackerOnImu InterpolateTracker(std::span<const HandSample> hand, double offset_s,
                                std::span<const double> imu_t, double max_gap_s);

// Step 4 over the frames in [start_s, end_s] with confidence > gate.
StatusOr<Registration> Register(std::span<const double> t,
                                std::span<const Eigen::Vector3d> world_m,
                                const TrackerOnImu& tracker, double start_s, double end_s,
                                double confidence_gate, std::size_t min_pairs);

// The whole pipeline.
StatusOr<FusedTrajectory> FuseHand(const ImuStream& imu, std::span<const HandSample> hand,
                                   const FusionOptions& options = {});

// Tracker alone on the IMU timeline: frames at or below the gate are filled by linear
// interpolation between usable neighbours (held at the ends). The "Leap" column of Table 5.1.
std::vector<Eigen::Vector3d> TrackerOnly(const TrackerOnImu& tracker, double confidence_gate);

// Distance (m) from p to the closed polygon `pattern` (its edges as segments).
double DistanceToPattern(const Eigen::Vector3d& p, std::span<const Eigen::Vector3d> pattern);

// The thesis's ground-truth shapes on the box top, in the tracker frame: centred on the tracker's
// up axis at `height_m` along `up`, side `side_m`, edges along the tracker's x axis (projected).
// A square (4 corners) or an equilateral triangle (3 corners).
std::vector<Eigen::Vector3d> SquarePattern(double side_m, double height_m,
                                           const Eigen::Vector3d& up);
std::vector<Eigen::Vector3d> TrianglePattern(double side_m, double height_m,
                                             const Eigen::Vector3d& up);

}  // namespace ambulo::motion::trajectory

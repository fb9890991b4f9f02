// Opportunistic IMU-to-segment orientation calibration from a camera skeleton (thesis ch. 4).
//
// A camera (Kinect-style skeleton.csv) tracks the joint the sensor is worn on. Its position is
// smoothed (Holt by default, thesis Eq. 4.1–4.3 with the (1 − β) trend decay) and differentiated
// twice; gravity along camera.up is added, and the result is rotated into the frame the sensor
// *should* have through the joint orientation and the nominal mounting quaternion:
//   r = (q_joint ⊗ q_mount)* ⊗ (p̈ + g·up) ⊗ (q_joint ⊗ q_mount).
// The IMU's accelerometer m is averaged with the triangle kernel of the second difference (half-width
// one camera interval) and passed through the same
// smoother, so both signals see the same filter (the smoother and differentiation are linear and
// time-invariant, so they commute) and the smoother's lag cancels. A cherry-picking filter keeps
// frames where the joint is tracked (for a wrist also the thumb tracked and the hand open) and
// |r|, |m| < 15 m/s²; good frames are cut into 2 s buffers. The calibration q solves r ≈ q m q*:
//
//  - `wahba` (default): per buffer, Wahba's problem by SVD (Markley 1988); buffers whose measured
//    directions do not span two independent directions are refused; buffers are combined with the
//    Markley et al. 2007 quaternion average after hemisphere alignment. The camera–IMU time
//    offset is found first by cross-correlating the rotation-invariant norms |r|, |m| and the
//    angular speeds of the camera joint and the gyroscope.
//  - `thesis`: the first full buffer, per-sample axis–angle rotation from m to r (cross product,
//    arccos of the dot product), quaternions averaged component-wise. No time-offset search; it
//    cannot see rotation about the acceleration direction and is kept for comparison.
//
// The result follows session-format.md: v_correct = q ⊗ v_measured ⊗ q*.
#pragma once

#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Geometry>

#include "motion/core/session.h"
#include "motion/core/status.h"
#include "motion/signal/smoothing.h"

namespace ambulo::motion::calibration {

enum class Estimator { kWahba, kThesis };
std::string_view EstimatorName(Estimator e);  // "wahba", "thesis"
StatusOr<Estimator> ParseEstimator(std::string_view name);

struct CalibrationParams {
  Estimator estimator = Estimator::kWahba;
  // Nominal mounting: the correct sensor frame -> the joint frame (default identity).
  Eigen::Quaterniond mount = Eigen::Quaterniond::Identity();
  // Smoothing of the camera position/orientation and (the same filter) of the IMU signals.
  signal::SmoothingParams smoothing{.method = signal::SmoothingMethod::kHolt,
                                    .holt_alpha = 0.35,
                                    .holt_beta = 0.53};
  double buffer_s = 2.0;          // length of one buffer of good frames (thesis: 2 s)
  double max_acc_mps2 = 15.0;     // cherry-picking bound on |r| and |m| (thesis: 15 m/s²)
  int warmup_frames = 8;          // dropped at the start of each tracked run (smoother settling)
  double max_gap_factor = 2.5;    // a camera gap > factor × median interval starts a new run
  std::optional<bool> wrist_rules;  // thumb tracked + hand open; default: on for Wrist*/Hand*
  // Time offset: IMU time = camera time + offset. If `time_offset_s` is set it is used as is;
  // otherwise `wahba` searches [−max, +max] and `thesis` uses 0.
  std::optional<double> time_offset_s;
  double max_time_offset_s = 0.5;
  double time_offset_step_s = 0.002;
  // Excitation: the second-largest eigenvalue of the scatter (1/N) Σ u uᵀ of the unit measured
  // directions u of a buffer (0 = one direction only, 0.5 = a full plane). Wahba refuses buffers
  // below it.
  double min_excitation = 0.01;
  // wahba: re-filter the accelerometer in the camera frame with the current estimate and solve
  // again (see calibration.cc, MeasureInCameraFrame); 0 disables.
  int refine_passes = 1;
  int max_buffers = 0;  // wahba: 0 = every full buffer; thesis always uses the first one
  double poor_fit_residual_deg = 30.0;  // residual above which the verdict is "poor_fit"
  double gravity_mps2 = kStandardGravity;
};

struct CalibrationResult {
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();  // v_correct = q ⊗ v_measured ⊗ q*
  double angle_deg = 0.0;     // rotation angle of q
  double residual_deg = 0.0;  // RMS angle between r and q m q* over the frames used
  int frames_used = 0;
  int buffers_used = 0;
  int buffers_refused = 0;     // not excited enough (wahba)
  double excitation = 0.0;     // median over the buffers used
  double time_offset_s = 0.0;  // IMU time = camera time + offset
  double offset_score = 0.0;   // correlation at the chosen offset (NaN-free; 0 when not searched)
  // Frame accounting of the cherry-picking filter.
  int camera_frames = 0;       // frames with the joint present
  int rejected_tracking = 0;   // joint (or thumb/hand) not usable, or smoother warm-up
  int rejected_no_imu = 0;     // no IMU data at that time
  int rejected_acc = 0;        // |r| or |m| above the bound
  std::string verdict = "ok";  // "ok" or "poor_fit"
};

// Wahba's problem: the rotation q minimizing Σ w_i |r_i − q m_i q*|² (SVD of B = Σ w r mᵀ with
// the det correction). Needs ≥ 2 pairs of non-zero vectors.
StatusOr<Eigen::Quaterniond> SolveWahba(std::span<const Eigen::Vector3d> reference,
                                        std::span<const Eigen::Vector3d> measured,
                                        std::span<const double> weights = {});
// The thesis estimator: mean of the per-pair minimal rotations from m_i to r_i, normalized.
StatusOr<Eigen::Quaterniond> ThesisAverage(std::span<const Eigen::Vector3d> reference,
                                           std::span<const Eigen::Vector3d> measured);
// Second-largest eigenvalue of the direction scatter (see CalibrationParams::min_excitation).
double Excitation(std::span<const Eigen::Vector3d> v);
// RMS angle (deg) between r_i and q m_i q*.
double ResidualDeg(const Eigen::Quaterniond& q, std::span<const Eigen::Vector3d> reference,
                   std::span<const Eigen::Vector3d> measured);

// The estimation stage alone, on already paired good frames (time-ordered), cut into buffers of
// `buffer_frames`. Fails with FAILED_PRECONDITION when fewer than one buffer is available or (wahba)
// no buffer is excited. Leaves the frame accounting fields at 0.
StatusOr<CalibrationResult> EstimateFromPairs(std::span<const Eigen::Vector3d> reference,
                                              std::span<const Eigen::Vector3d> measured,
                                              int buffer_frames, const CalibrationParams& params);

// The full pipeline on a session: IMU `sensor_id` against skeleton joint `joint`.
// Errors: INVALID_ARGUMENT (unknown sensor or joint name, non-unit mount or joint quaternion, bad
// parameters), NOT_FOUND (joint absent from skeleton.csv), FAILED_PRECONDITION (joint never
// tracked, no camera/IMU time overlap, too few good frames, not excited).
StatusOr<CalibrationResult> Calibrate(const Session& session, std::string_view sensor_id,
                                      std::string_view joint, const CalibrationParams& params);

// INVALID_ARGUMENT unless |‖q‖ − 1| ≤ 1e-3 and finite; `what` names it in the message.
Status CheckUnitQuaternion(const Eigen::Quaterniond& q, std::string_view what);

// Applies a calibration to an IMU stream: acc, gyro and (if present) mag become q v q*; the
// device quaternion columns (sensor -> reference) become q_dev ⊗ q*, the orientation of the
// corrected sensor frame. Fails on a non-unit q.
StatusOr<ImuStream> Rectify(const ImuStream& imu, const Eigen::Quaterniond& q);

}  // namespace ambulo::motion::calibration

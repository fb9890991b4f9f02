// Attitude estimation from a 6-axis or 9-axis IMU.
//
// Two estimators share the Params -> State -> Update -> Outputs shape (style.md):
//
// * GyroIntegrator: the thesis's strapdown mode (chapter 1 §IV). The first sample sets tilt from
//   the accelerometer (and heading from the magnetometer when given); after that the gyroscope
//   alone is integrated, so the estimate drifts without bound.
//
// * AttitudeFilter: the default. Our own implementation of the ideas of Laidig & Seel,
//   "VQF: Highly accurate IMU orientation estimation with bias estimation and magnetic
//   disturbance rejection", Information Fusion 91 (2023), doi:10.1016/j.inffus.2022.10.014:
//   1. the gyroscope is integrated into an almost-inertial frame I;
//   2. the accelerometer, rotated into I, is low-pass filtered there (2nd-order Butterworth,
//      time constant tau_acc_s), so that linear accelerations average out while the gravity
//      direction in I only moves with the slow gyro drift; the inclination correction rotates
//      that filtered direction onto +z;
//   3. the heading is corrected from the horizontal magnetometer direction with a first-order
//      filter (tau_mag_s) once the 6-axis estimate has the right tilt;
//   4. the gyroscope bias is a 3-state Kalman filter: at rest (gyro and accelerometer close to
//      their low-pass values for rest_min_duration_s) it is measured directly by the low-pass
//      gyroscope; in motion the horizontal part is measured from the inclination correction
//      rate;
//   5. magnetic disturbances are detected from the norm and dip angle of the field compared
//      with a reference; disturbed samples are not used. A new homogeneous field is accepted as
//      the reference once it has stayed consistent while the sensor rotated.
//
// World frame: z up. With a magnetometer x points east and y north (ENU); without one, the
// heading is the arbitrary heading of the first sample. All quantities are SI: rad/s, m/s²,
// any consistent unit for the magnetic field (µT in sessions), s.
//
// Thread safety: an instance is a value; use one per stream.
#pragma once

#include <numbers>
#include <optional>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace ambulo::motion::orientation {

inline constexpr double kDegToRad = std::numbers::pi / 180.0;

// Second-order Butterworth low-pass with a time constant, re-discretised when the sample period
// changes. During the first tau seconds it outputs the running mean of its input, which gives a
// fast and unbiased start (VQF's initialisation idea).
template <int N>
struct LowPassState {
  using Vec = Eigen::Matrix<double, N, 1>;
  Vec s1 = Vec::Zero();   // direct form II transposed states
  Vec s2 = Vec::Zero();
  Vec mean = Vec::Zero();  // running mean during the start phase
  double start_time_s = 0.0;
  int start_count = 0;
  bool running = false;  // false while averaging
};

struct AttitudeFilterParams {
  // Time constant of the accelerometer low-pass in the almost-inertial frame (s). Larger: more
  // robust to linear acceleration, slower tilt correction of gyro errors.
  double tau_acc_s = 3.0;
  // Time constant of the magnetometer heading correction (s). VQF uses 9 s; our first-order
  // heading filter does better with a longer one on BROAD (docs/evaluation-trajectory.md).
  double tau_mag_s = 16.0;

  // Gyroscope bias estimation.
  bool bias_estimation = true;
  bool motion_bias_estimation = false;  // horizontal bias from the inclination correction (see
                                       // docs/evaluation-trajectory.md: off by default)
  double bias_sigma_init_rad_s = 0.5 * kDegToRad;  // prior standard deviation
  double bias_forgetting_time_s = 100.0;    // the prior variance is regained after this long
  double bias_clip_rad_s = 2.0 * kDegToRad; // |bias| per axis never exceeds this
  double bias_sigma_rest_rad_s = 0.03 * kDegToRad;    // noise of a rest measurement
  double bias_sigma_motion_rad_s = 0.1 * kDegToRad;   // noise of a motion measurement

  // Rest detection: |gyr - lp(gyr)| and |acc - lp(acc)| below thresholds for a while.
  double rest_filter_tau_s = 0.5;
  double rest_threshold_gyro_rad_s = 2.0 * kDegToRad;
  double rest_threshold_acc_m_s2 = 0.5;
  double rest_min_duration_s = 1.5;

  // Magnetic disturbance rejection.
  bool mag_disturbance_rejection = true;
  double mag_current_tau_s = 0.05;          // smoothing of the current norm and dip
  double mag_norm_threshold = 0.1;          // relative deviation of the norm from the reference
  double mag_dip_threshold_rad = 10.0 * kDegToRad;
  double mag_ref_tau_s = 20.0;              // slow adaptation of the reference when undisturbed
  double mag_new_field_min_s = 20.0;        // a consistent new field is accepted after this long
  double mag_new_field_min_rotation_rad = 2.0;  // ... and this much rotation
  double mag_reject_factor = 2.0;           // faster heading correction after a disturbance
};

// Everything that evolves; copyable so a stateless service can persist it between batches.
struct AttitudeFilterState {
  bool initialised = false;
  Eigen::Quaterniond q_gyr = Eigen::Quaterniond::Identity();  // sensor -> I
  Eigen::Quaterniond q_acc = Eigen::Quaterniond::Identity();  // I -> E' (inclination)
  double heading_rad = 0.0;                                   // E' -> E about z
  LowPassState<3> acc_lp;        // acceleration in I
  // Gyro bias Kalman filter (sensor frame).
  Eigen::Vector3d bias = Eigen::Vector3d::Zero();
  Eigen::Matrix3d bias_cov = Eigen::Matrix3d::Zero();
  LowPassState<8> motion_bias_lp;  // rows of R(q_6d) (x, y) and the correction rate
  Eigen::Vector3d last_correction_rate = Eigen::Vector3d::Zero();
  // Rest detection.
  LowPassState<3> rest_gyr_lp;
  LowPassState<3> rest_acc_lp;
  Eigen::Vector3d rest_gyr_lp_value = Eigen::Vector3d::Zero();  // last output of rest_gyr_lp
  double rest_time_s = 0.0;
  bool rest = false;
  // Magnetometer.
  bool mag_initialised = false;
  int mag_start_count = 0;
  double mag_norm = 0.0;      // smoothed current values
  double mag_dip = 0.0;
  bool mag_ref_valid = false;
  double mag_ref_norm = 0.0;
  double mag_ref_dip = 0.0;
  double mag_candidate_norm = 0.0;
  double mag_candidate_dip = 0.0;
  double mag_candidate_time_s = 0.0;
  double mag_candidate_rotation_rad = 0.0;
  double mag_reject_time_s = 0.0;   // time spent disturbed, consumed by faster correction after
  bool mag_disturbed = false;
};

class AttitudeFilter {
 public:
  explicit AttitudeFilter(const AttitudeFilterParams& params = {});

  // One sample: gyr in rad/s, acc in m/s², mag (optional) in any fixed unit, dt > 0 the time
  // since the previous sample in s (ignored for the first sample).
  void Update(const Eigen::Vector3d& gyr, const Eigen::Vector3d& acc,
              const std::optional<Eigen::Vector3d>& mag, double dt);

  // Sensor -> world orientation including the heading correction.
  Eigen::Quaterniond Quaternion() const;
  // Sensor -> E' (tilt corrected, heading of the gyroscope).
  Eigen::Quaterniond Quaternion6D() const;
  Eigen::Vector3d bias() const { return state_.bias; }
  // Standard deviation of the bias estimate (rad/s), the largest over the axes.
  double BiasSigma() const;
  bool rest() const { return state_.rest; }
  bool mag_disturbed() const { return state_.mag_disturbed; }

  const AttitudeFilterParams& params() const { return params_; }
  const AttitudeFilterState& state() const { return state_; }
  void set_state(const AttitudeFilterState& s) { state_ = s; }

 private:
  void Initialise(const Eigen::Vector3d& acc, const std::optional<Eigen::Vector3d>& mag);
  void UpdateRest(const Eigen::Vector3d& gyr, const Eigen::Vector3d& acc, double dt);
  void UpdateMag(const Eigen::Vector3d& mag, const Eigen::Vector3d& gyr, double dt);

  AttitudeFilterParams params_;
  AttitudeFilterState state_;
};

struct GyroIntegratorParams {
  bool initial_tilt_from_acc = true;  // otherwise start at identity
};

class GyroIntegrator {
 public:
  explicit GyroIntegrator(const GyroIntegratorParams& params = {}) : params_(params) {}
  void Update(const Eigen::Vector3d& gyr, const Eigen::Vector3d& acc,
              const std::optional<Eigen::Vector3d>& mag, double dt);
  Eigen::Quaterniond Quaternion() const { return q_; }
  void set_quaternion(const Eigen::Quaterniond& q) { q_ = q; initialised_ = true; }

 private:
  GyroIntegratorParams params_;
  Eigen::Quaterniond q_ = Eigen::Quaterniond::Identity();
  bool initialised_ = false;
};

// Orientation (sensor -> world, z up; x east when mag is given) of a sensor at rest measuring
// specific force `acc` and field `mag`. Without mag the heading is zero (sensor x in the x-z
// plane).
Eigen::Quaterniond QuatFromAccMag(const Eigen::Vector3d& acc,
                                  const std::optional<Eigen::Vector3d>& mag);

}  // namespace ambulo::motion::orientation

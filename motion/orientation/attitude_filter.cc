#include "motion/orientation/attitude_filter.h"

#include <algorithm>
#include <cmath>

#include "motion/orientation/quaternion.h"

namespace ambulo::motion::orientation {
namespace {

// One step of LowPassState: running mean for the first `tau` seconds, then a 2nd-order
// Butterworth with cut-off f_c = √2 / (2π τ), discretised with the bilinear transform.
template <int N>
Eigen::Matrix<double, N, 1> LowPass(LowPassState<N>& s, const Eigen::Matrix<double, N, 1>& x,
                                    double dt, double tau) {
  const double fc = std::numbers::sqrt2 / (2.0 * std::numbers::pi * tau);
  // Keep the prewarped frequency below Nyquist even for absurd dt.
  const double k = std::tan(std::numbers::pi * std::min(fc * dt, 0.45));
  const double norm = 1.0 / (1.0 + std::numbers::sqrt2 * k + k * k);
  const double b0 = k * k * norm;
  const double b1 = 2.0 * b0;
  const double b2 = b0;
  const double a1 = 2.0 * (k * k - 1.0) * norm;
  const double a2 = (1.0 - std::numbers::sqrt2 * k + k * k) * norm;
  if (!s.running) {
    ++s.start_count;
    s.mean += (x - s.mean) / static_cast<double>(s.start_count);
    s.start_time_s += dt;
    if (s.start_time_s >= tau) {
      s.running = true;
      s.s1 = (1.0 - b0) * s.mean;
      s.s2 = (b2 - a2) * s.mean;
    }
    return s.mean;
  }
  const Eigen::Matrix<double, N, 1> y = b0 * x + s.s1;
  s.s1 = b1 * x - a1 * y + s.s2;
  s.s2 = b2 * x - a2 * y;
  return y;
}

double Gain(double dt, double tau) { return 1.0 - std::exp(-dt / tau); }

}  // namespace

Eigen::Quaterniond QuatFromAccMag(const Eigen::Vector3d& acc,
                                  const std::optional<Eigen::Vector3d>& mag) {
  const Eigen::Vector3d up = acc.normalized();
  Eigen::Vector3d x_world;  // world x axis in sensor coordinates
  if (mag && mag->cross(up).norm() > 1e-9 * mag->norm()) {
    x_world = mag->cross(up).normalized();  // north × up = east
  } else {
    Eigen::Vector3d candidate = Eigen::Vector3d::UnitX();
    if (std::abs(up.x()) > 0.9) candidate = Eigen::Vector3d::UnitY();
    x_world = (candidate - candidate.dot(up) * up).normalized();
  }
  const Eigen::Vector3d y_world = up.cross(x_world);
  Eigen::Matrix3d r;  // sensor -> world: rows are the world axes in sensor coordinates
  r.row(0) = x_world.transpose();
  r.row(1) = y_world.transpose();
  r.row(2) = up.transpose();
  return Eigen::Quaterniond(r).normalized();
}

AttitudeFilter::AttitudeFilter(const AttitudeFilterParams& params) : params_(params) {}

Eigen::Quaterniond AttitudeFilter::Quaternion6D() const {
  return (state_.q_acc * state_.q_gyr).normalized();
}

Eigen::Quaterniond AttitudeFilter::Quaternion() const {
  return (QuatAboutZ(state_.heading_rad) * Quaternion6D()).normalized();
}

double AttitudeFilter::BiasSigma() const {
  return std::sqrt(std::max(0.0, state_.bias_cov.diagonal().maxCoeff()));
}

void AttitudeFilter::Initialise(const Eigen::Vector3d& acc,
                                const std::optional<Eigen::Vector3d>& mag) {
  (void)mag;
  state_ = AttitudeFilterState{};
  state_.initialised = true;
  state_.q_gyr = Eigen::Quaterniond::Identity();
  state_.q_acc = acc.norm() > 1e-9
                     ? Eigen::Quaterniond::FromTwoVectors(acc, Eigen::Vector3d::UnitZ())
                     : Eigen::Quaterniond::Identity();
  const double s0 = params_.bias_sigma_init_rad_s;
  state_.bias_cov = Eigen::Matrix3d::Identity() * s0 * s0;
}

void AttitudeFilter::Update(const Eigen::Vector3d& gyr, const Eigen::Vector3d& acc,
                            const std::optional<Eigen::Vector3d>& mag, double dt) {
  if (!state_.initialised) {
    Initialise(acc, mag);
    dt = 0.0;
  }
  AttitudeFilterState& s = state_;
  const AttitudeFilterParams& p = params_;

  // 1. Strapdown integration of the bias-corrected rate.
  const Eigen::Vector3d omega = gyr - s.bias;
  if (dt > 0) s.q_gyr = IntegrateBodyRate(s.q_gyr, omega, dt);

  // 2. Accelerometer in I, low-pass filtered, and the inclination correction.
  Eigen::Vector3d correction_rate = Eigen::Vector3d::Zero();
  if (dt > 0 || s.acc_lp.start_count == 0) {
    const Eigen::Vector3d acc_i = s.q_gyr * acc;
    const Eigen::Vector3d acc_i_lp = LowPass(s.acc_lp, acc_i, std::max(dt, 1e-6), p.tau_acc_s);
    if (acc_i_lp.norm() > 1e-9) {
      const Eigen::Vector3d acc_e = (s.q_acc * acc_i_lp).normalized();
      const Eigen::Quaterniond q_c =
          Eigen::Quaterniond::FromTwoVectors(acc_e, Eigen::Vector3d::UnitZ());
      s.q_acc = (q_c * s.q_acc).normalized();
      if (dt > 0) correction_rate = RotationVectorFromQuat(q_c) / dt;
    }
  }
  s.last_correction_rate = correction_rate;

  if (dt <= 0) {
    if (mag) UpdateMag(*mag, gyr, 0.0);
    return;
  }

  // 3. Gyroscope bias (Kalman filter in the sensor frame).
  if (p.bias_estimation) {
    const double s0 = p.bias_sigma_init_rad_s;
    const double q_rate = s0 * s0 / p.bias_forgetting_time_s;  // variance per second
    s.bias_cov += Eigen::Matrix3d::Identity() * q_rate * dt;
    // Noise of one measurement chosen so that the converged standard deviation is the given
    // sigma: with process noise q·dt per step and noise r, P_ss ≈ sqrt(q·dt·r).
    auto meas_var = [&](double sigma) { return sigma * sigma * sigma * sigma / (q_rate * dt); };
    UpdateRest(gyr, acc, dt);
    // Motion measurement: the inclination correction rate is -P_h·R·(b_true - b) filtered by
    // the accelerometer low-pass, so R and R·b go through the same filter to match it. The
    // filter keeps running at rest.
    Eigen::Matrix<double, 8, 1> m;
    const Eigen::Matrix3d r = Quaternion6D().toRotationMatrix();
    const Eigen::Vector3d rb = r * s.bias;
    m << r(0, 0), r(0, 1), r(0, 2), r(1, 0), r(1, 1), r(1, 2), rb.x(), rb.y();
    Eigen::Matrix<double, 8, 1> m_lp = LowPass(s.motion_bias_lp, m, dt, p.tau_acc_s);
    m_lp(6) -= correction_rate.x();
    m_lp(7) -= correction_rate.y();
    if (s.rest) {
      const Eigen::Matrix3d rm = Eigen::Matrix3d::Identity() * meas_var(p.bias_sigma_rest_rad_s);
      const Eigen::Matrix3d k = s.bias_cov * (s.bias_cov + rm).inverse();
      s.bias += k * (s.rest_gyr_lp_value - s.bias);
      s.bias_cov = (Eigen::Matrix3d::Identity() - k) * s.bias_cov;
    } else if (p.motion_bias_estimation && s.motion_bias_lp.running) {
      Eigen::Matrix<double, 2, 3> h;
      h << m_lp(0), m_lp(1), m_lp(2), m_lp(3), m_lp(4), m_lp(5);
      const Eigen::Vector2d z(m_lp(6), m_lp(7));
      const Eigen::Matrix2d sm = h * s.bias_cov * h.transpose() +
                                 Eigen::Matrix2d::Identity() * meas_var(p.bias_sigma_motion_rad_s);
      const Eigen::Matrix<double, 3, 2> k = s.bias_cov * h.transpose() * sm.inverse();
      s.bias += k * (z - h * s.bias);
      s.bias_cov = (Eigen::Matrix3d::Identity() - k * h) * s.bias_cov;
    }
    s.bias_cov = 0.5 * (s.bias_cov + s.bias_cov.transpose()).eval();
    for (int i = 0; i < 3; ++i) {
      s.bias(i) = std::clamp(s.bias(i), -p.bias_clip_rad_s, p.bias_clip_rad_s);
      if (s.bias_cov(i, i) > s0 * s0) s.bias_cov(i, i) = s0 * s0;
    }
  }

  // 4. Heading from the magnetometer.
  if (mag) UpdateMag(*mag, gyr, dt);
}

void AttitudeFilter::UpdateRest(const Eigen::Vector3d& gyr, const Eigen::Vector3d& acc,
                                double dt) {
  AttitudeFilterState& s = state_;
  const AttitudeFilterParams& p = params_;
  s.rest_gyr_lp_value = LowPass(s.rest_gyr_lp, gyr, dt, p.rest_filter_tau_s);
  const Eigen::Vector3d acc_lp = LowPass(s.rest_acc_lp, acc, dt, p.rest_filter_tau_s);
  const bool quiet = (gyr - s.rest_gyr_lp_value).norm() < p.rest_threshold_gyro_rad_s &&
                     (acc - acc_lp).norm() < p.rest_threshold_acc_m_s2 &&
                     s.rest_gyr_lp_value.norm() < 1.5 * p.bias_clip_rad_s;
  if (quiet) {
    s.rest_time_s += dt;
  } else {
    s.rest_time_s = 0.0;
  }
  s.rest = s.rest_time_s >= p.rest_min_duration_s;
}

void AttitudeFilter::UpdateMag(const Eigen::Vector3d& mag, const Eigen::Vector3d& gyr,
                               double dt) {
  AttitudeFilterState& s = state_;
  const AttitudeFilterParams& p = params_;
  const Eigen::Vector3d m_e = Quaternion6D() * mag;
  const double norm = m_e.norm();
  if (!(norm > 1e-9)) return;
  const double dip = std::asin(std::clamp(-m_e.z() / norm, -1.0, 1.0));
  if (!s.mag_initialised) {
    s.mag_initialised = true;
    s.mag_norm = norm;
    s.mag_dip = dip;
  } else {
    const double k = Gain(dt, p.mag_current_tau_s);
    s.mag_norm += k * (norm - s.mag_norm);
    s.mag_dip += k * (dip - s.mag_dip);
  }

  bool use = true;
  bool just_accepted = false;
  if (p.mag_disturbance_rejection) {
    if (!s.mag_ref_valid) {
      s.mag_ref_valid = true;
      s.mag_ref_norm = s.mag_norm;
      s.mag_ref_dip = s.mag_dip;
    }
    const bool undisturbed =
        std::abs(s.mag_norm - s.mag_ref_norm) < p.mag_norm_threshold * s.mag_ref_norm &&
        std::abs(s.mag_dip - s.mag_ref_dip) < p.mag_dip_threshold_rad;
    if (undisturbed) {
      const double k = Gain(dt, p.mag_ref_tau_s);
      s.mag_ref_norm += k * (s.mag_norm - s.mag_ref_norm);
      s.mag_ref_dip += k * (s.mag_dip - s.mag_ref_dip);
      s.mag_candidate_norm = s.mag_norm;
      s.mag_candidate_dip = s.mag_dip;
      s.mag_candidate_time_s = 0.0;
      s.mag_candidate_rotation_rad = 0.0;
    } else {
      const bool consistent =
          std::abs(s.mag_norm - s.mag_candidate_norm) <
              p.mag_norm_threshold * s.mag_candidate_norm &&
          std::abs(s.mag_dip - s.mag_candidate_dip) < p.mag_dip_threshold_rad;
      if (consistent) {
        const double k = Gain(dt, p.mag_ref_tau_s);
        s.mag_candidate_norm += k * (s.mag_norm - s.mag_candidate_norm);
        s.mag_candidate_dip += k * (s.mag_dip - s.mag_candidate_dip);
        s.mag_candidate_time_s += dt;
        s.mag_candidate_rotation_rad += (gyr - s.bias).norm() * dt;
      } else {
        s.mag_candidate_norm = s.mag_norm;
        s.mag_candidate_dip = s.mag_dip;
        s.mag_candidate_time_s = 0.0;
        s.mag_candidate_rotation_rad = 0.0;
      }
      if (s.mag_candidate_time_s >= p.mag_new_field_min_s &&
          s.mag_candidate_rotation_rad >= p.mag_new_field_min_rotation_rad) {
        s.mag_ref_norm = s.mag_candidate_norm;
        s.mag_ref_dip = s.mag_candidate_dip;
        just_accepted = true;
      } else {
        use = false;
        s.mag_reject_time_s += dt;
      }
    }
  }
  s.mag_disturbed = !use;
  if (!use) return;
  (void)just_accepted;

  const double psi = std::atan2(m_e.x(), m_e.y());
  double k = Gain(dt, p.tau_mag_s);
  if (s.mag_reject_time_s > 0.0) {
    k = Gain(dt * p.mag_reject_factor, p.tau_mag_s);
    s.mag_reject_time_s = std::max(0.0, s.mag_reject_time_s - p.mag_reject_factor * dt);
  }
  ++s.mag_start_count;
  if (static_cast<double>(s.mag_start_count) * std::max(dt, 1e-6) < p.tau_mag_s) {
    k = std::max(k, 1.0 / static_cast<double>(s.mag_start_count));
  }
  s.heading_rad = WrapAngle(s.heading_rad + k * WrapAngle(psi - s.heading_rad));
}

void GyroIntegrator::Update(const Eigen::Vector3d& gyr, const Eigen::Vector3d& acc,
                            const std::optional<Eigen::Vector3d>& mag, double dt) {
  if (!initialised_) {
    initialised_ = true;
    q_ = params_.initial_tilt_from_acc && acc.norm() > 1e-9 ? QuatFromAccMag(acc, mag)
                                                            : Eigen::Quaterniond::Identity();
    return;
  }
  if (dt > 0) q_ = IntegrateBodyRate(q_, gyr, dt);
}

}  // namespace ambulo::motion::orientation

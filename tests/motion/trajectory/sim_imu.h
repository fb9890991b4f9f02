// Test-only IMU simulator with exact ground truth: a pose trajectory p(t), q(t) given as
// functions is sampled into specific force R^T (p'' + g·z) and body rate, by central differences
// at a fine step, plus seeded bias and white noise.
#pragma once

#include <algorithm>
#include <cmath>
#include <functional>
#include <numbers>
#include <random>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "motion/core/session.h"
#include "motion/orientation/quaternion.h"

namespace ambulo::testing {

struct Pose {
  Eigen::Vector3d p;
  Eigen::Quaterniond q;  // sensor -> world
};

struct SimNoise {
  double acc_sigma = 0.0;   // m/s² per sample
  double gyro_sigma = 0.0;  // rad/s per sample
  Eigen::Vector3d acc_bias = Eigen::Vector3d::Zero();
  Eigen::Vector3d gyro_bias = Eigen::Vector3d::Zero();
  std::uint64_t seed = 7;
};

// World magnetic field (µT) in ENU: north and down, dip about 60°.
inline Eigen::Vector3d EarthField() { return {0.0, 25.0, -43.0}; }

// Samples pose(t) at rate_hz for duration_s. With `mag`, field(t) (world frame) is measured.
inline motion::ImuStream SimulateImu(const std::function<Pose(double)>& pose, double duration_s,
                                     double rate_hz, const SimNoise& noise, bool mag = false,
                                     const std::function<Eigen::Vector3d(double)>& field = {}) {
  motion::ImuStream imu;
  imu.sensor_id = "sim";
  imu.location = "right_foot";
  imu.rate_hz = rate_hz;
  imu.layout.has_mag = mag;
  std::mt19937_64 rng(noise.seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  const double h = 1e-4;
  const std::size_t n = static_cast<std::size_t>(duration_s * rate_hz) + 1;
  for (std::size_t i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) / rate_hz;
    const Pose a = pose(t - h), b = pose(t), c = pose(t + h);
    const Eigen::Vector3d acc_w = (a.p - 2.0 * b.p + c.p) / (h * h);
    const Eigen::Vector3d f =
        b.q.conjugate() * (acc_w + Eigen::Vector3d(0, 0, motion::kStandardGravity));
    const Eigen::Vector3d w =
        motion::orientation::RotationVectorFromQuat(a.q.conjugate() * c.q) / (2.0 * h);
    imu.t.push_back(t);
    for (int k = 0; k < 3; ++k) {
      imu.data.push_back(static_cast<float>(f(k) + noise.acc_bias(k) + noise.acc_sigma * n01(rng)));
    }
    for (int k = 0; k < 3; ++k) {
      imu.data.push_back(
          static_cast<float>(w(k) + noise.gyro_bias(k) + noise.gyro_sigma * n01(rng)));
    }
    if (mag) {
      const Eigen::Vector3d m = b.q.conjugate() * (field ? field(t) : EarthField());
      for (int k = 0; k < 3; ++k) imu.data.push_back(static_cast<float>(m(k) + 0.3 * n01(rng)));
    }
  }
  return imu;
}

// A foot walking a closed square loop: `steps_per_side` strides of `stride_m` per side, each
// stride a 0.5 s stance then a 0.7 s swing (minimum-jerk forward motion, a 8 cm lift, and pitch
// up to 30°), a 90° left turn during the last stride of each side. Starts and ends with 2 s of
// rest. Returns the pose function and the total duration.
struct Walk {
  std::function<Pose(double)> pose;
  double duration_s;
};

inline Walk SquareWalk(int steps_per_side, double stride_m) {
  const double stance = 0.5, swing = 0.7, rest = 2.0;
  const int strides = 4 * steps_per_side;
  const double duration = 2 * rest + strides * (stance + swing) + stance;
  auto pose = [=](double t) {
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
    double yaw = 0.0, pitch = 0.0, lift = 0.0;
    double s = t - rest - stance;  // time into the first swing
    int k = 0;  // strides completed
    double frac = 0.0;  // progress in the current swing [0, 1]
    if (s > 0) {
      k = static_cast<int>(s / (stance + swing));
      const double in = s - k * (stance + swing);
      if (k >= strides) {
        k = strides;
      } else if (in < swing) {
        frac = in / swing;
      } else {
        ++k;
      }
    }
    // Position after k complete strides along the square, with heading changes.
    auto heading_of = [&](int stride) { return (stride / steps_per_side) * std::numbers::pi / 2.0; };
    for (int j = 0; j < std::min(k, strides); ++j) {
      const double hd = heading_of(j);
      p += stride_m * Eigen::Vector3d(std::cos(hd), std::sin(hd), 0.0);
    }
    yaw = k > 0 ? heading_of(std::min(k, strides) - 1) : 0.0;
    if (k < strides && frac > 0) {
      const double hd = heading_of(k);
      const double mj = frac * frac * frac * (10 - 15 * frac + 6 * frac * frac);
      p += stride_m * mj * Eigen::Vector3d(std::cos(hd), std::sin(hd), 0.0);
      lift = 0.08 * std::pow(std::sin(std::numbers::pi * frac), 2);
      pitch = -0.5 * std::pow(std::sin(std::numbers::pi * frac), 2) * std::sin(2 * std::numbers::pi * frac);
      const double prev = k > 0 ? heading_of(k - 1) : 0.0;
      yaw = prev + (hd - prev) * mj;
    }
    if (k == strides) yaw = 0.0;  // the last stride of the loop turns back to the start heading
    if (k == strides - 1 && frac > 0) {
      const double mj = frac * frac * frac * (10 - 15 * frac + 6 * frac * frac);
      yaw = heading_of(k) + (2 * std::numbers::pi - heading_of(k)) * mj;
    }
    p.z() += lift;
    const Eigen::Quaterniond q = motion::orientation::QuatAboutZ(yaw) *
                                 Eigen::Quaterniond(Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()));
    return Pose{p, q};
  };
  return {pose, duration};
}

}  // namespace ambulo::testing

// Batch orientation estimation over a whole IMU stream, and BROAD's error metrics.
#pragma once

#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "motion/core/session.h"
#include "motion/core/status.h"
#include "motion/orientation/attitude_filter.h"

namespace ambulo::motion::orientation {

enum class OrientationMethod {
  kGyro,    // "gyro": strapdown integration (thesis), initial tilt/heading from the first sample
  kAhrs,    // "ahrs": AttitudeFilter, magnetometer used when the stream has one (default)
  kAhrs6,   // "ahrs6": AttitudeFilter ignoring the magnetometer
  kDevice,  // "device": the stream's own qw,qx,qy,qz columns
};

std::string_view OrientationMethodName(OrientationMethod m);
StatusOr<OrientationMethod> ParseOrientationMethod(std::string_view name);

struct OrientationOptions {
  OrientationMethod method = OrientationMethod::kAhrs;
  AttitudeFilterParams ahrs;
  GyroIntegratorParams gyro;
  // A gap between consecutive timestamps longer than this is an error (the integration cannot
  // bridge it); 0 disables the check.
  double max_gap_s = 0.5;
};

struct OrientationResult {
  OrientationMethod method = OrientationMethod::kAhrs;
  bool used_mag = false;
  std::vector<Eigen::Quaterniond> q;      // sensor -> world per frame
  std::vector<std::uint8_t> rest;         // rest detected (ahrs)
  std::vector<std::uint8_t> mag_disturbed;  // magnetometer rejected (ahrs with mag)
  Eigen::Vector3d final_bias = Eigen::Vector3d::Zero();  // rad/s (ahrs)
};

// Checks timestamps (finite, non-decreasing, gaps <= max_gap_s) of a stream.
Status CheckImuTiming(const ImuStream& imu, double max_gap_s);

// Runs the chosen method over every frame. Errors: INVALID_ARGUMENT for an empty stream,
// decreasing time or non-finite samples; FAILED_PRECONDITION for gaps longer than max_gap_s or
// "device" on a stream without quaternion columns.
StatusOr<OrientationResult> EstimateOrientation(const ImuStream& imu,
                                                const OrientationOptions& options = {});

// BROAD's error metrics (Laidig et al. 2021): the error quaternion q_err = q_est ⊗ q_ref* is
// expressed in the world frame; total = its rotation angle, heading = the angle of its
// z-component, inclination = the remaining tilt. RMS over the frames where `mask` is non-zero
// (all frames when mask is empty) and the reference is finite.
struct OrientationErrors {
  double total_rmse_deg = 0.0;
  double heading_rmse_deg = 0.0;
  double inclination_rmse_deg = 0.0;
  std::size_t frames = 0;
};
StatusOr<OrientationErrors> CompareOrientation(std::span<const Eigen::Quaterniond> estimate,
                                               std::span<const Eigen::Quaterniond> reference,
                                               std::span<const std::uint8_t> mask = {});

}  // namespace ambulo::motion::orientation

#include "motion/orientation/estimate.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "motion/orientation/quaternion.h"

namespace ambulo::motion::orientation {

std::string_view OrientationMethodName(OrientationMethod m) {
  switch (m) {
    case OrientationMethod::kGyro: return "gyro";
    case OrientationMethod::kAhrs: return "ahrs";
    case OrientationMethod::kAhrs6: return "ahrs6";
    case OrientationMethod::kDevice: return "device";
  }
  return "?";
}

StatusOr<OrientationMethod> ParseOrientationMethod(std::string_view name) {
  for (OrientationMethod m : {OrientationMethod::kGyro, OrientationMethod::kAhrs,
                              OrientationMethod::kAhrs6, OrientationMethod::kDevice}) {
    if (name == OrientationMethodName(m)) return m;
  }
  return InvalidArgument("unknown orientation method '" + std::string(name) +
                         "' (expected gyro, ahrs, ahrs6 or device)");
}

Status CheckImuTiming(const ImuStream& imu, double max_gap_s) {
  if (imu.num_frames() == 0) return InvalidArgument("imu/" + imu.sensor_id + ": no samples");
  if (imu.data.size() != imu.num_frames() * static_cast<std::size_t>(imu.layout.num_channels())) {
    return InvalidArgument("imu/" + imu.sensor_id + ": data size does not match frames");
  }
  for (std::size_t i = 0; i < imu.num_frames(); ++i) {
    if (!std::isfinite(imu.t[i])) {
      return InvalidArgument("imu/" + imu.sensor_id + ": frame " + std::to_string(i) +
                             ": time is not finite");
    }
    if (i > 0) {
      const double dt = imu.t[i] - imu.t[i - 1];
      if (dt < 0) {
        return InvalidArgument("imu/" + imu.sensor_id + ": frame " + std::to_string(i) +
                               ": time decreases");
      }
      if (max_gap_s > 0 && dt > max_gap_s) {
        return FailedPrecondition("imu/" + imu.sensor_id + ": gap of " + std::to_string(dt) +
                                  " s before frame " + std::to_string(i) + " (t=" +
                                  std::to_string(imu.t[i]) + " s) exceeds max_gap_s=" +
                                  std::to_string(max_gap_s));
      }
    }
    const float* f = imu.frame(i);
    for (int c = 0; c < 6 + (imu.layout.has_mag ? 3 : 0); ++c) {
      if (!std::isfinite(f[c])) {
        return InvalidArgument("imu/" + imu.sensor_id + ": frame " + std::to_string(i) +
                               ": sample is not finite");
      }
    }
  }
  return Status::Ok();
}

StatusOr<OrientationResult> EstimateOrientation(const ImuStream& imu,
                                                const OrientationOptions& options) {
  AMBULO_RETURN_IF_ERROR(CheckImuTiming(imu, options.max_gap_s));
  const std::size_t n = imu.num_frames();
  OrientationResult out;
  out.method = options.method;
  out.q.resize(n);
  out.rest.assign(n, 0);
  out.mag_disturbed.assign(n, 0);
  const bool want_mag = options.method != OrientationMethod::kAhrs6;
  out.used_mag = want_mag && imu.layout.has_mag && options.method != OrientationMethod::kDevice;

  auto vec = [](const float* p) {
    return Eigen::Vector3d(static_cast<double>(p[0]), static_cast<double>(p[1]),
                           static_cast<double>(p[2]));
  };

  switch (options.method) {
    case OrientationMethod::kDevice: {
      if (!imu.layout.has_quat) {
        return FailedPrecondition("imu/" + imu.sensor_id +
                                  ": method 'device' needs qw,qx,qy,qz columns");
      }
      const int qo = imu.layout.quat_offset();
      for (std::size_t i = 0; i < n; ++i) {
        const float* f = imu.frame(i) + qo;
        out.q[i] = Eigen::Quaterniond(f[0], f[1], f[2], f[3]).normalized();
      }
      return out;
    }
    case OrientationMethod::kGyro: {
      GyroIntegrator g(options.gyro);
      for (std::size_t i = 0; i < n; ++i) {
        const float* f = imu.frame(i);
        std::optional<Eigen::Vector3d> m;
        if (out.used_mag) m = vec(f + imu.layout.mag_offset());
        g.Update(vec(f + ImuLayout::kGyro), vec(f + ImuLayout::kAcc), m,
                 i == 0 ? 0.0 : imu.t[i] - imu.t[i - 1]);
        out.q[i] = g.Quaternion();
      }
      return out;
    }
    case OrientationMethod::kAhrs:
    case OrientationMethod::kAhrs6: {
      AttitudeFilter filter(options.ahrs);
      for (std::size_t i = 0; i < n; ++i) {
        const float* f = imu.frame(i);
        std::optional<Eigen::Vector3d> m;
        if (out.used_mag) m = vec(f + imu.layout.mag_offset());
        filter.Update(vec(f + ImuLayout::kGyro), vec(f + ImuLayout::kAcc), m,
                      i == 0 ? 0.0 : imu.t[i] - imu.t[i - 1]);
        out.q[i] = filter.Quaternion();
        out.rest[i] = filter.rest() ? 1 : 0;
        out.mag_disturbed[i] = filter.mag_disturbed() ? 1 : 0;
      }
      out.final_bias = filter.bias();
      return out;
    }
  }
  return Internal("unhandled orientation method");
}

StatusOr<OrientationErrors> CompareOrientation(std::span<const Eigen::Quaterniond> estimate,
                                               std::span<const Eigen::Quaterniond> reference,
                                               std::span<const std::uint8_t> mask) {
  if (estimate.size() != reference.size()) {
    return InvalidArgument("estimate has " + std::to_string(estimate.size()) +
                           " frames, reference " + std::to_string(reference.size()));
  }
  if (!mask.empty() && mask.size() != estimate.size()) {
    return InvalidArgument("mask length does not match the estimate");
  }
  double sum_total = 0, sum_heading = 0, sum_incl = 0;
  std::size_t count = 0;
  for (std::size_t i = 0; i < estimate.size(); ++i) {
    if (!mask.empty() && mask[i] == 0) continue;
    const Eigen::Quaterniond& r = reference[i];
    if (!std::isfinite(r.w()) || !std::isfinite(r.x()) || !std::isfinite(r.y()) ||
        !std::isfinite(r.z())) {
      continue;
    }
    const Eigen::Quaterniond d = (estimate[i].normalized() * r.normalized().conjugate());
    const double w = std::abs(d.w());
    const double total = 2.0 * std::acos(std::clamp(w, 0.0, 1.0));
    const double heading = 2.0 * std::atan(std::abs(d.z() / d.w()));
    const double incl =
        2.0 * std::acos(std::clamp(std::sqrt(d.w() * d.w() + d.z() * d.z()), 0.0, 1.0));
    sum_total += total * total;
    sum_heading += heading * heading;
    sum_incl += incl * incl;
    ++count;
  }
  if (count == 0) return FailedPrecondition("no frame with a finite reference inside the mask");
  OrientationErrors e;
  constexpr double kRadToDeg = 180.0 / std::numbers::pi;
  e.frames = count;
  e.total_rmse_deg = std::sqrt(sum_total / static_cast<double>(count)) * kRadToDeg;
  e.heading_rmse_deg = std::sqrt(sum_heading / static_cast<double>(count)) * kRadToDeg;
  e.inclination_rmse_deg = std::sqrt(sum_incl / static_cast<double>(count)) * kRadToDeg;
  return e;
}

}  // namespace ambulo::motion::orientation

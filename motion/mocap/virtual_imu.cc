#include "motion/mocap/virtual_imu.h"

#include <algorithm>
#include <cmath>
#include <random>

#include "motion/signal/rotation.h"

namespace ambulo::motion::mocap {
namespace {

std::string Trim(std::string_view s) {
  while (!s.empty() && s.front() == ' ') s.remove_prefix(1);
  while (!s.empty() && s.back() == ' ') s.remove_suffix(1);
  return std::string(s);
}

// Linear interpolation of a vector series at time x (t ascending, clamped at the ends).
template <typename V>
V Lerp(std::span<const double> t, std::span<const V> v, double x, std::size_t& hint) {
  const std::size_t n = t.size();
  if (x <= t[0]) return v[0];
  if (x >= t[n - 1]) return v[n - 1];
  while (hint + 1 < n && t[hint + 1] <= x) ++hint;
  const double h = t[hint + 1] - t[hint];
  const double a = h > 0 ? (x - t[hint]) / h : 0.0;
  return V((1.0 - a) * v[hint] + a * v[hint + 1]);
}

}  // namespace

SensorPlacement PlacementAlongBone(const MotionTracks& tracks, int segment, double fraction,
                                   const Eigen::Quaterniond& rotation) {
  SensorPlacement p;
  p.segment = segment;
  p.rotation = rotation.normalized();
  if (segment >= 0 && static_cast<std::size_t>(segment) < tracks.segments.size()) {
    const SegmentTrack& s = tracks.segments[static_cast<std::size_t>(segment)];
    p.offset_m = fraction * s.length_m * s.direction_local;
  }
  return p;
}

SensorPlacement Misorient(const SensorPlacement& p, double angle_rad) {
  SensorPlacement out = p;
  out.rotation = (p.rotation * Eigen::Quaterniond(Eigen::AngleAxisd(angle_rad, Eigen::Vector3d::UnitZ())))
                     .normalized();
  return out;
}

SensorPlacement RotationallyDisplace(const SensorPlacement& p, const MotionTracks& tracks,
                                     double angle_rad) {
  SensorPlacement out = p;
  Eigen::Vector3d axis = Eigen::Vector3d::UnitY();
  if (p.segment >= 0 && static_cast<std::size_t>(p.segment) < tracks.segments.size())
    axis = tracks.segments[static_cast<std::size_t>(p.segment)].direction_local.normalized();
  const Eigen::Quaterniond r(Eigen::AngleAxisd(angle_rad, axis));
  out.rotation = (r * p.rotation).normalized();
  out.offset_m = r * p.offset_m;
  return out;
}

SensorPlacement LinearlyDisplace(const SensorPlacement& p, const MotionTracks& tracks,
                                 double distance_m) {
  SensorPlacement out = p;
  Eigen::Vector3d axis = Eigen::Vector3d::UnitY();
  if (p.segment >= 0 && static_cast<std::size_t>(p.segment) < tracks.segments.size())
    axis = tracks.segments[static_cast<std::size_t>(p.segment)].direction_local.normalized();
  out.offset_m = p.offset_m + distance_m * axis;
  return out;
}

Eigen::Quaterniond CalibrationBetween(const SensorPlacement& nominal, const SensorPlacement& actual) {
  return (nominal.rotation.conjugate() * actual.rotation).normalized();
}

StatusOr<NoiseModel> ParseNoiseModel(std::string_view text) {
  NoiseModel m;
  std::size_t pos = 0;
  bool first = true;
  while (pos <= text.size()) {
    std::size_t comma = text.find(',', pos);
    if (comma == std::string_view::npos) comma = text.size();
    const std::string item = Trim(text.substr(pos, comma - pos));
    pos = comma + 1;
    if (item.empty()) {
      if (comma == text.size()) break;
      return InvalidArgument("noise model: empty item in '" + std::string(text) + "'");
    }
    if (first && (item == "none" || item == "mems")) {
      if (item == "mems") m = NoiseModel{0.05, 0.005, 0.1, 0.01, 1};
      first = false;
      if (comma == text.size()) break;
      continue;
    }
    first = false;
    const auto eq = item.find('=');
    if (eq == std::string::npos)
      return InvalidArgument("noise model: expected key=value, got '" + item + "'");
    const std::string key = Trim(item.substr(0, eq));
    const std::string val = Trim(item.substr(eq + 1));
    char* end = nullptr;
    const double v = std::strtod(val.c_str(), &end);
    if (val.empty() || end != val.c_str() + val.size() || !std::isfinite(v) || v < 0)
      return InvalidArgument("noise model: '" + key + "' needs a non-negative number, got '" + val + "'");
    if (key == "acc") m.acc_noise_sd = v;
    else if (key == "gyro") m.gyro_noise_sd = v;
    else if (key == "acc_bias") m.acc_bias_sd = v;
    else if (key == "gyro_bias") m.gyro_bias_sd = v;
    else if (key == "seed") m.seed = static_cast<std::uint64_t>(v);
    else return InvalidArgument("noise model: unknown key '" + key + "' (acc, gyro, acc_bias, gyro_bias, seed)");
    if (comma == text.size()) break;
  }
  return m;
}

StatusOr<VirtualImuSamples> VirtualImuFromPoses(std::span<const double> t,
                                                std::span<const Eigen::Vector3d> position,
                                                std::span<const Eigen::Quaterniond> orientation,
                                                const VirtualImuParams& params) {
  const std::size_t n = t.size();
  if (position.size() != n || orientation.size() != n)
    return InvalidArgument("virtual imu: t, position and orientation differ in length");
  if (n < 3) return InvalidArgument("virtual imu: need at least 3 samples, got " + std::to_string(n));
  if (!(params.up.norm() > 0)) return InvalidArgument("virtual imu: 'up' must be non-zero");
  for (std::size_t i = 1; i < n; ++i)
    if (!(t[i] > t[i - 1])) return InvalidArgument("virtual imu: timestamps must increase (sample " + std::to_string(i) + ")");
  const Eigen::Vector3d up = params.up.normalized();
  std::vector<Eigen::Vector3d> acc_world(n);
  std::vector<double> c(n);
  for (int k = 0; k < 3; ++k) {
    for (std::size_t i = 0; i < n; ++i) c[i] = position[i][k];
    AMBULO_ASSIGN_OR_RETURN(std::vector<double> s, signal::Smooth(t, c, params.position_smoothing));
    const std::vector<double> a = signal::SecondDerivative(t, s);
    for (std::size_t i = 0; i < n; ++i) acc_world[i][k] = a[i];
  }
  AMBULO_ASSIGN_OR_RETURN(std::vector<Eigen::Quaterniond> q,
                          signal::SmoothQuaternions(t, orientation, params.orientation_smoothing));
  VirtualImuSamples out;
  out.t.assign(t.begin(), t.end());
  out.gyro = signal::BodyRates(t, q);
  out.acc.resize(n);
  for (std::size_t i = 0; i < n; ++i)
    out.acc[i] = q[i].conjugate() * (acc_world[i] + params.gravity_mps2 * up);
  out.orientation = q;
  out.position_m.assign(position.begin(), position.end());
  return out;
}

StatusOr<VirtualImuSamples> SimulateImu(const MotionTracks& tracks, const SensorPlacement& placement,
                                        const VirtualImuParams& params) {
  if (placement.segment < 0 || static_cast<std::size_t>(placement.segment) >= tracks.segments.size())
    return InvalidArgument("virtual imu: segment index " + std::to_string(placement.segment) + " out of range");
  if (std::abs(placement.rotation.norm() - 1.0) > 1e-6)
    return InvalidArgument("virtual imu: sensor rotation is not a unit quaternion");
  if (!(params.output_rate_hz >= 0)) return InvalidArgument("virtual imu: output rate must be >= 0");
  const SegmentTrack& seg = tracks.segments[static_cast<std::size_t>(placement.segment)];
  const std::size_t n = tracks.t.size();
  std::vector<Eigen::Vector3d> pos(n);
  std::vector<Eigen::Quaterniond> q(n);
  for (std::size_t i = 0; i < n; ++i) {
    pos[i] = seg.start_m[i] + seg.orientation[i] * placement.offset_m;
    q[i] = (seg.orientation[i] * placement.rotation).normalized();
  }
  AMBULO_ASSIGN_OR_RETURN(VirtualImuSamples s, VirtualImuFromPoses(tracks.t, pos, q, params));
  if (params.output_rate_hz > 0 && std::abs(params.output_rate_hz - tracks.frame_rate_hz) > 1e-9) {
    VirtualImuSamples r;
    const double t_end = s.t.back();
    const std::size_t m = static_cast<std::size_t>(std::floor(t_end * params.output_rate_hz + 1e-9)) + 1;
    std::size_t h1 = 0, h2 = 0, h3 = 0, h4 = 0;
    for (std::size_t i = 0; i < m; ++i) {
      const double x = static_cast<double>(i) / params.output_rate_hz;
      r.t.push_back(x);
      r.acc.push_back(Lerp<Eigen::Vector3d>(s.t, s.acc, x, h1));
      r.gyro.push_back(Lerp<Eigen::Vector3d>(s.t, s.gyro, x, h2));
      r.position_m.push_back(Lerp<Eigen::Vector3d>(s.t, s.position_m, x, h3));
      while (h4 + 1 < s.t.size() && s.t[h4 + 1] <= x) ++h4;
      const std::size_t j = std::min(h4 + 1, s.t.size() - 1);
      const double h = s.t[j] - s.t[h4];
      const double a = h > 0 ? std::clamp((x - s.t[h4]) / h, 0.0, 1.0) : 0.0;
      r.orientation.push_back(s.orientation[h4].slerp(a, s.orientation[j]).normalized());
    }
    s = std::move(r);
  }
  const NoiseModel& nm = params.noise;
  if (nm.acc_noise_sd > 0 || nm.gyro_noise_sd > 0 || nm.acc_bias_sd > 0 || nm.gyro_bias_sd > 0) {
    std::mt19937_64 rng(nm.seed);
    std::normal_distribution<double> unit(0.0, 1.0);
    const Eigen::Vector3d acc_bias(nm.acc_bias_sd * unit(rng), nm.acc_bias_sd * unit(rng), nm.acc_bias_sd * unit(rng));
    const Eigen::Vector3d gyro_bias(nm.gyro_bias_sd * unit(rng), nm.gyro_bias_sd * unit(rng), nm.gyro_bias_sd * unit(rng));
    for (std::size_t i = 0; i < s.t.size(); ++i) {
      for (int k = 0; k < 3; ++k) {
        s.acc[i][k] += acc_bias[k] + nm.acc_noise_sd * unit(rng);
        s.gyro[i][k] += gyro_bias[k] + nm.gyro_noise_sd * unit(rng);
      }
    }
  }
  return s;
}

ImuStream ToImuStream(const VirtualImuSamples& s, std::string sensor_id, std::string location,
                      bool with_quaternion) {
  ImuStream imu;
  imu.sensor_id = std::move(sensor_id);
  imu.location = std::move(location);
  imu.layout.has_quat = with_quaternion;
  imu.t = s.t;
  imu.rate_hz = s.t.size() > 1 ? 1.0 / signal::MedianInterval(s.t) : 0.0;
  const int nc = imu.layout.num_channels();
  imu.data.resize(s.t.size() * static_cast<std::size_t>(nc));
  for (std::size_t i = 0; i < s.t.size(); ++i) {
    float* f = imu.frame(i);
    for (int k = 0; k < 3; ++k) {
      f[ImuLayout::kAcc + k] = static_cast<float>(s.acc[i][k]);
      f[ImuLayout::kGyro + k] = static_cast<float>(s.gyro[i][k]);
    }
    if (with_quaternion) {
      Eigen::Quaterniond q = s.orientation[i].normalized();
      if (q.w() < 0) q.coeffs() = -q.coeffs();
      const int o = imu.layout.quat_offset();
      f[o] = static_cast<float>(q.w());
      f[o + 1] = static_cast<float>(q.x());
      f[o + 2] = static_cast<float>(q.y());
      f[o + 3] = static_cast<float>(q.z());
    }
  }
  return imu;
}

}  // namespace ambulo::motion::mocap

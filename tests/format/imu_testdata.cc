#include "tests/format/imu_testdata.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <random>

namespace ambulo::storage::format::testdata {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kG = 9.80665;

float Quantize(double v, double lsb, bool float_step) {
  const double k = std::clamp(std::nearbyint(v / lsb), -32768.0, 32767.0);
  if (float_step) return static_cast<float>(k) * static_cast<float>(lsb);
  return static_cast<float>(k * lsb);
}

}  // namespace

ambulo::v1::ImuBlock RealisticImuBlock(const ImuSimOptions& o) {
  std::mt19937_64 rng(o.seed);
  std::normal_distribution<double> unit(0.0, 1.0);
  std::uniform_real_distribution<double> uni(0.0, 1.0);

  ambulo::v1::ImuBlock b;
  b.set_sensor_id("right_wrist");
  b.set_has_mag(o.has_mag);
  b.set_has_quat(o.has_quat);

  // Per-recording constants: bias, orientation wander phases, gait frequency.
  std::array<double, 3> acc_bias, gyro_bias;
  for (auto& v : acc_bias) v = 0.15 * unit(rng);
  for (auto& v : gyro_bias) v = 0.01 * unit(rng);
  const double phase_r = 2 * kPi * uni(rng), phase_p = 2 * kPi * uni(rng), phase_y = 2 * kPi * uni(rng);
  const double gait_hz = 1.6 + 0.4 * uni(rng);
  const double acc_noise = 0.03, gyro_noise = 0.002, mag_noise = 0.4;

  double walking = 0.0;       // smoothly 0 (rest) .. 1 (walking)
  bool walk_target = false;
  double next_switch = 5.0 + 10.0 * uni(rng);
  double prev_t = -1e300;
  for (std::size_t i = 0; i < o.frames; ++i) {
    const double tn = o.t0 + static_cast<double>(i) / o.rate_hz;  // nominal time
    double t = tn;
    if (o.jitter) {
      t = std::nearbyint((tn + 0.0002 * (uni(rng) * 2 - 1)) * 1e6) / 1e6;
      t = std::max(t, prev_t);
    }
    prev_t = t;
    b.add_t(t);

    if (tn >= next_switch) {
      walk_target = !walk_target;
      next_switch = tn + 5.0 + 20.0 * uni(rng);
    }
    walking += ((walk_target ? 1.0 : 0.0) - walking) * std::min(1.0, 2.0 / o.rate_hz);

    // Orientation: slow wander plus a gait-driven swing.
    const double swing = walking * 0.35 * std::sin(2 * kPi * gait_hz * tn);
    const double roll = 0.4 * std::sin(2 * kPi * 0.03 * tn + phase_r) + swing;
    const double pitch = 0.3 * std::sin(2 * kPi * 0.05 * tn + phase_p) + 0.5 * swing;
    const double yaw = 1.0 * std::sin(2 * kPi * 0.01 * tn + phase_y);
    const double droll = 0.4 * 2 * kPi * 0.03 * std::cos(2 * kPi * 0.03 * tn + phase_r) +
                         walking * 0.35 * 2 * kPi * gait_hz * std::cos(2 * kPi * gait_hz * tn);
    const double dpitch = 0.3 * 2 * kPi * 0.05 * std::cos(2 * kPi * 0.05 * tn + phase_p) +
                          0.5 * walking * 0.35 * 2 * kPi * gait_hz * std::cos(2 * kPi * gait_hz * tn);
    const double dyaw = 1.0 * 2 * kPi * 0.01 * std::cos(2 * kPi * 0.01 * tn + phase_y);

    // Specific force: gravity in the sensor frame plus gait acceleration (fundamental + harmonic).
    const double step = 2 * kPi * gait_hz * tn;
    const std::array<double, 3> motion = {
        walking * (1.2 * std::sin(step) + 0.5 * std::sin(2 * step + 0.3)),
        walking * (0.8 * std::sin(step + 1.0) + 0.3 * std::sin(3 * step)),
        walking * (2.0 * std::sin(2 * step) + 0.6 * std::sin(step + 0.7))};
    const std::array<double, 3> acc = {-kG * std::sin(pitch) + motion[0],
                                       kG * std::sin(roll) * std::cos(pitch) + motion[1],
                                       kG * std::cos(roll) * std::cos(pitch) + motion[2]};
    const std::array<double, 3> gyro = {droll, dpitch, dyaw + walking * 0.2 * std::sin(step + 0.4)};
    for (int c = 0; c < 3; ++c) {
      b.add_values(Quantize(acc[c] + acc_bias[c] + acc_noise * unit(rng), kAccLsb, o.float_step));
    }
    for (int c = 0; c < 3; ++c) {
      b.add_values(Quantize(gyro[c] + gyro_bias[c] + gyro_noise * unit(rng), kGyroLsb, o.float_step));
    }
    if (o.has_mag) {
      const std::array<double, 3> mag = {22.0 * std::cos(yaw), -22.0 * std::sin(yaw) + 5 * roll, -42.0 + 5 * pitch};
      for (int c = 0; c < 3; ++c) b.add_values(Quantize(mag[c] + mag_noise * unit(rng), kMagLsb, o.float_step));
    }
    if (o.has_quat) {
      const double cr = std::cos(roll / 2), sr = std::sin(roll / 2);
      const double cp = std::cos(pitch / 2), sp = std::sin(pitch / 2);
      const double cy = std::cos(yaw / 2), sy = std::sin(yaw / 2);
      const std::array<float, 4> q = {static_cast<float>(cr * cp * cy + sr * sp * sy),
                                      static_cast<float>(sr * cp * cy - cr * sp * sy),
                                      static_cast<float>(cr * sp * cy + sr * cp * sy),
                                      static_cast<float>(cr * cp * sy - sr * sp * cy)};
      for (float v : q) b.add_values(v);
    }
  }
  return b;
}

}  // namespace ambulo::storage::format::testdata

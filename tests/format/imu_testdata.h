// Deterministic, realistic IMU data for codec tests and the codec benchmark.
//
// A body-worn 16-bit IMU at `rate_hz`: gravity seen through a slowly wandering orientation,
// alternating rest and walking bouts (about 1.8 Hz gait with harmonics), per-axis bias and white
// noise, quantized like a real sensor: accelerometer LSB 16 g / 32768 (≈ 0.0047889 m/s²),
// gyroscope LSB 2000 dps / 32768 in rad/s, magnetometer LSB 0.15 µT. The quaternion, when
// present, is the device's own float orientation (not quantized).
#pragma once

#include <cstddef>
#include <cstdint>

#include "ambulo/v1/session.pb.h"

namespace ambulo::storage::format::testdata {

inline constexpr double kAccLsb = 16.0 * 9.80665 / 32768.0;                     // m/s²
inline constexpr double kGyroLsb = 2000.0 * 3.14159265358979323846 / 180.0 / 32768.0;  // rad/s
inline constexpr double kMagLsb = 0.15;                                          // µT

struct ImuSimOptions {
  std::size_t frames = 10000;
  double rate_hz = 100.0;
  double t0 = 0.0;            // s; a later chunk of the same session starts later
  std::uint64_t seed = 1;
  bool has_mag = false;
  bool has_quat = false;
  bool jitter = false;        // device clock: µs-resolution timestamps with ±0.2 ms jitter
  bool float_step = false;    // quantize as float(k) * float(lsb) instead of float(k * lsb)
};

ambulo::v1::ImuBlock RealisticImuBlock(const ImuSimOptions& options);

}  // namespace ambulo::storage::format::testdata

// Virtual inertial measurements from a segment track (thesis ch. 3 §II.2).
//
// A sensor is rigidly attached to a segment at `offset_m` (segment frame, from the proximal
// joint) with orientation `rotation` (sensor frame -> segment frame). Its world position
// p(t) = start(t) + R_seg(t) · offset is smoothed and differentiated twice; the accelerometer
// reads the specific force f = R_sensorᵀ (p̈ + g·up), i.e. +g along "up" at rest; the gyroscope
// reads the body rate of R_sensor = R_seg · rotation from successive rotations through the SO(3)
// log map (the parents' motion is included because R_seg is the world orientation).
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Geometry>

#include "motion/core/session.h"
#include "motion/core/status.h"
#include "motion/mocap/kinematics.h"
#include "motion/signal/smoothing.h"

namespace ambulo::motion::mocap {

struct SensorPlacement {
  int segment = 0;                                         // index into MotionTracks::segments
  Eigen::Vector3d offset_m = Eigen::Vector3d::Zero();      // segment frame, from proximal joint
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();  // sensor -> segment frame
};

// The placement at `fraction` of the bone (0 = proximal joint, 1 = distal joint) with the given
// rotation.
SensorPlacement PlacementAlongBone(const MotionTracks& tracks, int segment, double fraction,
                                   const Eigen::Quaterniond& rotation = Eigen::Quaterniond::Identity());

// The three misplacements of thesis Fig. 4.2 (after Kunze & Lukowicz), applied to a placement:
// (a) misorientation: rotation by `angle_rad` about the sensor's own z axis (z signals invariant);
SensorPlacement Misorient(const SensorPlacement& p, double angle_rad);
// (b) rotational displacement: the sensor slides around the limb, a rotation by `angle_rad`
//     about the bone line (axis = the segment's bone direction), moving offset and orientation;
SensorPlacement RotationallyDisplace(const SensorPlacement& p, const MotionTracks& tracks,
                                     double angle_rad);
// (c) linear displacement: the sensor slides `distance_m` along the bone, orientation unchanged.
SensorPlacement LinearlyDisplace(const SensorPlacement& p, const MotionTracks& tracks,
                                 double distance_m);

// The calibration quaternion q (session-format.md: v_nominal = q ⊗ v_actual ⊗ q*) that maps
// measurements of a sensor at `actual` into the frame it would have at `nominal`:
// q = nominal.rotation* ⊗ actual.rotation.
Eigen::Quaterniond CalibrationBetween(const SensorPlacement& nominal, const SensorPlacement& actual);

// Sensor errors added after simulation: white Gaussian noise (standard deviation per sample) and
// a constant per-axis bias drawn once from N(0, bias_sd²). Deterministic for a given seed.
struct NoiseModel {
  double acc_noise_sd = 0.0;   // m/s²
  double gyro_noise_sd = 0.0;  // rad/s
  double acc_bias_sd = 0.0;    // m/s²
  double gyro_bias_sd = 0.0;   // rad/s
  std::uint64_t seed = 1;
  bool operator==(const NoiseModel&) const = default;
};
// "none"; "mems" (consumer MEMS: acc 0.05 m/s², gyro 0.005 rad/s white, bias 0.1 m/s² and
// 0.01 rad/s); or comma-separated overrides "acc=0.05,gyro=0.005,acc_bias=0.1,gyro_bias=0.01,
// seed=7" (unspecified fields 0, seed 1); "mems,seed=3" starts from the preset.
StatusOr<NoiseModel> ParseNoiseModel(std::string_view text);

struct VirtualImuParams {
  // Position smoothing before double differentiation (thesis: LOWESS; here fixed-bandwidth).
  signal::SmoothingParams position_smoothing{.method = signal::SmoothingMethod::kLowess,
                                             .span_s = 0.15};
  // Orientation smoothing before the log map (none by default).
  signal::SmoothingParams orientation_smoothing{.method = signal::SmoothingMethod::kNone};
  Eigen::Vector3d up = Eigen::Vector3d::UnitY();  // world "up" (CMU and Kinect: y)
  double gravity_mps2 = kStandardGravity;
  double output_rate_hz = 0.0;  // 0 = the track's own rate; otherwise resampled linearly
  NoiseModel noise;
};

struct VirtualImuSamples {
  std::vector<double> t;                        // s
  std::vector<Eigen::Vector3d> acc;             // specific force, sensor frame, m/s²
  std::vector<Eigen::Vector3d> gyro;            // body rate, sensor frame, rad/s
  std::vector<Eigen::Quaterniond> orientation;  // sensor -> world
  std::vector<Eigen::Vector3d> position_m;      // world, unsmoothed
};

StatusOr<VirtualImuSamples> SimulateImu(const MotionTracks& tracks, const SensorPlacement& placement,
                                        const VirtualImuParams& params);

// The same model for any sampled pose track (e.g. an optical rigid body): positions (world) and
// orientations (sensor -> world) at times t. No noise is added.
StatusOr<VirtualImuSamples> VirtualImuFromPoses(std::span<const double> t,
                                                std::span<const Eigen::Vector3d> position_m,
                                                std::span<const Eigen::Quaterniond> orientation,
                                                const VirtualImuParams& params);

// Packs samples into an ImuStream (layout t, acc, gyro, plus the orientation as qw..qz when
// `with_quaternion`).
ImuStream ToImuStream(const VirtualImuSamples& s, std::string sensor_id, std::string location,
                      bool with_quaternion);

}  // namespace ambulo::motion::mocap

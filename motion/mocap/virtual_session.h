// Session directories made from motion capture: virtual IMUs on chosen segments plus the
// skeleton as a Kinect-style camera track (optionally decimated and jittered like a Kinect).
// Shared by `ambulo virtual-imu` and CalibrationService.VirtualImu, so both produce the same
// session from the same ASF/AMC and options.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Geometry>

#include "motion/core/session.h"
#include "motion/core/status.h"
#include "motion/mocap/kinematics.h"
#include "motion/mocap/virtual_imu.h"

namespace ambulo::motion::mocap {

// Body location (session-format.md vocabulary) closest to a CMU bone ("rradius" -> right_wrist).
std::string LocationForSegment(std::string_view segment);
// Kinect v2 joint whose position is the segment's distal end and whose orientation is the
// segment frame ("rradius" -> WristRight); empty when there is none.
std::string KinectJointForSegment(std::string_view segment);

struct VirtualSensor {
  std::string id;  // sensor id, also the imu/<id>.csv name
  SensorPlacement placement;
};

struct VirtualSessionOptions {
  std::vector<VirtualSensor> sensors;
  VirtualImuParams imu;
  double camera_rate_hz = 0.0;  // 0 = the mocap rate
  double jitter_m = 0.0;        // camera position noise (SD per axis)
  double jitter_deg = 0.0;      // camera orientation noise (SD per axis of the rotation vector)
  std::uint64_t seed = 1;
  bool with_skeleton = true;
};

// Every sensor gets its own noise seed (options.imu.noise.seed + index).
StatusOr<Session> BuildVirtualSession(const MotionTracks& tracks, const VirtualSessionOptions& options);

// Where to put the sensors: one named segment or all, at `along` of the bone (or at `offset_m`),
// with the nominal mounting `rotation`, then moved by the misplacements of Fig. 4.2.
struct VirtualImuSpec {
  std::string segment;               // "root" or a bone name; ignored with all_segments
  bool all_segments = false;
  std::optional<Eigen::Vector3d> offset_m;  // segment frame; single segment only
  double along = 0.5;                // fraction of the bone when offset_m is absent
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();  // sensor -> segment, unit
  double misorient_rad = 0.0;
  double displace_rot_rad = 0.0;
  double displace_lin_m = 0.0;
  VirtualSessionOptions session;     // `sensors` is filled from the fields above
};

struct PlacedSensor {
  std::string id;
  SensorPlacement nominal;
  SensorPlacement actual;
  Eigen::Quaterniond true_calibration;  // CalibrationBetween(nominal, actual)
};

struct VirtualImuOutput {
  Session session;
  std::vector<PlacedSensor> sensors;
};

// INVALID_ARGUMENT for an unknown segment (the message lists the skeleton's), a non-unit
// rotation, or a bad along/offset; errors of SimulateImu otherwise.
StatusOr<VirtualImuOutput> BuildVirtualImu(const MotionTracks& tracks, const VirtualImuSpec& spec);

}  // namespace ambulo::motion::mocap

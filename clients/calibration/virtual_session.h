// Session directories made from motion capture: virtual IMUs on chosen segments plus the
// skeleton as a Kinect-style camera track (optionally decimated and jittered like a Kinect).
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "motion/core/session.h"
#include "motion/mocap/kinematics.h"
#include "motion/mocap/virtual_imu.h"

namespace ambulo::cli::calibration {

// Body location (session-format.md vocabulary) closest to a CMU bone ("rradius" -> right_wrist).
std::string LocationForSegment(std::string_view segment);
// Kinect v2 joint whose position is the segment's distal end and whose orientation is the
// segment frame ("rradius" -> WristRight); empty when there is none.
std::string KinectJointForSegment(std::string_view segment);

struct VirtualSensor {
  std::string id;  // sensor id, also the imu/<id>.csv name
  motion::mocap::SensorPlacement placement;
};

struct VirtualSessionOptions {
  std::vector<VirtualSensor> sensors;
  motion::mocap::VirtualImuParams imu;
  double camera_rate_hz = 0.0;  // 0 = the mocap rate
  double jitter_m = 0.0;        // camera position noise (SD per axis)
  double jitter_deg = 0.0;      // camera orientation noise (SD per axis of the rotation vector)
  std::uint64_t seed = 1;
  bool with_skeleton = true;
};

// Every sensor gets its own noise seed (options.imu.noise.seed + index).
motion::StatusOr<motion::Session> BuildVirtualSession(const motion::mocap::MotionTracks& tracks,
                                                      const VirtualSessionOptions& options);

}  // namespace ambulo::cli::calibration

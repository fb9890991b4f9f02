// File access for the calibration commands: whole files (xz-decompressed when the name ends in
// .xz), ASF/AMC motions, and BROAD trials (../shared/data/broad/README.md) as pose tracks.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "motion/core/status.h"
#include "motion/mocap/kinematics.h"

namespace ambulo::cli::calibration {

motion::StatusOr<std::string> ReadWholeFile(const std::filesystem::path& file);

// ASF + AMC files -> forward kinematics at `frame_rate_hz` (CMU: 120 Hz).
motion::StatusOr<motion::mocap::MotionTracks> LoadMocap(const std::filesystem::path& asf,
                                                        const std::filesystem::path& amc,
                                                        double frame_rate_hz);

inline constexpr double kBroadRateHz = 2000.0 / 7.0;

// One BROAD trial: IMU and optical pose at 285.714 Hz, t = row / rate. `pose_valid` is 0 where
// the optical tracking was lost (NaN).
struct BroadTrial {
  std::string name;
  std::vector<double> t;
  std::vector<Eigen::Vector3d> acc, gyro, mag;
  std::vector<Eigen::Quaterniond> q;  // IMU -> ENU
  std::vector<Eigen::Vector3d> pos_m;
  std::vector<std::uint8_t> pose_valid, movement;
};
motion::StatusOr<BroadTrial> ReadBroad(const std::filesystem::path& file);
// "NN_*.csv[.xz]" files of a folder, sorted.
std::vector<std::filesystem::path> BroadTrialFiles(const std::filesystem::path& dir);

}  // namespace ambulo::cli::calibration

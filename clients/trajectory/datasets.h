// Readers for the public orientation / dead-reckoning datasets in ../shared/data (see their
// README.md files): BROAD (Laidig et al. 2021) and x-io Gait-Tracking. They turn the raw files
// into motion::ImuStream values in SI units plus the dataset's reference.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "motion/core/session.h"
#include "motion/core/status.h"

namespace ambulo::cli::trajectory {

// The whole file, decompressed with liblzma when the name ends in .xz.
motion::StatusOr<std::string> ReadFileMaybeXz(const std::filesystem::path& file);

inline constexpr double kBroadRateHz = 2000.0 / 7.0;  // 285.714 Hz

struct BroadTrial {
  std::string name;  // file stem, e.g. "01_undisturbed_slow_rotation_A"
  motion::ImuStream imu;  // sensor_id "imu", 9 channels, t = row / 285.714 Hz
  std::vector<Eigen::Quaterniond> reference;  // optical, IMU -> ENU; NaN where lost
  std::vector<Eigen::Vector3d> position_m;    // optical marker position; NaN where lost
  std::vector<std::uint8_t> movement;         // 1 = movement phase (the evaluated samples)
};

// One BROAD trial CSV (.csv or .csv.xz).
motion::StatusOr<BroadTrial> ReadBroadTrial(const std::filesystem::path& file);
// The trial files of a BROAD folder (names "NN_*.csv[.xz]"), sorted.
motion::StatusOr<std::vector<std::filesystem::path>> ListBroadTrials(
    const std::filesystem::path& dir);

// An x-io Gait-Tracking CSV: Time (s), gyroscope (deg/s), accelerometer (g) -> rad/s, m/s²
// (1 g = 9.80665 m/s²). sensor_id "foot", location "right_foot".
motion::StatusOr<motion::ImuStream> ReadXioWalk(const std::filesystem::path& file);

// A session made from a BROAD trial: one IMU "imu" (location "right_wrist": BROAD is a rigid
// body, the format needs a body location), and the optical reference as extra rows of
// reference/orientation.csv (t,qw,qx,qy,qz,movement) written by WriteBroadReference.
motion::Session BroadSession(const BroadTrial& trial);
motion::Status WriteBroadReference(const BroadTrial& trial, const std::filesystem::path& dir);

// reference/orientation.csv of a session directory: t,qw,qx,qy,qz[,movement].
struct OrientationReference {
  std::vector<double> t;
  std::vector<Eigen::Quaterniond> q;
  std::vector<std::uint8_t> movement;  // all 1 when the column is absent
};
motion::StatusOr<OrientationReference> ReadOrientationReference(
    const std::filesystem::path& session_dir);

// gaitmap example data (mad-lab-fau/gaitmap example_data, MIT): foot IMUs with an optical
// reference per stride. See ../shared/data/gaitmap-example/README.md.
inline constexpr double kGaitmapRateHz = 204.8;
inline constexpr double kGaitmapMocapRateHz = 100.0;

// imu_sample.csv[.xz]: two header rows (sensor, axis), index column, acc (m/s²) and gyr (deg/s)
// per sensor in any column order -> one stream per sensor ("left_sensor", "right_sensor"; locations
// left_foot / right_foot), rad/s, t = index / 204.8 Hz.
motion::StatusOr<std::vector<motion::ImuStream>> ReadGaitmapImu(const std::filesystem::path& file);

struct GaitmapStride {
  int s_id = 0;
  std::string sensor;        // "left_sensor" | "right_sensor"
  long start = 0, end = 0;   // IMU sample indices (mid-stance to mid-stance)
  std::vector<Eigen::Vector3d> reference_m;  // heel marker relative to the stride start, 100 Hz
};

// stride_events_sample.csv + position_sample.csv[.xz] of a gaitmap folder, joined on s_id.
motion::StatusOr<std::vector<GaitmapStride>> ReadGaitmapStrides(const std::filesystem::path& dir);

}  // namespace ambulo::cli::trajectory

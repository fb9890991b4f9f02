// `ambulo simulate`: synthetic sessions from motion/sim written as session directories.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "motion/core/status.h"

namespace ambulo::cli {

struct SimulateOptions {
  std::filesystem::path out_root;  // sessions go to <out_root>/<patient_id>/<session_id>/
  int patients = 2;
  int days = 1;
  std::uint64_t seed = 1;
  double session_minutes = 2.0;
  int sessions_per_day = 3;
  int sensors = 0;                         // 1–4; 0 = per patient from the seed
  std::string start_date = "2026-12-01";   // first day (YYYY-MM-DD, the patients' local date)
  std::string timezone = "America/Los_Angeles";
};

struct SimulatedSession {
  std::filesystem::path dir;
  std::string session_id;
  std::string patient_id;
  std::string start_time;
  std::uint64_t imu_frames = 0;  // all sensors
  std::size_t sensors = 0;
};

struct SimulateSummary {
  std::vector<SimulatedSession> sessions;
  std::uint64_t imu_frames = 0;
};

motion::StatusOr<SimulateSummary> SimulateToDisk(const SimulateOptions& options);

}  // namespace ambulo::cli

// Reads the UCI DSADS copy in shared/data/uci-dsads (dsads_pN.csv.xz) into sessions: one per
// subject × activity, five IMUs (chest = T, right_wrist = RA, left_wrist = LA, right_knee = RL,
// left_knee = LL) at 25 Hz with acc (m/s²), gyro (rad/s) and mag (the release's Earth-field-
// normalised units × 50 µT, an approximation of µT), and one label covering the recording.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "motion/core/session.h"
#include "motion/core/status.h"

namespace ambulo::cli::activity {

// Typical Earth field used to turn the normalised magnetometer into µT.
inline constexpr double kDsadsMagScaleUt = 50.0;

// Decompresses an .xz file into memory.
motion::StatusOr<std::string> ReadXzFile(const std::filesystem::path& path);

// Parses the text of one dsads_pN.csv (header + rows "activity,segment,45 values") of subject
// `subject` ("p1") into one session per activity, in activity id order.
motion::StatusOr<std::vector<motion::Session>> ParseDsadsSubject(std::string_view text,
                                                                 std::string_view subject);

// All subjects found in `dir` (dsads_p*.csv.xz), in subject order; `subjects` restricts the
// set when not empty.
motion::StatusOr<std::vector<motion::Session>> ReadDsadsDir(const std::filesystem::path& dir,
                                                            const std::vector<std::string>& subjects);

// A deterministic UUID-formatted id for a name (FNV-1a based, version nibble 8).
std::string NameUuid(std::string_view name);

}  // namespace ambulo::cli::activity

// Importers for the public context datasets in ../shared/data (see their README.md files):
// UCI Wireless Indoor Localization, UJIIndoorLoc (validation split) and ExtraSensory. Each turns
// a dataset folder into context-only sessions (Wi-Fi, audio features, time, context labels).
#pragma once

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "clients/command_util.h"  // FindSessionDirs
#include "motion/core/session.h"
#include "motion/core/status.h"

namespace ambulo::cli::context {

// A session as imported. Context datasets carry no IMU, so `session.imus` is empty.
// `synthetic_clock` marks datasets without real timestamps (UCI): their t is a row counter and
// the time-of-day member must not see it (written as "synthetic_clock": true in session.json).
struct ImportedSession {
  motion::Session session;
  bool synthetic_clock = false;
};

// The whole file, decompressed when the name ends in .gz (zlib) or .xz (liblzma).
motion::StatusOr<std::string> ReadMaybeCompressed(const std::filesystem::path& file);

// A stable UUID-formatted id derived from `name` (SHA-256, version nibble 5).
std::string NameUuid(std::string_view name);

// UCI: one session, one scan per row at t = row index (s), 7 access points with synthetic BSSIDs
// 02:00:00:00:00:0j, contexts room1 … room4.
motion::StatusOr<std::vector<ImportedSession>> ImportUciWifi(const std::filesystem::path& dir);

// UJIIndoorLoc validation split: one session per PHONEID (patient_id "phone<ID>"), one scan per
// row at its TIMESTAMP (rows with equal timestamps are spaced 1 ms apart so that every row stays
// its own scan), +100 (not detected) dropped, WAPnnn written as BSSID 02:00:00:00:0n:nn. `target`: "building" (b0 … b2), "floor" (f0 … f4)
// or "building_floor" (b0_f1 …).
motion::StatusOr<std::vector<ImportedSession>> ImportUjiIndoorLoc(const std::filesystem::path& dir,
                                                                  std::string_view target);

// ExtraSensory: one session per user file. Contexts from the location-like labels: LOC_home→home,
// LOC_main_workplace→workplace, AT_SCHOOL/IN_CLASS→school, IN_A_CAR→car, ON_A_BUS→bus,
// AT_THE_GYM→gym, FIX_restaurant→restaurant, OR_outside→outside; one label row [t, t+60) per
// minute where exactly one context applies. Audio: the 26 MFCC summaries as mfcc<i>_mean/_std,
// one row at the minute's t where all are present. Activity from the posture labels when exactly
// one applies (lying_down, sitting, standing, walking, running, cycling), else "unknown".
// Timezone America/Los_Angeles (the study ran in San Diego).
motion::StatusOr<std::vector<ImportedSession>> ImportExtraSensory(const std::filesystem::path& dir);

// Writes a context-only session directory: session.json (+ synthetic_clock), wifi.csv, audio.csv,
// labels.csv, each when non-empty; IMUs too if the session has any.
motion::Status WriteImportedSession(const ImportedSession& s, const std::filesystem::path& dir);

// Reads session.json, wifi.csv, audio.csv and labels.csv of one session directory with the
// storage/format parsers (the IMU files are not needed for context and are not read).
motion::StatusOr<ImportedSession> ReadContextSession(const std::filesystem::path& dir);

}  // namespace ambulo::cli::context

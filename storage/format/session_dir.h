// Reading and writing session directories (shared/design/session-format.md, version 1).
//
// Readers are strict: the first bad value is reported with its file, line (1-based, the header is
// line 1) and column name, e.g. "imu/right_wrist.csv:17: column gz: not a number: 'abc'".
// Unknown JSON keys and unknown trailing CSV columns are ignored. Writers emit floats with enough
// digits for a bit-exact float32 round trip (%.9g) and times with %.17g.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>

#include "motion/core/session.h"
#include "motion/core/status.h"

namespace ambulo::storage::format {

// Parses one file's text. `file_name` is only used in error messages.
motion::StatusOr<motion::SessionMeta> ParseSessionJson(std::string_view text);
motion::StatusOr<motion::ImuStream> ParseImuCsv(std::string_view text, std::string_view file_name);
motion::StatusOr<std::vector<motion::WifiObservation>> ParseWifiCsv(std::string_view text);
motion::StatusOr<motion::AudioFeatures> ParseAudioCsv(std::string_view text);
motion::StatusOr<std::vector<motion::SkeletonSample>> ParseSkeletonCsv(std::string_view text);
motion::StatusOr<std::vector<motion::HandSample>> ParseHandCsv(std::string_view text);
motion::StatusOr<std::vector<motion::Label>> ParseLabelsCsv(std::string_view text);

// Serializers, the inverse of the parsers.
std::string SessionJsonText(const motion::SessionMeta& meta);
std::string ImuCsvText(const motion::ImuStream& imu);
std::string WifiCsvText(const std::vector<motion::WifiObservation>& wifi);
std::string AudioCsvText(const motion::AudioFeatures& audio);
std::string SkeletonCsvText(const std::vector<motion::SkeletonSample>& skeleton);
std::string HandCsvText(const std::vector<motion::HandSample>& hand);
std::string LabelsCsvText(const std::vector<motion::Label>& labels);

// Whole directories. ReadSessionDir validates (motion::ValidateSession) before returning; IMU
// streams get sensor_id/location/rate_hz from session.json. WriteSessionDir creates `dir` and
// writes every non-empty stream.
motion::StatusOr<motion::Session> ReadSessionDir(const std::filesystem::path& dir);
motion::Status WriteSessionDir(const motion::Session& session, const std::filesystem::path& dir);

// RFC 3339 "2026-12-01T08:00:00Z" (fractional seconds and numeric offsets accepted) <-> µs since
// the Unix epoch. Formatting always writes UTC with a trailing Z.
motion::StatusOr<std::int64_t> ParseRfc3339(std::string_view text);
std::string FormatRfc3339(std::int64_t unix_us);

}  // namespace ambulo::storage::format

// storage/db/query: the read side of the derived results for dashboards, researchers and the
// CLI (issue 7, point 3). Plain structs, no protobuf: the gateway maps them onto
// ambulo.v1.QueryService messages.
//
// Conventions
//   - Times are microseconds since the Unix epoch (UTC); days are "YYYY-MM-DD" local dates in
//     the patient's zone (daily_summaries.day); every result carries the patient's zone.
//   - Pagination is keyset: each function takes the key of the last row already returned (the
//     Cursor types below; default = from the start) and at most `limit` rows; it fetches
//     limit + 1 to tell whether more follow (`more`). The gateway turns cursors into opaque
//     page tokens.
//   - Access control is not done here: callers resolve the patient (ResolvePatient) and check
//     its studies against the user's before reading.
//   - Every statement is prepared and parameterised (statement names start with "query_").
//
// Thread-safety: as the Connection (one thread at a time).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "motion/core/status.h"
#include "storage/db/connection.h"

namespace ambulo::storage::db {

struct PatientRef {
  std::string patient_id;
  std::string pseudonym;
  std::string timezone;
  std::vector<std::string> studies;  // sorted
};

// Looks a patient up by id, or by pseudonym when `by_pseudonym`. NOT_FOUND if unknown.
motion::StatusOr<PatientRef> ResolvePatient(Connection& conn, std::string_view id,
                                            bool by_pseudonym);

// NOT_FOUND if the study does not exist.
motion::Status CheckStudyExists(Connection& conn, std::string_view study_id);
// All study ids, sorted (for admins).
motion::StatusOr<std::vector<std::string>> ListStudyIds(Connection& conn);

struct MinutesRow {
  std::string activity;
  std::string context;
  double minutes = 0.0;
};

struct DailySummaryRow {
  std::string patient_id;
  std::string pseudonym;
  std::string day;  // YYYY-MM-DD
  std::string timezone;
  std::vector<MinutesRow> minutes;  // sorted by (context, activity)
  std::vector<std::pair<std::string, double>> context_minutes;  // sorted by context
  double recorded_minutes = 0.0;
  std::optional<double> longest_immobile_s;
  std::int32_t sessions = 0;
  std::string model_version;  // detail->>'model_version', may be empty
};

struct AlertRow {
  std::int64_t alert_id = 0;
  std::string patient_id;
  std::string pseudonym;
  std::string timezone;
  std::string kind;
  std::string state;
  std::string severity;
  std::int64_t at_us = 0;
  std::optional<std::int64_t> evidence_start_us;
  std::optional<std::int64_t> evidence_end_us;
  std::string session_id;   // empty if none
  std::string message;      // detail->>'message'
  std::string detail_json;  // the whole detail object
};

struct PatientOverviewRow {
  std::string patient_id;
  std::string pseudonym;
  std::string timezone;
  std::optional<std::int64_t> last_upload_us;  // latest session created_at
  std::optional<DailySummaryRow> today;        // the summary of today in the patient's zone
  std::vector<AlertRow> open_alerts;           // newest first, at most kOpenAlertsPerPatient
};
inline constexpr int kOpenAlertsPerPatient = 20;

// Patients of `study_id` ordered by the id the caller sees (pseudonym when `by_pseudonym`),
// starting after `after` (that id; empty = from the start).
struct PatientPage {
  std::vector<PatientOverviewRow> patients;
  bool more = false;
};
motion::StatusOr<PatientPage> ListStudyPatients(Connection& conn, std::string_view study_id,
                                                bool by_pseudonym, std::string_view after,
                                                int limit);

struct TimelineCursor {
  bool done = false;             // this list is exhausted: return no rows of it
  std::int64_t start_us = 0;     // last returned row's start ...
  std::string session_id;        // ... and session (the primary key order); empty = start
};

struct BoutRow {
  std::int64_t start_us = 0;
  std::int64_t end_us = 0;
  std::string activity;
  std::string context;
  std::optional<double> confidence;
  std::string session_id;
  std::string model_version;
};

struct ContextRow {
  std::int64_t start_us = 0;
  std::int64_t end_us = 0;
  std::string context;
  std::optional<double> confidence;
  std::string session_id;
  std::string model_version;
};

struct TimelinePage {
  std::vector<BoutRow> bouts;
  std::vector<ContextRow> contexts;
  bool more_bouts = false;
  bool more_contexts = false;
};

// Bouts and context segments of the patient that overlap [start_us, end_us), each ordered by
// (start, session), each list paged separately with `limit` rows. The scan starts at
// start_us - (the patient's longest bout/segment), found by one index probe, so its cost is that
// of the rows in range, not of the patient's history (see 0004_access.sql).
motion::StatusOr<TimelinePage> GetTimeline(Connection& conn, std::string_view patient_id,
                                           std::int64_t start_us, std::int64_t end_us,
                                           const TimelineCursor& bouts,
                                           const TimelineCursor& contexts, int limit);

// The same rows found without the duration bound (every row that starts before end_us is
// visited): the naive statement, kept as the benchmark baseline.
motion::StatusOr<TimelinePage> GetTimelineNaive(Connection& conn, std::string_view patient_id,
                                                std::int64_t start_us, std::int64_t end_us,
                                                const TimelineCursor& bouts,
                                                const TimelineCursor& contexts, int limit);

// Summaries of days from_day..to_day (inclusive, "YYYY-MM-DD"), ascending, after `after_day`.
struct DailyPage {
  std::vector<DailySummaryRow> summaries;
  bool more = false;
};
motion::StatusOr<DailyPage> GetDailySummaries(Connection& conn, std::string_view patient_id,
                                              std::string_view from_day, std::string_view to_day,
                                              std::string_view after_day, int limit);

struct AlertFilter {
  std::string study_id;    // the study's patients (empty: patient_id must be set)
  std::string patient_id;  // one patient (real id)
  std::string state;       // "" = any
};
struct AlertCursor {
  std::int64_t at_us = 0;        // last returned alert's time ...
  std::int64_t alert_id = 0;     // ... and id; alert_id 0 = from the newest
};
struct AlertPage {
  std::vector<AlertRow> alerts;
  bool more = false;
};
// Newest first.
motion::StatusOr<AlertPage> ListAlerts(Connection& conn, const AlertFilter& filter,
                                       const AlertCursor& after, int limit);

struct StreamQualityRow {
  std::string stream;
  std::int64_t frames = 0;
  double nominal_rate_hz = 0.0;
  double effective_rate_hz = 0.0;
  std::int32_t gaps = 0;
  double longest_gap_s = 0.0;
};
struct CalibrationRow {
  std::string sensor_id;
  double qw = 1.0, qx = 0.0, qy = 0.0, qz = 0.0;
  double angle_deg = 0.0;
  double residual_deg = 0.0;
  std::string status;
  std::string method;
};
struct TrajectoryRow {
  std::string sensor_id;
  std::string method;
  std::vector<double> final_position_m;
  double distance_m = 0.0;
  std::vector<double> xyz_m;
  std::int64_t start_us = 0;
  std::int64_t end_us = 0;
  double stationary_fraction = 0.0;
};
struct SessionDetailRow {
  std::string session_id;
  std::string patient_id;
  std::string pseudonym;
  std::string timezone;
  std::int64_t start_us = 0;
  std::int64_t end_us = 0;        // start + the latest chunk end
  std::string session_state;      // "receiving" | "complete"
  std::string job_state;          // latest process_session job: "queued" | ... ; "" if none
  std::string job_error;          // jobs.last_error
  std::vector<StreamQualityRow> quality;
  std::vector<CalibrationRow> calibrations;
  std::vector<TrajectoryRow> trajectories;
};
// INVALID_ARGUMENT if `session_id` is not a UUID, NOT_FOUND if unknown.
motion::StatusOr<SessionDetailRow> GetSessionDetail(Connection& conn, std::string_view session_id);

struct CohortRow {
  std::string day;
  std::string activity;
  std::int32_t patients = 0;  // patients of the study with a summary that day
  double mean_minutes = 0.0;
  double median_minutes = 0.0;
  double q1_minutes = 0.0;
  double q3_minutes = 0.0;
};
struct CohortCursor {
  std::string day;       // last returned row's day ...
  std::string activity;  // ... and activity; day "" = from the start
};
struct CohortPage {
  std::vector<CohortRow> rows;
  bool more = false;
};
// Per day and activity over the study's patients that have a summary that day: minutes of the
// activity (0 for a patient without it that day), mean and quartiles (linear interpolation,
// percentile_cont). Ordered by (day, activity).
motion::StatusOr<CohortPage> GetCohort(Connection& conn, std::string_view study_id,
                                       std::string_view from_day, std::string_view to_day,
                                       const CohortCursor& after, int limit);

// Validates "YYYY-MM-DD" (a real calendar date); INVALID_ARGUMENT naming `field` otherwise.
motion::Status ValidateDay(std::string_view day, std::string_view field);

// Parses PostgreSQL's text form of a one-dimensional array ("{a,\"b c\",NULL}"); NULL elements
// become empty strings. INVALID_ARGUMENT on malformed input.
motion::StatusOr<std::vector<std::string>> ParseTextArray(std::string_view text);

}  // namespace ambulo::storage::db

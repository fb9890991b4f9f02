// The query API (ambulo.v1.QueryService) independent of transport: the gRPC service
// (query_service.h) and the HTTP JSON routes (query_http.h) both call these methods, so both
// give the same data, errors and audit entries.
//
// Access control (issue 7, point 4)
//   - admins read every study and see real patient ids;
//   - clinicians read their studies (user_studies) and see real ids;
//   - researchers read their studies and see pseudonyms only: patient ids in responses are
//     patients.pseudonym and patient ids in requests are taken as pseudonyms (a real id is
//     unknown to them).
//   A study or patient outside the user's studies is PERMISSION_DENIED (an unknown patient too,
//   for non-admins, so that ids cannot be probed); the denial is audited as
//   "query.<Method>.denied".
//
// Audit: every successful read writes one audit_log row per patient whose data it returns
// (action "query.<Method>", actor "user:<id>", the study when the request names one) in the
// same transaction as the read; the response is only returned once that committed.
//
// Pagination: page_size 0 means the method's default, larger than the maximum is clamped
// (kPageSizes); page tokens are opaque (base64url of the method and the keyset cursor) and a
// token of another method is INVALID_ARGUMENT. GetTimeline pages bouts and contexts separately
// with the same size; the next token continues whichever lists have more.
//
// Thread-safety: all methods are thread-safe (each takes its own pooled connection).
#pragma once

#include <string>
#include <string_view>

#include "ambulo/v1/query.pb.h"
#include "gateway/query_auth.h"
#include "gateway/rate_limiter.h"
#include "motion/core/status.h"
#include "storage/db/pool.h"
#include "storage/db/query.h"

namespace ambulo::gateway {

struct PageSizes {
  int default_size;
  int max_size;
};
inline constexpr PageSizes kPatientPage{50, 500};
inline constexpr PageSizes kTimelinePage{500, 5000};
inline constexpr PageSizes kDailyPage{31, 366};
inline constexpr PageSizes kAlertPage{50, 500};
inline constexpr PageSizes kCohortPage{500, 5000};

// The page size to use for a request's page_size (0 = default; clamped to the maximum).
int EffectivePageSize(std::uint32_t requested, PageSizes sizes);

// Opaque page tokens: base64url(method \x1f field \x1f field ...).
std::string EncodePageToken(std::string_view method, const std::vector<std::string>& fields);
// INVALID_ARGUMENT unless `token` was made by EncodePageToken for `method` with `n` fields.
motion::StatusOr<std::vector<std::string>> DecodePageToken(std::string_view token,
                                                           std::string_view method, std::size_t n);

struct QueryOptions {
  double rate_limit = 0.0;  // requests/s per user (0 = unlimited)
  double rate_burst = 0.0;  // 0 = max(1, 2 x rate)
  // true: a read returns only once its audit entries are on disk (one fsync per request);
  // false: db::UseAsyncCommit (entries written in the same transaction, flushed within ~0.6 s).
  bool audit_synchronous_commit = true;
};

class QueryApi {
 public:
  // `pool` and `auth` must outlive this object.
  QueryApi(storage::db::Pool* pool, UserAuthenticator* auth, QueryOptions options = {});

  // Authentication plus the per-user rate limit (RESOURCE_EXHAUSTED "rate limit ...").
  motion::StatusOr<QueryUser> Authenticate(std::string_view authorization);

  motion::StatusOr<ambulo::v1::ListPatientsResponse> ListPatients(
      const QueryUser& user, const ambulo::v1::ListPatientsRequest& request);
  motion::StatusOr<ambulo::v1::GetTimelineResponse> GetTimeline(
      const QueryUser& user, const ambulo::v1::GetTimelineRequest& request);
  motion::StatusOr<ambulo::v1::GetDailySummariesResponse> GetDailySummaries(
      const QueryUser& user, const ambulo::v1::GetDailySummariesRequest& request);
  motion::StatusOr<ambulo::v1::ListAlertsResponse> ListAlerts(
      const QueryUser& user, const ambulo::v1::ListAlertsRequest& request);
  motion::StatusOr<ambulo::v1::SessionDetail> GetSession(
      const QueryUser& user, const ambulo::v1::GetSessionRequest& request);
  motion::StatusOr<ambulo::v1::GetCohortResponse> GetCohort(
      const QueryUser& user, const ambulo::v1::GetCohortRequest& request);
  motion::StatusOr<ambulo::v1::WhoAmIResponse> WhoAmI(const QueryUser& user,
                                                      const ambulo::v1::WhoAmIRequest& request);

 private:
  // The patient a request names, after the access check (see the header comment).
  motion::StatusOr<storage::db::PatientRef> Patient(storage::db::Connection& conn,
                                                    const QueryUser& user, std::string_view method,
                                                    std::string_view id);
  motion::Status Study(storage::db::Connection& conn, const QueryUser& user,
                       std::string_view method, const std::string& study_id);
  // A transaction for a read and its audit entries (commit mode per QueryOptions).
  motion::StatusOr<storage::db::Transaction> Begin(storage::db::Connection& conn);
  motion::Status Deny(storage::db::Connection& conn, const QueryUser& user,
                      std::string_view method, std::string_view patient_id,
                      std::string_view study_id, std::string message);

  storage::db::Pool* pool_;
  UserAuthenticator* auth_;
  QueryOptions options_;
  RateLimiter limiter_;
};

}  // namespace ambulo::gateway

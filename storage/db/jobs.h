// The job queue (table `jobs`): many workers claim safely with FOR UPDATE SKIP LOCKED.
//
// Life of a job: 'queued' (run_after <= now() makes it eligible) -> Claim -> 'running' with a
// lease (lease_owner, lease_expires_at); the worker calls Heartbeat to extend the lease, then
// Complete ('done') or Fail. Fail re-queues with exponential backoff
// (run_after = now + min(base_s * 2^attempts, max_backoff_s)) while attempts < max_attempts,
// else ends in 'failed' with the reason in last_error. A job whose lease expired (the worker
// died) is claimable again by anyone; if it already used all its attempts, Claim marks it
// 'failed' ("lease expired") instead. `attempts` counts claims.
//
// Heartbeat/Complete/Fail check that `worker_id` still holds the lease: FAILED_PRECONDITION if
// it was lost (expired and reclaimed), NOT_FOUND for an unknown job.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "motion/core/status.h"
#include "storage/db/connection.h"

namespace ambulo::storage::db {

struct NewJob {
  std::string kind = {};        // e.g. "process_session"
  std::string session_id = {};  // optional ("" = NULL)
  std::string patient_id = {};  // optional ("" = NULL)
  std::string payload_json = "{}";
  int max_attempts = 5;
  double delay_s = 0.0;  // run_after = now() + delay_s
};

struct Job {
  std::int64_t job_id = 0;
  std::string kind = {};
  std::string session_id = {};  // "" if NULL
  std::string patient_id = {};  // "" if NULL
  std::string payload_json = {};
  std::string state = {};  // "queued" | "running" | "done" | "failed"
  int attempts = 0;
  int max_attempts = 0;
  std::string lease_owner = {};
  std::string last_error = {};
};

struct RetryPolicy {
  double base_s = 2.0;           // backoff after the first failed attempt is base_s * 2
  double max_backoff_s = 600.0;  // cap
};

// Returns the new job id.
motion::StatusOr<std::int64_t> Enqueue(Connection& conn, const NewJob& job);

// Claims the oldest eligible job of one of `kinds` (all kinds if empty) for `lease_s` seconds;
// std::nullopt if none is eligible. Eligible: queued with run_after <= now(), or running with an
// expired lease. Safe under any number of concurrent claimers (never hands a job to two).
motion::StatusOr<std::optional<Job>> Claim(Connection& conn, std::string_view worker_id,
                                           const std::vector<std::string>& kinds, double lease_s);

// Extends the lease to now() + lease_s.
motion::Status Heartbeat(Connection& conn, std::int64_t job_id, std::string_view worker_id,
                         double lease_s);
// Marks the job done.
motion::Status Complete(Connection& conn, std::int64_t job_id, std::string_view worker_id);
// Records `error`; returns the new state: "queued" (will retry) or "failed" (gave up).
motion::StatusOr<std::string> Fail(Connection& conn, std::int64_t job_id,
                                   std::string_view worker_id, std::string_view error,
                                   const RetryPolicy& policy = RetryPolicy());

// Ends the job as 'failed' with `error` now, without further retries (the input is bad and a
// retry cannot help). Same lease checks as Fail.
motion::Status FailPermanently(Connection& conn, std::int64_t job_id, std::string_view worker_id,
                               std::string_view error);

// NOT_FOUND for an unknown job.
motion::StatusOr<Job> GetJob(Connection& conn, std::int64_t job_id);

// Jobs in state 'queued' (of `kind`, or all if empty), for metrics.
motion::StatusOr<std::int64_t> QueueDepth(Connection& conn, std::string_view kind = "");
// Seconds since the oldest queued job became eligible (now() - min(run_after) over queued jobs
// with run_after <= now()); 0 if there is none.
motion::StatusOr<double> OldestQueuedAgeSeconds(Connection& conn, std::string_view kind = "");

// Workers LISTEN on this channel: a trigger (0003_pipeline) notifies it with the job kind
// whenever a job becomes queued, so an idle worker claims it without waiting for its poll.
inline constexpr const char* kJobsNotifyChannel = "ambulo_jobs";

// Records the outcome of the job's current run (a JSON object, e.g. per-step statuses of the
// pipeline) in jobs.result; kept across retries until overwritten. NOT_FOUND for an unknown job.
motion::Status SetJobResult(Connection& conn, std::int64_t job_id, std::string_view result_json);
// jobs.result as JSON text ("" when NULL).
motion::StatusOr<std::string> GetJobResult(Connection& conn, std::int64_t job_id);

// Which complete sessions to reprocess: any combination of a patient, a study (its enrolled
// patients) and a session start-time range [from, to) (RFC 3339; "" = open).
struct ReprocessFilter {
  std::string patient_id;
  std::string study_id;
  std::string from;
  std::string to;
};

// (Re)queues the 'process_session' job of every complete session matching `filter`: the
// existing job of a session is reset (queued, attempts 0, run now, no lease, no error); a
// session without one gets a new job. A job that is running loses its lease, so its worker's
// Complete fails and nothing it computed is committed; the job is re-run with the current
// models. INVALID_ARGUMENT when neither a patient nor a study is given. Returns how many jobs
// were queued.
motion::StatusOr<std::int64_t> RequeueSessions(Connection& conn, const ReprocessFilter& filter);

// The newest 'process_session' job of a session; NOT_FOUND if there is none.
motion::StatusOr<Job> SessionJob(Connection& conn, std::string_view session_id);

}  // namespace ambulo::storage::db

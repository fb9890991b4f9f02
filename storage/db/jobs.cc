#include "storage/db/jobs.h"

namespace ambulo::storage::db {
namespace {

using motion::Status;
using motion::StatusOr;

constexpr std::string_view kJobColumns =
    "job_id, kind, COALESCE(session_id::text, ''), COALESCE(patient_id, ''), payload::text, "
    "state, attempts, max_attempts, COALESCE(lease_owner, ''), COALESCE(last_error, '')";

Job JobFromRow(const Result& r, int row) {
  Job j;
  j.job_id = r.GetInt64(row, 0);
  j.kind = r.GetString(row, 1);
  j.session_id = r.GetString(row, 2);
  j.patient_id = r.GetString(row, 3);
  j.payload_json = r.GetString(row, 4);
  j.state = r.GetString(row, 5);
  j.attempts = static_cast<int>(r.GetInt64(row, 6));
  j.max_attempts = static_cast<int>(r.GetInt64(row, 7));
  j.lease_owner = r.GetString(row, 8);
  j.last_error = r.GetString(row, 9);
  return j;
}

// After an UPDATE guarded by the lease matched nothing: say why.
Status LeaseLost(Connection& conn, std::int64_t job_id, std::string_view worker_id) {
  AMBULO_ASSIGN_OR_RETURN(Result r,
                          conn.Prepared("jobs_lease_check",
                                        "SELECT state, COALESCE(lease_owner, '') FROM jobs "
                                        "WHERE job_id = $1",
                                        Params().Int8(job_id)));
  if (r.rows() == 0) return motion::NotFound("unknown job " + std::to_string(job_id));
  return motion::FailedPrecondition("job " + std::to_string(job_id) + " is " + r.GetString(0, 0) +
                                    " with lease owner '" + r.GetString(0, 1) + "', not held by '" +
                                    std::string(worker_id) + "'");
}

}  // namespace

StatusOr<std::int64_t> Enqueue(Connection& conn, const NewJob& job) {
  if (job.kind.empty()) return motion::InvalidArgument("job kind is empty");
  Params p;
  p.Text(job.kind);
  if (job.session_id.empty())
    p.Null();
  else
    p.Text(job.session_id);
  if (job.patient_id.empty())
    p.Null();
  else
    p.Text(job.patient_id);
  p.Text(job.payload_json.empty() ? "{}" : job.payload_json)
      .Int4(job.max_attempts)
      .Float8(job.delay_s);
  AMBULO_ASSIGN_OR_RETURN(
      Result r, conn.Prepared("jobs_enqueue",
                              "INSERT INTO jobs (kind, session_id, patient_id, payload, "
                              "max_attempts, run_after) VALUES ($1::text, $2::uuid, $3::text, "
                              "$4::jsonb, $5, now() + make_interval(secs => $6)) "
                              "RETURNING job_id",
                              p));
  return r.GetInt64(0, 0);
}

StatusOr<std::optional<Job>> Claim(Connection& conn, std::string_view worker_id,
                                   const std::vector<std::string>& kinds, double lease_s) {
  if (worker_id.empty()) return motion::InvalidArgument("worker_id is empty");
  // Jobs whose last lease expired after their final attempt give up here.
  AMBULO_RETURN_IF_ERROR(
      conn.Prepared("jobs_expire_exhausted",
                    "UPDATE jobs SET state = 'failed', updated_at = now(), "
                    "lease_expires_at = NULL, "
                    "last_error = 'lease expired after ' || attempts || ' attempt(s); last "
                    "owner ' || COALESCE(lease_owner, '?') || "
                    "COALESCE('; last error: ' || last_error, '') "
                    "WHERE state = 'running' AND lease_expires_at < now() "
                    "AND attempts >= max_attempts",
                    Params())
          .status());
  const std::string sql =
      "UPDATE jobs SET state = 'running', attempts = attempts + 1, lease_owner = $1::text, "
      "lease_expires_at = now() + make_interval(secs => $2), updated_at = now() "
      "WHERE job_id = (SELECT job_id FROM jobs "
      "  WHERE ((state = 'queued' AND run_after <= now()) "
      "      OR (state = 'running' AND lease_expires_at < now() AND attempts < max_attempts)) "
      "    AND (cardinality($3::text[]) = 0 OR kind = ANY($3::text[])) "
      "  ORDER BY run_after, job_id LIMIT 1 FOR UPDATE SKIP LOCKED) "
      "RETURNING " +
      std::string(kJobColumns);
  AMBULO_ASSIGN_OR_RETURN(
      Result r,
      conn.Prepared("jobs_claim", sql, Params().Text(worker_id).Float8(lease_s).TextArray(kinds)));
  if (r.rows() == 0) return std::optional<Job>();
  return std::optional<Job>(JobFromRow(r, 0));
}

Status Heartbeat(Connection& conn, std::int64_t job_id, std::string_view worker_id,
                 double lease_s) {
  AMBULO_ASSIGN_OR_RETURN(
      Result r, conn.Prepared("jobs_heartbeat",
                              "UPDATE jobs SET lease_expires_at = now() + make_interval(secs => "
                              "$3), updated_at = now() WHERE job_id = $1 AND state = 'running' "
                              "AND lease_owner = $2::text",
                              Params().Int8(job_id).Text(worker_id).Float8(lease_s)));
  if (r.affected() == 0) return LeaseLost(conn, job_id, worker_id);
  return Status::Ok();
}

Status Complete(Connection& conn, std::int64_t job_id, std::string_view worker_id) {
  AMBULO_ASSIGN_OR_RETURN(
      Result r, conn.Prepared("jobs_complete",
                              "UPDATE jobs SET state = 'done', lease_expires_at = NULL, "
                              "updated_at = now() WHERE job_id = $1 AND state = 'running' "
                              "AND lease_owner = $2::text",
                              Params().Int8(job_id).Text(worker_id)));
  if (r.affected() == 0) return LeaseLost(conn, job_id, worker_id);
  return Status::Ok();
}

StatusOr<std::string> Fail(Connection& conn, std::int64_t job_id, std::string_view worker_id,
                           std::string_view error, const RetryPolicy& policy) {
  AMBULO_ASSIGN_OR_RETURN(
      Result r,
      conn.Prepared("jobs_fail",
                    "UPDATE jobs SET "
                    "state = CASE WHEN attempts >= max_attempts THEN 'failed' ELSE 'queued' END, "
                    "run_after = CASE WHEN attempts >= max_attempts THEN run_after ELSE now() + "
                    "  make_interval(secs => least($4 * power(2::float8, attempts), $5)) END, "
                    "last_error = $3::text, lease_expires_at = NULL, updated_at = now() "
                    "WHERE job_id = $1 AND state = 'running' AND lease_owner = $2::text "
                    "RETURNING state",
                    Params()
                        .Int8(job_id)
                        .Text(worker_id)
                        .Text(error)
                        .Float8(policy.base_s)
                        .Float8(policy.max_backoff_s)));
  if (r.rows() == 0) return LeaseLost(conn, job_id, worker_id);
  return r.GetString(0, 0);
}

Status FailPermanently(Connection& conn, std::int64_t job_id, std::string_view worker_id,
                       std::string_view error) {
  AMBULO_ASSIGN_OR_RETURN(
      Result r, conn.Prepared("jobs_fail_permanently",
                              "UPDATE jobs SET state = 'failed', last_error = $3::text, "
                              "lease_expires_at = NULL, updated_at = now() "
                              "WHERE job_id = $1 AND state = 'running' AND lease_owner = $2::text",
                              Params().Int8(job_id).Text(worker_id).Text(error)));
  if (r.affected() == 0) return LeaseLost(conn, job_id, worker_id);
  return Status::Ok();
}

StatusOr<Job> GetJob(Connection& conn, std::int64_t job_id) {
  AMBULO_ASSIGN_OR_RETURN(
      Result r, conn.Prepared("jobs_get",
                              "SELECT " + std::string(kJobColumns) + " FROM jobs WHERE job_id = $1",
                              Params().Int8(job_id)));
  if (r.rows() == 0) return motion::NotFound("unknown job " + std::to_string(job_id));
  return JobFromRow(r, 0);
}

StatusOr<std::int64_t> QueueDepth(Connection& conn, std::string_view kind) {
  AMBULO_ASSIGN_OR_RETURN(Result r,
                          conn.Prepared("jobs_queue_depth",
                                        "SELECT count(*) FROM jobs WHERE state = 'queued' "
                                        "AND ($1::text = '' OR kind = $1::text)",
                                        Params().Text(kind)));
  return r.GetInt64(0, 0);
}

StatusOr<double> OldestQueuedAgeSeconds(Connection& conn, std::string_view kind) {
  AMBULO_ASSIGN_OR_RETURN(
      Result r, conn.Prepared("jobs_oldest_age",
                              "SELECT COALESCE(EXTRACT(EPOCH FROM now() - min(run_after)), 0)"
                              "::float8 FROM jobs WHERE state = 'queued' AND run_after <= now() "
                              "AND ($1::text = '' OR kind = $1::text)",
                              Params().Text(kind)));
  return r.GetDouble(0, 0);
}

Status SetJobResult(Connection& conn, std::int64_t job_id, std::string_view result_json) {
  AMBULO_ASSIGN_OR_RETURN(Result r, conn.Prepared("jobs_set_result",
                                                  "UPDATE jobs SET result = $2::jsonb "
                                                  "WHERE job_id = $1",
                                                  Params().Int8(job_id).Text(result_json)));
  if (r.affected() == 0) return motion::NotFound("unknown job " + std::to_string(job_id));
  return Status::Ok();
}

StatusOr<std::string> GetJobResult(Connection& conn, std::int64_t job_id) {
  AMBULO_ASSIGN_OR_RETURN(Result r, conn.Prepared("jobs_get_result",
                                                  "SELECT COALESCE(result::text, '') FROM jobs "
                                                  "WHERE job_id = $1",
                                                  Params().Int8(job_id)));
  if (r.rows() == 0) return motion::NotFound("unknown job " + std::to_string(job_id));
  return r.GetString(0, 0);
}

StatusOr<std::int64_t> RequeueSessions(Connection& conn, const ReprocessFilter& f) {
  if (f.patient_id.empty() && f.study_id.empty()) {
    return motion::InvalidArgument("reprocess needs a patient or a study");
  }
  Params p;
  p.Text(f.patient_id).Text(f.study_id);
  if (f.from.empty())
    p.Null();
  else
    p.Timestamptz(f.from);
  if (f.to.empty())
    p.Null();
  else
    p.Timestamptz(f.to);
  AMBULO_ASSIGN_OR_RETURN(
      Result r,
      conn.Prepared(
          "jobs_requeue_sessions",
          "INSERT INTO jobs (kind, session_id, patient_id) "
          "SELECT 'process_session', s.session_id, s.patient_id FROM sessions s "
          "WHERE s.state = 'complete' "
          "  AND ($1::text = '' OR s.patient_id = $1::text) "
          "  AND ($2::text = '' OR s.patient_id IN (SELECT patient_id FROM study_patients "
          "                                         WHERE study_id = $2::text)) "
          "  AND ($3::timestamptz IS NULL OR s.start_time >= $3::timestamptz) "
          "  AND ($4::timestamptz IS NULL OR s.start_time < $4::timestamptz) "
          "ON CONFLICT (session_id) WHERE kind = 'process_session' DO UPDATE SET "
          "  state = 'queued', attempts = 0, run_after = now(), lease_owner = NULL, "
          "  lease_expires_at = NULL, last_error = NULL, updated_at = now()",
          p));
  return r.affected();
}

StatusOr<Job> SessionJob(Connection& conn, std::string_view session_id) {
  AMBULO_ASSIGN_OR_RETURN(
      Result r, conn.Prepared("jobs_session_job",
                              "SELECT " + std::string(kJobColumns) +
                                  " FROM jobs WHERE session_id = $1::uuid AND kind = "
                                  "'process_session' ORDER BY job_id DESC LIMIT 1",
                              Params().Text(session_id)));
  if (r.rows() == 0) return motion::NotFound("no process_session job for session " +
                                             std::string(session_id));
  return JobFromRow(r, 0);
}

}  // namespace ambulo::storage::db

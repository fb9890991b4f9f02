#include "storage/db/audit.h"

namespace ambulo::storage::db {

motion::Status RecordAudit(Connection& conn, std::string_view actor, std::string_view action,
                           std::string_view patient_id, std::string_view detail_json) {
  if (actor.empty() || action.empty()) {
    return motion::InvalidArgument("audit entry needs an actor and an action");
  }
  Params p;
  p.Text(actor).Text(action);
  if (patient_id.empty())
    p.Null();
  else
    p.Text(patient_id);
  p.Text(detail_json.empty() ? "{}" : detail_json);
  return conn
      .Prepared("audit_record",
                "INSERT INTO audit_log (actor, action, patient_id, detail) "
                "VALUES ($1::text, $2::text, $3::text, $4::jsonb)",
                p)
      .status();
}

motion::Status RecordAuditBatch(Connection& conn, std::string_view actor, std::string_view action,
                                std::string_view study_id,
                                const std::vector<std::string>& patient_ids,
                                std::string_view detail_json) {
  if (actor.empty() || action.empty()) {
    return motion::InvalidArgument("audit entry needs an actor and an action");
  }
  // An empty list records one entry without a patient (NULL from unnest of {NULL}).
  Params p;
  p.Text(actor).Text(action).Text(study_id).TextArray(patient_ids).Text(
      detail_json.empty() ? "{}" : detail_json);
  return conn
      .Prepared("audit_record_batch",
                "INSERT INTO audit_log (actor, action, patient_id, study_id, detail) "
                "SELECT $1::text, $2::text, u.pid, NULLIF($3::text, ''), $5::jsonb FROM "
                "unnest(CASE WHEN cardinality($4::text[]) = 0 THEN ARRAY[NULL::text] "
                "ELSE $4::text[] END) AS u(pid)",
                p)
      .status();
}

motion::Status UseAsyncCommit(Connection& conn) {
  if (!conn.InTransaction()) return motion::FailedPrecondition("UseAsyncCommit outside a transaction");
  return conn.Exec("SET LOCAL synchronous_commit = off");
}

motion::StatusOr<std::vector<AuditEntry>> ListAudit(Connection& conn, const AuditFilter& filter) {
  if (filter.limit < 1) return motion::InvalidArgument("limit must be at least 1");
  AMBULO_ASSIGN_OR_RETURN(
      Result r,
      conn.Prepared("audit_list",
                    "SELECT audit_id, (extract(epoch FROM at) * 1000000)::int8, actor, action, "
                    "COALESCE(patient_id, ''), COALESCE(study_id, ''), detail::text "
                    "FROM audit_log WHERE ($1::text = '' OR patient_id = $1::text) "
                    "AND ($2::text = '' OR actor = $2::text) "
                    "AND at >= 'epoch'::timestamptz + $3::int8 * interval '1 microsecond' "
                    "AND audit_id > $4 ORDER BY audit_id LIMIT $5",
                    Params()
                        .Text(filter.patient_id)
                        .Text(filter.actor)
                        .Int8(filter.since_us)
                        .Int8(filter.after_id)
                        .Int8(filter.limit)));
  std::vector<AuditEntry> out;
  out.reserve(static_cast<std::size_t>(r.rows()));
  for (int i = 0; i < r.rows(); ++i) {
    out.push_back({r.GetInt64(i, 0), r.GetInt64(i, 1), r.GetString(i, 2), r.GetString(i, 3),
                   r.GetString(i, 4), r.GetString(i, 5), r.GetString(i, 6)});
  }
  return out;
}

}  // namespace ambulo::storage::db

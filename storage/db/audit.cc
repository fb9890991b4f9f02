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

}  // namespace ambulo::storage::db

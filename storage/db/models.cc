#include "storage/db/models.h"

namespace ambulo::storage::db {
namespace {

using motion::Status;
using motion::StatusCode;
using motion::StatusOr;

constexpr std::string_view kModelColumns =
    "model_id, kind, version, payload, training_report::text, COALESCE(patient_id, ''), "
    "ambulo_rfc3339(created_at), active, schema_version";

ModelRecord ModelFromRow(const Result& r, int row) {
  ModelRecord m;
  m.model_id = r.GetInt64(row, 0);
  m.kind = r.GetString(row, 1);
  m.version = r.GetString(row, 2);
  m.payload = r.GetBytes(row, 3);
  m.training_report_json = r.GetString(row, 4);
  m.patient_id = r.GetString(row, 5);
  m.created_at = r.GetString(row, 6);
  m.active = r.GetBool(row, 7);
  m.schema_version = static_cast<std::uint32_t>(r.GetInt64(row, 8));
  m.payload_bytes = static_cast<std::int64_t>(m.payload.size());
  return m;
}

}  // namespace

StatusOr<std::int64_t> StoreModel(Connection& conn, const NewModel& model) {
  if (model.kind.empty() || model.version.empty()) {
    return motion::InvalidArgument("model kind and version are required");
  }
  Params p;
  p.Text(model.kind)
      .Text(model.version)
      .Bytea(model.payload)
      .Text(model.training_report_json.empty() ? "{}" : model.training_report_json);
  if (model.patient_id.empty())
    p.Null();
  else
    p.Text(model.patient_id);
  p.Int4(static_cast<std::int32_t>(model.schema_version));
  StatusOr<Result> r =
      conn.Prepared("models_store",
                    "INSERT INTO models (kind, version, payload, training_report, patient_id, "
                    "schema_version) VALUES ($1::text, $2::text, $3, $4::jsonb, $5::text, $6) "
                    "RETURNING model_id",
                    p);
  if (!r.ok() && r.status().code() == StatusCode::kAlreadyExists) {
    return Status(StatusCode::kAlreadyExists,
                  "model " + model.kind + " version " + model.version + " already exists");
  }
  if (!r.ok()) return r.status();
  return r->GetInt64(0, 0);
}

StatusOr<ModelRecord> GetModel(Connection& conn, std::int64_t model_id) {
  AMBULO_ASSIGN_OR_RETURN(Result r, conn.Prepared("models_get",
                                                  "SELECT " + std::string(kModelColumns) +
                                                      " FROM models WHERE model_id = $1",
                                                  Params().Int8(model_id), ResultFormat::kBinary));
  if (r.rows() == 0) return motion::NotFound("unknown model " + std::to_string(model_id));
  return ModelFromRow(r, 0);
}

Status ActivateModel(Connection& conn, std::int64_t model_id) {
  AMBULO_ASSIGN_OR_RETURN(Transaction tx, Transaction::Begin(conn));
  AMBULO_ASSIGN_OR_RETURN(Result m,
                          conn.Prepared("models_activate_get",
                                        "SELECT kind, COALESCE(patient_id, '') FROM models "
                                        "WHERE model_id = $1",
                                        Params().Int8(model_id)));
  if (m.rows() == 0) return motion::NotFound("unknown model " + std::to_string(model_id));
  const std::string kind = m.GetString(0, 0);
  const std::string patient = m.GetString(0, 1);
  // Serialize activations of the same (kind, patient) so the one-active index never trips.
  AMBULO_RETURN_IF_ERROR(
      conn.Prepared("models_activate_lock",
                    "SELECT pg_advisory_xact_lock(hashtextextended($1::text, 7))",
                    Params().Text("models/" + kind + "/" + patient))
          .status());
  AMBULO_RETURN_IF_ERROR(
      conn.Prepared("models_activate_clear",
                    "UPDATE models SET active = false WHERE kind = $1::text "
                    "AND COALESCE(patient_id, '') = $2::text AND active AND model_id <> $3",
                    Params().Text(kind).Text(patient).Int8(model_id))
          .status());
  AMBULO_RETURN_IF_ERROR(conn.Prepared("models_activate_set",
                                       "UPDATE models SET active = true WHERE model_id = $1",
                                       Params().Int8(model_id))
                             .status());
  return tx.Commit();
}

StatusOr<ModelRecord> CurrentModel(Connection& conn, std::string_view kind,
                                   std::string_view patient_id) {
  AMBULO_ASSIGN_OR_RETURN(
      Result r, conn.Prepared("models_current",
                              "SELECT " + std::string(kModelColumns) +
                                  " FROM models WHERE kind = $1::text AND active "
                                  "AND (patient_id IS NULL OR patient_id = NULLIF($2::text, '')) "
                                  "ORDER BY (patient_id IS NULL) LIMIT 1",
                              Params().Text(kind).Text(patient_id), ResultFormat::kBinary));
  if (r.rows() == 0) {
    return motion::NotFound("no active " + std::string(kind) + " model" +
                            (patient_id.empty() ? "" : " for patient " + std::string(patient_id)));
  }
  return ModelFromRow(r, 0);
}

StatusOr<std::vector<ModelRecord>> ListModels(Connection& conn, std::string_view kind) {
  AMBULO_ASSIGN_OR_RETURN(
      Result r, conn.Prepared("models_list",
                              "SELECT model_id, kind, version, training_report::text, "
                              "COALESCE(patient_id, ''), ambulo_rfc3339(created_at), active, "
                              "octet_length(payload)::int8, schema_version FROM models "
                              "WHERE $1::text = '' OR kind = $1::text "
                              "ORDER BY created_at DESC, model_id DESC",
                              Params().Text(kind), ResultFormat::kBinary));
  std::vector<ModelRecord> out;
  for (int i = 0; i < r.rows(); ++i) {
    ModelRecord m;
    m.model_id = r.GetInt64(i, 0);
    m.kind = r.GetString(i, 1);
    m.version = r.GetString(i, 2);
    m.training_report_json = r.GetString(i, 3);
    m.patient_id = r.GetString(i, 4);
    m.created_at = r.GetString(i, 5);
    m.active = r.GetBool(i, 6);
    m.payload_bytes = r.GetInt64(i, 7);
    m.schema_version = static_cast<std::uint32_t>(r.GetInt64(i, 8));
    out.push_back(std::move(m));
  }
  return out;
}

}  // namespace ambulo::storage::db

// Trained models (table `models`): versioned payloads with a training report; at most one active
// model per (kind, patient) — patient-specific models (patient_id set) override the global one
// (patient_id NULL) for that patient.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "motion/core/status.h"
#include "storage/db/connection.h"

namespace ambulo::storage::db {

struct NewModel {
  std::string kind = {};     // e.g. "activity_classifier"
  std::string version = {};  // free text, unique per (kind, patient)
  std::string payload = {};  // serialized model bytes
  std::string training_report_json = "{}";
  std::string patient_id = {};  // "" = global model
  std::uint32_t schema_version = 0;  // ambulo.v1.Model.schema_version of the payload
};

struct ModelRecord {
  std::int64_t model_id = 0;
  std::string kind = {};
  std::string version = {};
  std::string payload = {};
  std::string training_report_json = {};
  std::string patient_id = {};  // "" = global
  std::string created_at = {};  // RFC 3339 UTC
  bool active = false;
  std::uint32_t schema_version = 0;
  std::int64_t payload_bytes = 0;  // size of payload (ListModels leaves payload empty)
};

// Stores a new (inactive) model; ALREADY_EXISTS if (kind, patient, version) exists.
motion::StatusOr<std::int64_t> StoreModel(Connection& conn, const NewModel& model);
// NOT_FOUND for an unknown id.
motion::StatusOr<ModelRecord> GetModel(Connection& conn, std::int64_t model_id);
// Makes the model the active one of its (kind, patient), deactivating the previous one,
// atomically.
motion::Status ActivateModel(Connection& conn, std::int64_t model_id);
// The active model of `kind` for `patient_id`: the patient's own if any, else the global one
// (patient_id "" asks for the global one only). NOT_FOUND if there is none.
motion::StatusOr<ModelRecord> CurrentModel(Connection& conn, std::string_view kind,
                                           std::string_view patient_id = "");

// Models of `kind` ("" = all), newest first, without their payloads (payload_bytes is set).
motion::StatusOr<std::vector<ModelRecord>> ListModels(Connection& conn, std::string_view kind = "");

}  // namespace ambulo::storage::db

// The audit log (table `audit_log`): who did what to which patient's data, and when.
#pragma once

#include <string_view>

#include "motion/core/status.h"
#include "storage/db/connection.h"

namespace ambulo::storage::db {

// Appends one entry at now(). `actor` e.g. "device:D0001" or "user:3"; `action` e.g.
// "session.complete"; `patient_id` may be empty (NULL); `detail_json` a JSON object.
motion::Status RecordAudit(Connection& conn, std::string_view actor, std::string_view action,
                           std::string_view patient_id, std::string_view detail_json = "{}");

}  // namespace ambulo::storage::db

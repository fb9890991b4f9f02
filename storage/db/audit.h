// The audit log (table `audit_log`): who did what to which patient's data, and when.
//
// The query API writes one entry per patient whose data a request returned (RecordAuditBatch, one
// statement), in the same request and before the response leaves, so no read goes unrecorded.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "motion/core/status.h"
#include "storage/db/connection.h"

namespace ambulo::storage::db {

// Appends one entry at now(). `actor` e.g. "device:D0001" or "user:3"; `action` e.g.
// "session.complete"; `patient_id` may be empty (NULL); `detail_json` a JSON object.
motion::Status RecordAudit(Connection& conn, std::string_view actor, std::string_view action,
                           std::string_view patient_id, std::string_view detail_json = "{}");

// Appends one entry per patient id (none: one entry without a patient), all with the same
// actor, action, study (may be empty: NULL) and detail, in one statement.
motion::Status RecordAuditBatch(Connection& conn, std::string_view actor, std::string_view action,
                                std::string_view study_id,
                                const std::vector<std::string>& patient_ids,
                                std::string_view detail_json = "{}");

// Inside a transaction: lets its COMMIT return before the WAL is flushed to disk
// (SET LOCAL synchronous_commit = off). The entries are still written in the same transaction as
// the read; only a crash of the database server itself within about 3 x wal_writer_delay (default
// 200 ms) of the commit can lose them. Saves one fsync per audited read (see docs/query.md).
motion::Status UseAsyncCommit(Connection& conn);

struct AuditEntry {
  std::int64_t audit_id = 0;
  std::int64_t at_us = 0;  // unix microseconds
  std::string actor;
  std::string action;
  std::string patient_id;  // empty if none
  std::string study_id;    // empty if none
  std::string detail_json;
};

struct AuditFilter {
  std::string patient_id;       // empty = any
  std::string actor;            // empty = any
  std::int64_t since_us = 0;    // entries at or after (0 = all)
  std::int64_t after_id = 0;    // keyset: entries with a larger audit_id
  int limit = 1000;
};

// Oldest first (by audit_id).
motion::StatusOr<std::vector<AuditEntry>> ListAudit(Connection& conn, const AuditFilter& filter);

}  // namespace ambulo::storage::db

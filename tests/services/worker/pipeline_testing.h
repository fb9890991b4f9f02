// Helpers shared by the pipeline's tests and benchmark: a migrated throwaway database, storing a
// motion::Session the way the gateway does (device, BeginSession, encoded chunks, FinishSession
// -> one process_session job), and waiting for jobs.
#pragma once

#include <chrono>
#include <string>
#include <thread>

#include "clients/chunking.h"
#include "motion/core/session.h"
#include "motion/sim/simulator.h"
#include "storage/db/auth.h"
#include "storage/db/connection.h"
#include "storage/db/ingest.h"
#include "storage/db/jobs.h"
#include "storage/db/migrate.h"
#include "storage/db/pg_cluster.h"
#include "storage/format/chunk_codec.h"
#include "storage/format/session_dir.h"

namespace ambulo::pipeline_testing {

namespace db = ambulo::storage::db;

// A new migrated database in `pg`; returns its conninfo ("" and `error` on failure).
inline std::string MigratedDatabase(db::ThrowawayPostgres& pg, const std::string& name,
                                    std::string* error) {
  if (motion::Status st = pg.cluster().EnsureDatabase(name); !st.ok()) {
    *error = st.ToString();
    return "";
  }
  const std::string url = pg.ConnInfo(name);
  if (motion::Status st = db::Migrate(url); !st.ok()) {
    *error = st.ToString();
    return "";
  }
  return url;
}

// Simulated session `index` of `patient` (seeded; distinct ids per index).
inline motion::Session SimulatedSession(int patient, int index, double minutes, int sensors,
                                        std::uint64_t seed = 7) {
  motion::sim::SimParams p;
  p.seed = seed;
  p.patient = patient;
  p.day = index;
  p.num_sensors = sensors;
  p.session_minutes = minutes;
  p.sessions_per_day = 1;
  auto r = motion::sim::SimulatePatientDay(p);
  if (!r.ok() || r->empty()) return {};
  return r->front();
}

// Stores the session as the gateway would; returns the process_session job id, or the status.
inline motion::StatusOr<std::int64_t> StoreSession(db::Connection& conn, const motion::Session& s,
                                                   const std::string& metadata_json = "") {
  db::NewDevice dev;
  dev.patient_id = s.meta.patient_id;
  dev.device_id = s.meta.device_id;
  dev.timezone = s.meta.timezone;
  auto existing = conn.Query("SELECT 1 FROM devices WHERE device_id = $1::text",
                             db::Params().Text(s.meta.device_id));
  if (!existing.ok()) return existing.status();
  if (existing->rows() == 0) {
    AMBULO_RETURN_IF_ERROR(db::CreateDevice(conn, dev).status());
  }
  db::SessionBegin b;
  b.session_id = s.meta.session_id;
  b.patient_id = s.meta.patient_id;
  b.device_id = s.meta.device_id;
  b.start_time = s.meta.start_time;
  b.metadata_json =
      metadata_json.empty() ? storage::format::SessionJsonText(s.meta) : metadata_json;
  AMBULO_RETURN_IF_ERROR(db::BeginSession(conn, b));
  const cli::ChunkPlan plan = cli::PlanChunks(s);
  std::vector<db::ChunkRow> rows;
  for (const auto& c : plan.chunks) {
    ambulo::v1::ChunkPayload payload;
    if (!payload.ParseFromString(c.payload)) return motion::Internal("bad planned payload");
    AMBULO_ASSIGN_OR_RETURN(std::string enc, storage::format::EncodeChunk(payload));
    db::ChunkRow row;
    row.seq = c.seq;
    const auto slash = c.stream.find('/');
    row.stream = c.stream.substr(0, slash);
    row.sensor_id = slash == std::string::npos ? "" : c.stream.substr(slash + 1);
    row.n_frames = static_cast<std::int32_t>(c.rows);
    row.content_sha256 = c.sha256;
    row.data = std::move(enc);
    rows.push_back(std::move(row));
  }
  AMBULO_RETURN_IF_ERROR(db::StoreChunks(conn, s.meta.session_id, rows).status());
  AMBULO_ASSIGN_OR_RETURN(db::FinishResult f,
                          db::FinishSession(conn, s.meta.session_id, plan.chunks.size()));
  if (!f.complete) return motion::Internal("session not complete after storing every chunk");
  return f.job_id;
}

// Polls the job until it is in `state` (or `timeout` passes); returns the last seen job.
inline db::Job WaitJob(db::Connection& conn, std::int64_t job_id, const std::string& state,
                       std::chrono::milliseconds timeout, std::chrono::milliseconds poll =
                                                              std::chrono::milliseconds(20)) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  db::Job last;
  while (true) {
    auto j = db::GetJob(conn, job_id);
    if (j.ok()) last = *j;
    if (last.state == state || std::chrono::steady_clock::now() > deadline) return last;
    std::this_thread::sleep_for(poll);
  }
}

inline std::int64_t Count(db::Connection& conn, const std::string& sql, const std::string& arg) {
  auto r = conn.Query(sql, db::Params().Text(arg));
  return r.ok() && r->rows() > 0 ? r->GetInt64(0, 0) : -1;
}

}  // namespace ambulo::pipeline_testing

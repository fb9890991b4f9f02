// The ingest repository: sessions and their raw chunks (the gateway's durable, idempotent upload,
// proto/ambulo/v1/ingest.proto).
//
// A session is created by BeginSession, receives chunks through StoreChunks (any order, any
// number of calls, repeated chunks acknowledged as duplicates without being stored twice), and is
// closed by FinishSession, which marks it complete and enqueues one 'process_session' job in the
// same transaction. `raw_chunks.data` holds the chunk exactly as the format codec encoded it
// (storage/format/chunk_codec.h); the column uses STORAGE EXTERNAL, so PostgreSQL does not try
// to compress it again.
//
// All functions take a Connection&; a chunk counts as stored once the caller's transaction
// commits (with no open transaction, each call is its own transaction). The gateway
// acknowledges a chunk only after that.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "motion/core/status.h"
#include "storage/db/connection.h"

namespace ambulo::storage::db {

struct SessionBegin {
  // UUID text; INVALID_ARGUMENT if not a UUID.
  std::string session_id = {};
  // Must exist (CreateDevice creates its patient), else FAILED_PRECONDITION.
  std::string patient_id = {};
  // The authenticated device.
  std::string device_id = {};
  // RFC 3339, e.g. "2026-12-01T08:00:00Z".
  std::string start_time = {};
  // The session metadata as a JSON object (session.json).
  std::string metadata_json = {};
};

// Creates the session in state 'receiving'.
//  - new session id                                  -> OK
//  - same id, same device and patient, same metadata -> OK (idempotent re-begin after a resume)
//  - same id, another device or patient              -> ALREADY_EXISTS
//  - same id, same device, different metadata (compared as jsonb, so key order and whitespace
//    do not matter) or different start time          -> FAILED_PRECONDITION
motion::Status BeginSession(Connection& conn, const SessionBegin& begin);

// One chunk to store. `content_sha256` is the client's hash of its payload (32 raw bytes, the
// gateway has verified it); `data` the encoded chunk.
struct ChunkRow {
  std::uint64_t seq = 0;
  std::string stream = {};     // "imu" | "wifi" | "audio" | "skeleton" | "hand" | "labels"
  std::string sensor_id = {};  // IMU sensor id; "" for other streams
  double t_start = 0.0;        // s since session start, first sample
  double t_end = 0.0;          // s, last sample
  std::int32_t n_frames = 0;   // IMU frames (rows for other streams)
  std::string content_sha256 = {};
  std::string data = {};
};

enum class ChunkOutcome {
  kStored,     // inserted by this call
  kDuplicate,  // (session, seq) already held with the same hash: nothing written
  kConflict,   // (session, seq) already held with a different hash: nothing written
};
std::string_view ChunkOutcomeName(ChunkOutcome outcome);  // "stored" | "duplicate" | "conflict"

struct StoreChunksResult {
  std::vector<ChunkOutcome> outcomes;  // one per input chunk, same order
  std::int64_t frames_stored = 0;      // sum of n_frames over kStored
  std::int64_t bytes_stored = 0;       // sum of data sizes over kStored
};

// Inserts the chunks in one round trip (a prepared INSERT ... SELECT FROM unnest(arrays) ON
// CONFLICT DO NOTHING, arrays sent in binary). A seq repeated inside `chunks` is classified
// against its first occurrence. NOT_FOUND if the session does not exist; FAILED_PRECONDITION if
// it is complete and a chunk is not already held (duplicates of a complete session are fine).
// Note: `frames`/`bytes_stored` of the sessions row are set by FinishSession; while receiving,
// GetSessionStatus sums raw_chunks.
motion::StatusOr<StoreChunksResult> StoreChunks(Connection& conn, std::string_view session_id,
                                                std::span<const ChunkRow> chunks);

// Sequence numbers held for the session, sorted ascending (empty for an unknown session).
motion::StatusOr<std::vector<std::uint64_t>> HeldSeqs(Connection& conn,
                                                      std::string_view session_id);

struct FinishResult {
  bool complete = false;         // seqs 0..total_chunks-1 are all held; session closed
  std::uint64_t missing = 0;     // how many of 0..total_chunks-1 are not held
  std::int64_t job_id = 0;       // the 'process_session' job (0 when not complete)
  bool newly_completed = false;  // this call closed it (false: it was complete before)
};

// Records total_chunks and, iff every seq 0..total_chunks-1 is held, marks the session complete
// (sets frames, bytes_stored, completed_at) and enqueues a 'process_session' job, atomically.
// Calling it again on a complete session returns the same job (exactly one job per session).
// NOT_FOUND for an unknown session; FAILED_PRECONDITION if chunks with seq >= total_chunks are
// held, or the session is complete with a different total.
motion::StatusOr<FinishResult> FinishSession(Connection& conn, std::string_view session_id,
                                             std::uint64_t total_chunks);

struct SessionStatus {
  std::string session_id = {};
  std::string patient_id = {};
  std::string device_id = {};
  std::string state = {};       // "receiving" | "complete"
  std::string start_time = {};  // RFC 3339 UTC
  std::string metadata_json = {};
  std::vector<std::uint64_t> held_seqs = {};  // sorted
  std::uint64_t frames = 0;                   // IMU frames held
  std::uint64_t bytes_stored = 0;             // encoded chunk bytes held
  std::uint64_t total_chunks = 0;             // 0 until FinishSession was called
  std::int64_t job_id = 0;                    // latest process_session job, 0 if none
  std::string job_state = {};                 // "queued" | "running" | "done" | "failed" | ""
  std::string job_error = {};
};

// NOT_FOUND for an unknown session.
motion::StatusOr<SessionStatus> GetSessionStatus(Connection& conn, std::string_view session_id);

// A stored chunk as read back (export, the pipeline worker).
struct StoredChunk {
  std::uint64_t seq = 0;
  std::string stream = {};
  std::string sensor_id = {};
  double t_start = 0.0;
  double t_end = 0.0;
  std::int32_t n_frames = 0;
  std::string content_sha256 = {};
  std::string data = {};
};

// Calls `fn` for every chunk of the session in seq order, reading `batch` chunks per query so
// memory stays bounded. Stops at and returns the first non-OK status of `fn`.
motion::Status ForEachChunk(Connection& conn, std::string_view session_id,
                            const std::function<motion::Status(const StoredChunk&)>& fn,
                            int batch = 256);
// All chunks in seq order (for sessions that fit in memory).
motion::StatusOr<std::vector<StoredChunk>> ReadChunks(Connection& conn,
                                                      std::string_view session_id);

}  // namespace ambulo::storage::db

// The gateway's transport-independent core: authentication, limits, validation and durable,
// idempotent storage of uploads. The gRPC services (grpc_services.h) and the HTTP API (http_api.h)
// are thin translators around it, so both front doors behave the same.
//
// Storage protocol (proto/ambulo/v1/ingest.proto):
//   - Begin validates the metadata, forces device_id to the authenticated device and requires the
//     device's patient; db::BeginSession makes re-begins idempotent and rejects another device's
//     session id (ALREADY_EXISTS).
//   - StoreChunks validates every chunk completely (hash, payload, limits, stream time order) and
//     only then stores the batch with db::StoreChunks in one transaction; a batch is acknowledged
//     only after it committed. A chunk whose seq is held with the same hash is a duplicate (not
//     stored twice); the same seq with another hash is FAILED_PRECONDITION naming the seq.
//   - Time order across chunks of one stream is checked at store time: the stored chunks of each
//     stream, ordered by seq, must have non-decreasing times (previous t_last <= next t_first).
//     A new chunk is checked against its stored predecessor and successor by seq, so the stored
//     set stays ordered whatever order chunks arrive in. The ranges come from a per-session cache
//     in this process (loaded from the database on first use after a restart); with several
//     gateway replicas writing one session concurrently the check covers each replica's view.
//   - Finish calls db::FinishSession (completes + enqueues exactly one job).
//
// HTTP file uploads map each file of a session directory to a fixed block of sequence numbers
// (FileSeqBase): IMU sensor i (metadata order) -> block i, then wifi, audio, skeleton, hand,
// labels. A file is split into at most kSeqsPerFile chunks; FinishFiles fills the unused seqs of
// every block with empty chunks of that stream so that seqs 0..total-1 are all held, as
// FinishSession requires. A repeated PUT of the same file gives the same chunks (idempotent).
//
// Thread-safety: all methods are thread-safe.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <span>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "ambulo/v1/ingest.pb.h"
#include "gateway/gateway_metrics.h"
#include "gateway/rate_limiter.h"
#include "gateway/validation.h"
#include "motion/core/status.h"
#include "storage/db/pool.h"

namespace ambulo::gateway {

struct IngestOptions {
  std::uint64_t max_message_bytes = 64u << 20;  // one request / chunk payload / HTTP body
  std::uint64_t max_samples_per_chunk = 100000; // rows (IMU frames) per chunk
  double rate_limit = 0.0;                      // requests/s per device (0 = unlimited)
  double rate_burst = 0.0;                      // bucket size (0 = max(1, 2 × rate))
  std::size_t batch_chunks = 16;                // store after this many chunks ...
  std::size_t batch_bytes = 8u << 20;           // ... or this many encoded bytes
  std::size_t session_cache_size = 4096;        // sessions whose metadata/ranges are cached
};

// Who is calling.
struct Principal {
  enum class Kind { kDevice, kUser };
  Kind kind = Kind::kDevice;
  std::string device_id;   // devices
  std::string patient_id;  // devices: the only patient it may write
  std::int64_t user_id = 0;
  bool admin = false;      // users with the admin role
  std::string Actor() const;  // "device:D1" | "user:3" (audit log)
};

// The outcome of storing chunks, as returned to the client.
struct StoreOutcome {
  std::vector<std::uint64_t> acknowledged;  // committed by this call
  std::vector<std::uint64_t> duplicates;    // already held
  std::uint64_t frames_stored = 0;
  std::uint64_t bytes_stored = 0;
};

struct FinishOutcome {
  bool complete = false;
  std::uint64_t missing = 0;
  std::int64_t job_id = 0;
};

// RESOURCE_EXHAUSTED statuses come in two kinds: too large (HTTP 413) and too many requests
// (HTTP 429). Rate-limit messages start with this prefix.
inline constexpr std::string_view kRateLimitedPrefix = "rate limit";
bool IsRateLimited(const motion::Status& status);

// A chunk whose seq is already held with a different hash (FAILED_PRECONDITION; HTTP 409).
inline constexpr std::string_view kConflictMarker = "seq already held with a different content_sha256";
bool IsChunkConflict(const motion::Status& status);

// The error kind for metrics (ambulo_errors_total{kind}) of a non-OK status.
std::string ErrorKind(const motion::Status& status);

class Ingest {
 public:
  inline static constexpr std::uint64_t kSeqsPerFile = 32;
  // File blocks after the IMU sensors: wifi, audio, skeleton, hand, labels.
  inline static constexpr std::string_view kFileStreams[] = {"wifi", "audio", "skeleton", "hand",
                                                             "labels"};

  // `pool` and `metrics` (may be null) must outlive this object.
  Ingest(storage::db::Pool* pool, IngestOptions options, GatewayMetrics* metrics);
  ~Ingest();
  Ingest(const Ingest&) = delete;
  Ingest& operator=(const Ingest&) = delete;

  const IngestOptions& options() const { return options_; }

  // Parses "Bearer <token>" and looks the token up (device first, then user). UNAUTHENTICATED
  // with a message if missing/malformed/unknown.
  motion::StatusOr<Principal> Authenticate(std::string_view authorization) const;
  // One request of `principal` against the per-device token bucket; RESOURCE_EXHAUSTED
  // "rate limit ..." when it is empty. Users are not limited.
  motion::Status CheckRate(const Principal& principal);

  // Validates and records the session. `metadata.device_id` is set from the principal.
  motion::Status Begin(const Principal& principal, ambulo::v1::SessionMetadata metadata);

  // Validates every chunk (all of `session_id`), then stores them in one transaction. On any
  // invalid chunk nothing of the batch is stored and the error names "chunk <seq>: ...".
  motion::StatusOr<StoreOutcome> StoreChunks(const Principal& principal,
                                             std::string_view session_id,
                                             std::span<const ambulo::v1::Chunk> chunks);

  // Validates one chunk and encodes it (step one of StoreChunks, for streaming callers that
  // batch). The result is passed to StorePrepared.
  struct Prepared;
  motion::StatusOr<std::shared_ptr<Prepared>> Prepare(const Principal& principal,
                                                      const ambulo::v1::Chunk& chunk);
  motion::StatusOr<StoreOutcome> StorePrepared(const Principal& principal,
                                               std::string_view session_id,
                                               std::vector<std::shared_ptr<Prepared>> batch);

  motion::StatusOr<FinishOutcome> Finish(const Principal& principal, std::string_view session_id,
                                         std::uint64_t total_chunks);

  // Devices see their own sessions, admins every session. An unknown session has state
  // "unknown" (so a client may ask before it begins).
  motion::StatusOr<ambulo::v1::UploadStatus> GetStatus(const Principal& principal,
                                                       std::string_view session_id);

  // Admin only; audited. Calls `emit` with the metadata first, then one payload per chunk.
  motion::Status Export(const Principal& principal, std::string_view session_id,
                        const std::function<bool(const ambulo::v1::ExportSessionResponse&)>& emit);

  // Admin only; audited.
  motion::StatusOr<ambulo::v1::CreateDeviceResponse> CreateDevice(
      const Principal& principal, const ambulo::v1::CreateDeviceRequest& request);

  // --- HTTP file uploads (see the header comment) ---
  // `file` is the path inside the session directory: "session.json", "imu/<id>.csv", "wifi.csv",
  // "audio.csv", "skeleton.csv", "hand.csv", "labels.csv". CSV errors name file:line: column.
  motion::StatusOr<StoreOutcome> PutFile(const Principal& principal, std::string_view session_id,
                                         std::string_view file, std::string_view body);
  motion::StatusOr<FinishOutcome> FinishFiles(const Principal& principal,
                                              std::string_view session_id);

  // Jobs waiting in the queue (for the queue depth gauge).
  motion::StatusOr<std::int64_t> QueueDepth();

 private:
  struct SessionState;
  motion::StatusOr<std::shared_ptr<SessionState>> LoadSession(std::string_view session_id);
  motion::Status CheckOwner(const Principal& principal, const SessionState& s) const;
  motion::Status LoadRanges(SessionState& s);
  void CountError(const motion::Status& status) const;

  storage::db::Pool* pool_;
  IngestOptions options_;
  GatewayMetrics* metrics_;
  RateLimiter limiter_;
  std::mutex mu_;
  std::unordered_map<std::string, std::shared_ptr<SessionState>> sessions_;
};

}  // namespace ambulo::gateway

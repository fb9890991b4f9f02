// Resumable, idempotent upload of one session to the gateway (`ambulo upload`).
//
// Protocol (proto/ambulo/v1/ingest.proto): ask GetUploadStatus which seqs the server holds, open
// one Upload stream, send `begin`, the chunks it lacks and `finish`. On UNAVAILABLE,
// DEADLINE_EXCEEDED or RESOURCE_EXHAUSTED (from either call) wait with exponential backoff and
// start over from the status call, so the upload resumes where the server stopped; any other
// error is returned with the server's message. Chunks come from PlanChunks (chunking.h), so
// every attempt and every later run offers identical seqs and hashes.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <string>

#include "clients/chunking.h"
#include "motion/core/session.h"
#include "motion/core/status.h"

namespace ambulo::cli {

struct UploadProgress {
  std::uint64_t chunks_total = 0;
  std::uint64_t chunks_done = 0;  // held by the server or written in this run
  std::uint64_t bytes_sent = 0;   // payload bytes written in this run
  int attempt = 1;
};

struct UploadOptions {
  std::string gateway;  // "host:port"
  std::string token;    // device token (or an admin token)
  std::size_t chunk_frames = kDefaultChunkFrames;
  int max_attempts = 10;  // status+stream rounds before giving up
  std::chrono::milliseconds initial_backoff{200};
  std::chrono::milliseconds max_backoff{5000};
  std::chrono::milliseconds stream_timeout{std::chrono::minutes(30)};
  double max_bytes_per_second = 0.0;  // client-side bandwidth cap; 0 = unlimited
  // Called after each chunk written and at the end of each attempt (same thread).
  std::function<void(const UploadProgress&)> on_progress;
  // Called before each retry with the error that caused it.
  std::function<void(const motion::Status&, int next_attempt, std::chrono::milliseconds wait)>
      on_retry;
};

struct UploadResult {
  std::string session_id;
  std::uint64_t frames = 0;          // IMU frames of the session (all sensors)
  std::uint64_t bytes = 0;           // payload bytes of the chunks this run sent (each counted once)
  std::uint64_t chunks_sent = 0;     // distinct chunks this run wrote to the server
  std::uint64_t chunks_skipped = 0;  // chunks the server already held, never sent
  std::uint64_t chunks_total = 0;
  int attempts = 0;
  std::string job_id;                // processing job, when the server reported one
};

// Delay before attempt `attempt` (2, 3, ...): initial × 2^(attempt-2), capped, with ±20 %
// deterministic jitter derived from `salt` (e.g. a hash of the session id).
std::chrono::milliseconds BackoffDelay(const UploadOptions& options, int attempt,
                                       std::uint64_t salt);

motion::StatusOr<UploadResult> UploadSession(const motion::Session& session,
                                             const UploadOptions& options);

}  // namespace ambulo::cli

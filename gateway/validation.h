// Validation of everything a device sends before any of it reaches storage.
//
// The gateway checks each upload message completely and only then stores it, so a rejected chunk
// leaves nothing behind. Messages name the field, stream and row, e.g.
//   "metadata.sensors[1].location: unknown location 'elbow'"
//   "imu/right_wrist: frame 12: gz is not finite"
// (the caller prefixes "chunk <seq>: "). Content checks are motion::ValidateImu and
// motion::ValidateSession; this file adds the protocol-level checks around them.
//
// Thread-safety: all functions are pure.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "ambulo/v1/ingest.pb.h"
#include "ambulo/v1/session.pb.h"
#include "motion/core/status.h"

namespace ambulo::gateway {

// What a validated chunk holds; stored beside the encoded payload.
struct ChunkSummary {
  std::string stream;       // "imu", "wifi", "audio", "skeleton", "hand", "labels"
  std::string sensor_id;    // IMU sensor id; "" for other streams
  std::uint64_t rows = 0;   // IMU frames or rows of the stream (labels: intervals)
  std::uint64_t frames = 0; // IMU frames (0 for other streams)
  bool has_time = false;    // false for an empty chunk and for labels
  double t_first = 0.0;     // s since session start, first row
  double t_last = 0.0;      // s since session start, last row
  // "imu/<sensor_id>" or the stream name, as used in error messages.
  std::string Name() const { return sensor_id.empty() ? stream : stream + "/" + sensor_id; }
};

// True for a canonical 8-4-4-4-12 hexadecimal UUID (either case).
bool IsUuid(std::string_view s);

// Checks the `begin` metadata: format "ambulo-session/1", UUID session_id, non-empty patient_id,
// RFC 3339 start_time, non-empty timezone, at least one sensor, unique sensor ids, known
// locations, finite positive rate_hz, 3-vectors for camera_up / hand_tracker_up when given.
// INVALID_ARGUMENT naming the field ("metadata.sensors[0].location: ...").
motion::Status ValidateMetadata(const ambulo::v1::SessionMetadata& metadata);

// Checks content_sha256 == SHA-256(payload) (INVALID_ARGUMENT "content_sha256: ...").
motion::Status VerifyChunkHash(const ambulo::v1::Chunk& chunk);

// Validates one decoded chunk payload against the session's (already validated) metadata:
// exactly one stream set, IMU sensor id known, equal column lengths, finite values, time
// non-decreasing inside the chunk, unit quaternions, known joints, at most `max_samples` rows
// (RESOURCE_EXHAUSTED otherwise). Returns the summary used for storage and cross-chunk checks.
motion::StatusOr<ChunkSummary> ValidateChunkPayload(const ambulo::v1::ChunkPayload& payload,
                                                    const ambulo::v1::SessionMetadata& metadata,
                                                    std::uint64_t max_samples);

// Number of rows in a payload without validating it (0 for an empty payload).
std::uint64_t PayloadRows(const ambulo::v1::ChunkPayload& payload);

}  // namespace ambulo::gateway

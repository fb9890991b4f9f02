// Cutting a session into upload chunks (proto/ambulo/v1/ingest.proto).
//
// The plan is a pure function of the session and the chunk size: the same session always gives
// the same chunks, payload bytes, hashes and sequence numbers, so an upload that is restarted
// (by the retry loop or by running `ambulo upload` again) offers the server exactly the chunks it
// may already hold, and the server recognises them as duplicates.
//
// Numbering: seq 0.. covers IMU sensor 0 in time order, then sensor 1, ... (metadata order), then
// Wi-Fi, audio, skeleton, hand and labels, each in time order. So within one stream a larger seq
// never holds earlier samples, which is the order the gateway checks.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "motion/core/session.h"

namespace ambulo::cli {

inline constexpr std::size_t kDefaultChunkFrames = 10000;

struct PlannedChunk {
  std::uint64_t seq = 0;
  std::string stream;   // "imu/<sensor_id>", "wifi", "audio", "skeleton", "hand", "labels"
  std::size_t rows = 0; // frames / rows / labels in the chunk
  std::string payload;  // serialized ambulo.v1.ChunkPayload
  std::string sha256;   // SHA-256 of payload, 32 raw bytes
};

struct ChunkPlan {
  std::vector<PlannedChunk> chunks;  // chunks[i].seq == i
  std::uint64_t imu_frames = 0;      // sum over sensors
  std::uint64_t payload_bytes = 0;   // sum of payload sizes
};

// `chunk_rows` (>= 1) bounds the rows of every chunk: IMU frames, Wi-Fi rows, audio rows,
// skeleton rows, hand rows and labels alike. A stream with no rows gives no chunk. Precondition:
// the session passed motion::ValidateSession.
ChunkPlan PlanChunks(const motion::Session& session, std::size_t chunk_rows = kDefaultChunkFrames);

// SHA-256 of `data` (OpenSSL), 32 raw bytes; and lower-case hex.
std::string Sha256(const std::string& data);
std::string Hex(const std::string& bytes);

}  // namespace ambulo::cli

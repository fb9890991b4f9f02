// Compressed storage of one upload chunk (the `raw_chunks.data` column).
//
// IMU blocks are stored columnar: timestamps and each float32 channel as its own column, with a
// lossless transform (exact regular-time detection, integer quantization detection or XOR/delta of
// the IEEE bit patterns, byte shuffling) followed by zstd. Decoding returns bit-identical float32
// values and float64 timestamps. Other streams are stored as their serialized protobuf under zstd.
// The first byte of an encoded chunk is a codec version, so old chunks stay readable.
// Thread-safe: each thread keeps its own zstd contexts and scratch buffers. DecodeChunk accepts
// arbitrary bytes (DATA_LOSS for anything it did not write); EncodeChunk fails only for payloads
// over the 256 MiB decoded-size cap (RESOURCE_EXHAUSTED).
#pragma once

#include <string>
#include <string_view>

#include "ambulo/v1/ingest.pb.h"
#include "motion/core/status.h"

namespace ambulo::storage::format {

motion::StatusOr<std::string> EncodeChunk(const ambulo::v1::ChunkPayload& payload);
motion::StatusOr<ambulo::v1::ChunkPayload> DecodeChunk(std::string_view encoded);

// Diagnostics: how an encoded chunk is stored, e.g. "v1 imu frames=10000 t=affine
// ax=quantized(w=1) ... gz=xor" or "v1 proto". DATA_LOSS for what DecodeChunk would reject.
motion::StatusOr<std::string> DescribeChunk(std::string_view encoded);

}  // namespace ambulo::storage::format

// Deterministic binary serialization of a trained ContextModel (and its members).
//
// Layout: the magic "AMBCTX" + u16 schema version, then every field in declaration order;
// integers little-endian fixed width, doubles/floats as their IEEE-754 bits, strings and vectors
// length-prefixed (u32). No maps, no padding, no timestamps: the same model gives the same bytes
// on every platform, so a content hash of the bytes versions the model. Parsing checks every
// length against the remaining input and returns DATA_LOSS on truncation or corruption.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "motion/context/committee.h"
#include "motion/core/status.h"

namespace ambulo::motion::context {

inline constexpr std::uint16_t kContextModelSchemaVersion = 1;

std::string SerializeContextModel(const ContextModel& model);
StatusOr<ContextModel> ParseContextModel(std::string_view bytes);

// 64-bit FNV-1a of the bytes, as 16 hex digits (for model version strings).
std::string ContentHash(std::string_view bytes);

}  // namespace ambulo::motion::context

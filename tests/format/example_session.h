// A small but complete session (two IMUs, one with magnetometer and quaternion; Wi-Fi, audio,
// skeleton, hand tracker, labels) with awkward float values, for round-trip tests.
#pragma once

#include <cstdint>

#include "motion/core/session.h"

namespace ambulo::storage::format::testdata {

motion::Session ExampleSession(std::uint64_t seed);

}  // namespace ambulo::storage::format::testdata

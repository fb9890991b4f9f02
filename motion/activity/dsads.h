// The UCI Daily and Sports Activities data set (Altun, Barshan & Tunçel 2010): its activity names
// in the session vocabulary and its five sensor units (shared/data/uci-dsads/README.md).
#pragma once

#include <array>
#include <string_view>

namespace ambulo::motion::activity {

// Activity names by DSADS id − 1 (ids 1..19), snake_case. Where the thesis vocabulary has the
// same meaning the vocabulary name is used (standing, walking_upstairs, walking_downstairs).
const std::array<std::string_view, 19>& DsadsActivityNames();

struct DsadsUnit {
  std::string_view code;      // column prefix in the release: T, RA, LA, RL, LL
  std::string_view location;  // session sensor id and location
};
// T = chest, RA = right_wrist, LA = left_wrist, RL = right_knee, LL = left_knee.
const std::array<DsadsUnit, 5>& DsadsUnits();

inline constexpr double kDsadsRateHz = 25.0;

}  // namespace ambulo::motion::activity

#include "motion/activity/dsads.h"

namespace ambulo::motion::activity {

const std::array<std::string_view, 19>& DsadsActivityNames() {
  static constexpr std::array<std::string_view, 19> kNames = {
      "sitting",                 "standing",
      "lying_on_back",           "lying_on_right_side",
      "walking_upstairs",        "walking_downstairs",
      "standing_in_elevator",    "moving_in_elevator",
      "walking_parking_lot",     "walking_treadmill_flat",
      "walking_treadmill_incline", "running_treadmill",
      "stepper",                 "cross_trainer",
      "cycling_horizontal",      "cycling_vertical",
      "rowing",                  "jumping",
      "basketball"};
  return kNames;
}

const std::array<DsadsUnit, 5>& DsadsUnits() {
  static constexpr std::array<DsadsUnit, 5> kUnits = {{{"T", "chest"},
                                                       {"RA", "right_wrist"},
                                                       {"LA", "left_wrist"},
                                                       {"RL", "right_knee"},
                                                       {"LL", "left_knee"}}};
  return kUnits;
}

}  // namespace ambulo::motion::activity

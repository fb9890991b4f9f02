// Context-driven sensor activation (thesis ch. 2 §IV.2.3, Table 2.5, Fig. 2.8).
//
// A sensor requirement profile says which body-worn sensors each context needs; a context
// timeline becomes an activation schedule (intervals with the set of sensors to keep on), and a
// power model turns a schedule into battery hours, compared with keeping every sensor on.
#pragma once

#include <map>
#include <span>
#include <string>
#include <vector>

#include "motion/core/status.h"

namespace ambulo::motion::context {

struct SensorRequirementProfile {
  std::vector<std::string> sensors;  // every sensor the device has (session-format locations)
  std::map<std::string, std::vector<std::string>> required;  // context -> sensors to keep on
  // Contexts not in `required` (including "unknown") keep every sensor on: the safe choice.
};

// Table 2.5 with the thesis's four sensors (right_knee, right_ankle, waist, right_wrist) and the
// contexts home, lab, cafeteria, outdoors, class, bus, gym, library; plus the imported contexts
// mapped onto their nearest thesis column: workplace→lab, school→class, restaurant→cafeteria,
// outside→outdoors, car→bus.
SensorRequirementProfile DefaultSensorProfile();

// Checks that every required sensor is one of `sensors` and no sensor repeats.
Status ValidateProfile(const SensorRequirementProfile& profile);

struct ContextSpan {
  double start_s = 0.0;
  double end_s = 0.0;
  std::string context;
};

struct SensorActivation {
  double start_s = 0.0;
  double end_s = 0.0;
  std::vector<std::string> sensors;  // in profile.sensors order
  bool operator==(const SensorActivation&) const = default;
};

// One activation per span, adjacent activations with the same sensor set merged. Spans must be
// in time order and not overlap (INVALID_ARGUMENT otherwise); gaps between spans stay gaps.
StatusOr<std::vector<SensorActivation>> BuildActivationSchedule(
    std::span<const ContextSpan> timeline, const SensorRequirementProfile& profile);

// Per-sensor power model. Defaults (documented in docs/evaluation-context.md): a SparkFun-class
// 9-DoF IMU with a Bluetooth SPP radio streaming draws about 50 mA at 3.7 V; with the radio off
// and the MCU asleep about 1 mA; a 1000 mAh LiPo; turning a sensor back on costs about 2 s of
// active power (radio reconnection).
struct PowerModel {
  double active_mw = 185.0;
  double off_mw = 3.7;
  double battery_mwh = 3700.0;
  double wake_energy_mj = 370.0;
};

struct SensorEnergy {
  std::string sensor;
  double duty = 0.0;        // share of the timeline the sensor is on
  int wake_ups = 0;         // off -> on transitions
  double hours_continuous = 0.0;
  double hours_scheduled = 0.0;
};

struct EnergyReport {
  double timeline_s = 0.0;  // covered time (gaps excluded)
  std::vector<SensorEnergy> sensors;
  // The system runs until its first sensor is flat.
  double system_hours_continuous = 0.0;
  double system_hours_scheduled = 0.0;
  double gain = 0.0;  // scheduled / continuous
};

// Battery hours if the timeline's duty cycle repeats: P = duty·active + (1−duty)·off +
// wake_ups·wake_energy / timeline, hours = battery / P. FAILED_PRECONDITION on an empty timeline.
StatusOr<EnergyReport> CompareEnergy(std::span<const SensorActivation> schedule,
                                     const SensorRequirementProfile& profile,
                                     const PowerModel& power);

}  // namespace ambulo::motion::context

#include "motion/context/schedule.h"

#include <algorithm>
#include <cmath>
#include <set>

namespace ambulo::motion::context {

SensorRequirementProfile DefaultSensorProfile() {
  SensorRequirementProfile p;
  p.sensors = {"right_knee", "right_ankle", "waist", "right_wrist"};
  // Table 2.5 (X = required).
  p.required["home"] = {"right_knee", "waist", "right_wrist"};
  p.required["lab"] = {"right_ankle", "right_wrist"};
  p.required["cafeteria"] = {"right_ankle", "waist", "right_wrist"};
  p.required["outdoors"] = {"right_knee", "right_ankle", "waist", "right_wrist"};
  p.required["class"] = {"right_ankle", "right_wrist"};
  p.required["bus"] = {"waist"};
  p.required["gym"] = {"right_knee", "right_ankle"};
  p.required["library"] = {"right_ankle", "waist", "right_wrist"};
  // Imported contexts onto the nearest thesis column.
  p.required["workplace"] = p.required["lab"];
  p.required["school"] = p.required["class"];
  p.required["restaurant"] = p.required["cafeteria"];
  p.required["outside"] = p.required["outdoors"];
  p.required["car"] = p.required["bus"];
  return p;
}

Status ValidateProfile(const SensorRequirementProfile& profile) {
  std::set<std::string> all;
  for (const std::string& s : profile.sensors) {
    if (!all.insert(s).second) return InvalidArgument("sensor profile: sensor '" + s + "' repeats");
  }
  for (const auto& [ctx, req] : profile.required) {
    for (const std::string& s : req) {
      if (!all.count(s)) {
        return InvalidArgument("sensor profile: context '" + ctx + "' requires unknown sensor '" +
                               s + "'");
      }
    }
  }
  return Status::Ok();
}

StatusOr<std::vector<SensorActivation>> BuildActivationSchedule(
    std::span<const ContextSpan> timeline, const SensorRequirementProfile& profile) {
  AMBULO_RETURN_IF_ERROR(ValidateProfile(profile));
  std::vector<SensorActivation> out;
  for (std::size_t i = 0; i < timeline.size(); ++i) {
    const ContextSpan& s = timeline[i];
    if (!std::isfinite(s.start_s) || !std::isfinite(s.end_s) || s.end_s < s.start_s) {
      return InvalidArgument("timeline span " + std::to_string(i) + ": bad interval");
    }
    if (i > 0 && s.start_s < timeline[i - 1].end_s - 1e-9) {
      return InvalidArgument("timeline span " + std::to_string(i) +
                             ": overlaps or precedes the previous span");
    }
    std::vector<std::string> on;
    auto it = profile.required.find(s.context);
    for (const std::string& sensor : profile.sensors) {
      if (it == profile.required.end() ||
          std::find(it->second.begin(), it->second.end(), sensor) != it->second.end()) {
        on.push_back(sensor);
      }
    }
    if (!out.empty() && out.back().sensors == on && std::fabs(out.back().end_s - s.start_s) < 1e-9) {
      out.back().end_s = s.end_s;
    } else {
      out.push_back({s.start_s, s.end_s, std::move(on)});
    }
  }
  return out;
}

StatusOr<EnergyReport> CompareEnergy(std::span<const SensorActivation> schedule,
                                     const SensorRequirementProfile& profile,
                                     const PowerModel& power) {
  EnergyReport r;
  for (const SensorActivation& a : schedule) r.timeline_s += a.end_s - a.start_s;
  if (r.timeline_s <= 0) return FailedPrecondition("energy: empty timeline");
  if (!(power.active_mw > 0) || power.off_mw < 0 || !(power.battery_mwh > 0) ||
      power.wake_energy_mj < 0) {
    return InvalidArgument("energy: power model values must be positive");
  }
  r.system_hours_continuous = r.system_hours_scheduled = INFINITY;
  for (const std::string& sensor : profile.sensors) {
    SensorEnergy e;
    e.sensor = sensor;
    double on_s = 0;
    bool was_on = true;  // the device starts with everything on
    double prev_end = schedule.empty() ? 0 : schedule.front().start_s;
    for (const SensorActivation& a : schedule) {
      const bool on = std::find(a.sensors.begin(), a.sensors.end(), sensor) != a.sensors.end();
      if (a.start_s > prev_end + 1e-9) was_on = true;  // a gap: recording restarts with all on
      if (on) {
        on_s += a.end_s - a.start_s;
        if (!was_on) ++e.wake_ups;
      }
      was_on = on;
      prev_end = a.end_s;
    }
    e.duty = on_s / r.timeline_s;
    const double p = e.duty * power.active_mw + (1 - e.duty) * power.off_mw +
                     e.wake_ups * power.wake_energy_mj / r.timeline_s;  // mJ/s = mW
    e.hours_continuous = power.battery_mwh / power.active_mw;
    e.hours_scheduled = power.battery_mwh / p;
    r.system_hours_continuous = std::min(r.system_hours_continuous, e.hours_continuous);
    r.system_hours_scheduled = std::min(r.system_hours_scheduled, e.hours_scheduled);
    r.sensors.push_back(e);
  }
  if (profile.sensors.empty()) return FailedPrecondition("energy: the profile has no sensors");
  r.gain = r.system_hours_scheduled / r.system_hours_continuous;
  return r;
}

}  // namespace ambulo::motion::context

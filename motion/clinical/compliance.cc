#include "motion/clinical/compliance.h"

namespace ambulo::motion::clinical {

std::vector<ComplianceResult> CheckCompliance(std::span<const Prescription> prescriptions,
                                              const std::map<std::string, double>& activity_seconds) {
  std::vector<ComplianceResult> out;
  for (const Prescription& p : prescriptions) {
    if (!(p.minutes_per_day > 0.0)) continue;
    ComplianceResult r;
    r.activity = p.activity;
    r.prescribed_min = p.minutes_per_day;
    const auto it = activity_seconds.find(p.activity);
    r.done_min = it == activity_seconds.end() ? 0.0 : it->second / 60.0;
    r.fraction = r.done_min / r.prescribed_min;
    r.met = r.done_min >= r.prescribed_min;
    out.push_back(std::move(r));
  }
  return out;
}

}  // namespace ambulo::motion::clinical

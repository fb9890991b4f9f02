// Rehab compliance: prescribed minutes of an activity per local day versus what the activity
// classifier measured (issue 7 point 2; the thesis's rehabilitation context, ch. 2 Table 2.1).
#pragma once

#include <map>
#include <span>
#include <string>
#include <vector>

namespace ambulo::motion::clinical {

struct Prescription {
  std::string activity;        // an activity name of the classifier's vocabulary
  double minutes_per_day = 0;  // > 0
};

struct ComplianceResult {
  std::string activity;
  double prescribed_min = 0.0;
  double done_min = 0.0;
  double fraction = 0.0;  // done / prescribed (may exceed 1)
  bool met = false;       // done >= prescribed
};

// One result per prescription, in input order. `activity_seconds` is one local day's
// {"activity": seconds} (daily_summaries.activity_seconds). Prescriptions with a non-positive
// number of minutes are skipped.
std::vector<ComplianceResult> CheckCompliance(std::span<const Prescription> prescriptions,
                                              const std::map<std::string, double>& activity_seconds);

}  // namespace ambulo::motion::clinical

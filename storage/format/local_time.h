// Local civil time of an absolute instant in an IANA time zone, through the C library's tz
// database (POSIX TZ + localtime_r). Thread-safe: calls are serialised by one process-wide mutex
// because TZ is process state.
#pragma once

#include <string>

#include "motion/core/status.h"

namespace ambulo::storage::format {

struct LocalClock {
  double seconds_of_day = 0.0;  // [0, 86400), local time, with the fractional second
  int day_of_week = 0;          // 0 = Monday … 6 = Sunday
};

// `timezone` "" means UTC. No check of the zone name (an unknown name behaves as UTC, as in the
// C library); use CheckTimeZone first where the name comes from a request.
LocalClock LocalTimeAt(double unix_s, const std::string& timezone);

// OK for "", "UTC" and any name with a file in the tz database (TZDIR, default
// /usr/share/zoneinfo); INVALID_ARGUMENT naming the zone otherwise.
motion::Status CheckTimeZone(const std::string& timezone);

}  // namespace ambulo::storage::format

#include "storage/format/local_time.h"

#include <time.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <mutex>

namespace ambulo::storage::format {

namespace {

std::mutex& TzMutex() {
  static std::mutex m;
  return m;
}

}  // namespace

LocalClock LocalTimeAt(double unix_s, const std::string& timezone) {
  static std::string current;
  static bool set = false;
  const double whole = std::floor(unix_s);
  const time_t t = static_cast<time_t>(whole);
  struct tm tm {};
  {
    std::lock_guard<std::mutex> lock(TzMutex());
    if (!set || timezone != current) {
      setenv("TZ", timezone.empty() ? "UTC" : timezone.c_str(), 1);
      tzset();
      current = timezone;
      set = true;
    }
    localtime_r(&t, &tm);
  }
  LocalClock out;
  out.seconds_of_day = tm.tm_hour * 3600.0 + tm.tm_min * 60.0 + tm.tm_sec + (unix_s - whole);
  if (out.seconds_of_day >= 86400.0) out.seconds_of_day = 86400.0 - 1e-6;
  out.day_of_week = (tm.tm_wday + 6) % 7;  // tm: 0 = Sunday; ours: 0 = Monday
  return out;
}

motion::Status CheckTimeZone(const std::string& timezone) {
  if (timezone.empty() || timezone == "UTC") return motion::Status::Ok();
  const bool plausible = timezone.find("..") == std::string::npos && timezone.front() != '/' &&
                         timezone.find_first_of(" \t\n") == std::string::npos;
  const char* dir = std::getenv("TZDIR");
  const std::filesystem::path base = dir != nullptr && *dir != '\0' ? dir : "/usr/share/zoneinfo";
  std::error_code ec;
  if (plausible && std::filesystem::is_regular_file(base / timezone, ec)) return motion::Status::Ok();
  return motion::InvalidArgument("timezone '" + timezone + "' is not an IANA time zone name");
}

}  // namespace ambulo::storage::format

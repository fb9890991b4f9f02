#include "motion/context/types.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <string_view>

namespace ambulo::motion::context {

double CircularTimeDistanceS(double a_s, double b_s) {
  double d = std::fmod(std::fabs(a_s - b_s), kSecondsPerDay);
  return std::min(d, kSecondsPerDay - d);
}

int CircularDayDistance(int a, int b) {
  int d = ((a - b) % 7 + 7) % 7;
  return std::min(d, 7 - d);
}

namespace {

Status CheckReading(std::string_view bssid, float rssi, const std::string& where) {
  if (bssid.empty()) return InvalidArgument(where + ": empty BSSID");
  if (!std::isfinite(rssi) || rssi < -200.0f || rssi > 50.0f) {
    return InvalidArgument(where + ": BSSID " + std::string(bssid) + ": RSSI " +
                           std::to_string(rssi) + " dBm is not a finite value in [-200, 50]");
  }
  return Status::Ok();
}

}  // namespace

StatusOr<WifiScan> AggregateScans(std::span<const WifiObservation> observations) {
  std::map<std::string, std::pair<double, int>> sums;
  std::set<std::string_view> in_scan;
  for (std::size_t i = 0; i < observations.size(); ++i) {
    const WifiObservation& o = observations[i];
    if (i == 0 || o.t != observations[i - 1].t) in_scan.clear();
    std::string where = "Wi-Fi scan at t=" + std::to_string(o.t) + " s";
    AMBULO_RETURN_IF_ERROR(CheckReading(o.bssid, o.rssi_dbm, where));
    if (!in_scan.insert(o.bssid).second) {
      return InvalidArgument(where + ": duplicate BSSID " + o.bssid + " in one scan");
    }
    auto& [sum, n] = sums[o.bssid];
    sum += o.rssi_dbm;
    ++n;
  }
  WifiScan scan;
  scan.reserve(sums.size());
  for (const auto& [bssid, sn] : sums) {
    scan.push_back({bssid, static_cast<float>(sn.first / sn.second)});
  }
  return scan;
}

Status ValidateScan(const WifiScan& scan) {
  std::set<std::string_view> seen;
  for (const WifiReading& r : scan) {
    AMBULO_RETURN_IF_ERROR(CheckReading(r.bssid, r.rssi_dbm, "Wi-Fi scan"));
    if (!seen.insert(r.bssid).second) {
      return InvalidArgument("Wi-Fi scan: duplicate BSSID " + r.bssid);
    }
  }
  return Status::Ok();
}

Status ValidateContextData(const ContextData& data) {
  const std::size_t n = data.windows.size();
  if (!data.labels.empty() && data.labels.size() != n) {
    return InvalidArgument("context data: " + std::to_string(data.labels.size()) + " labels for " +
                           std::to_string(n) + " windows");
  }
  if (!data.sequence.empty() && data.sequence.size() != n) {
    return InvalidArgument("context data: " + std::to_string(data.sequence.size()) +
                           " sequence ids for " + std::to_string(n) + " windows");
  }
  for (std::size_t i = 0; i < n; ++i) {
    const ContextWindow& w = data.windows[i];
    const std::string where = "window " + std::to_string(i);
    if (!std::isfinite(w.start_s) || !std::isfinite(w.end_s) || w.end_s < w.start_s) {
      return InvalidArgument(where + ": bad span [" + std::to_string(w.start_s) + ", " +
                             std::to_string(w.end_s) + "]");
    }
    if (i > 0 && (data.sequence.empty() || data.sequence[i] == data.sequence[i - 1]) &&
        w.start_s < data.windows[i - 1].start_s) {
      return InvalidArgument(where + ": windows of one sequence are not in time order");
    }
    if (w.time) {
      if (!std::isfinite(w.time->seconds_of_day) || w.time->seconds_of_day < 0 ||
          w.time->seconds_of_day >= kSecondsPerDay || w.time->day_of_week < -1 ||
          w.time->day_of_week > 6) {
        return InvalidArgument(where + ": time of day out of range");
      }
    }
    if (w.wifi) {
      Status s = ValidateScan(*w.wifi);
      if (!s.ok()) return InvalidArgument(where + ": " + s.message());
    }
    if (w.audio) {
      if (w.audio->size() != data.audio_names.size()) {
        return InvalidArgument(where + ": audio row has " + std::to_string(w.audio->size()) +
                               " features, expected " + std::to_string(data.audio_names.size()));
      }
      for (std::size_t j = 0; j < w.audio->size(); ++j) {
        if (!std::isfinite((*w.audio)[j])) {
          return InvalidArgument(where + ": audio feature '" + data.audio_names[j] +
                                 "' is missing (not finite)");
        }
      }
    }
    if (!data.labels.empty() && data.labels[i].empty()) {
      return InvalidArgument(where + ": empty label");
    }
  }
  return Status::Ok();
}

int MemberOutput::Vote() const {
  if (abstained || posterior.empty()) return -1;
  return static_cast<int>(std::max_element(posterior.begin(), posterior.end()) - posterior.begin());
}

double MemberOutput::Confidence() const {
  if (abstained || posterior.empty()) return 0.0;
  return *std::max_element(posterior.begin(), posterior.end());
}

}  // namespace ambulo::motion::context

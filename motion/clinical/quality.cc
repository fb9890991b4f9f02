#include "motion/clinical/quality.h"

#include <algorithm>

namespace ambulo::motion::clinical {
namespace {

// Distinct times of rows that share a timestamp per frame (Wi-Fi scans, skeleton joints).
template <typename Row>
std::vector<double> DistinctTimes(const std::vector<Row>& rows) {
  std::vector<double> t;
  for (const Row& r : rows) {
    if (t.empty() || r.t != t.back()) t.push_back(r.t);
  }
  return t;
}

}  // namespace

StreamQuality TimestampQuality(std::string stream, std::span<const double> t,
                               double nominal_rate_hz, double gap_factor) {
  StreamQuality q;
  q.stream = std::move(stream);
  q.frames = static_cast<std::int64_t>(t.size());
  q.nominal_rate_hz = nominal_rate_hz > 0.0 ? nominal_rate_hz : 0.0;
  if (t.size() < 2) return q;
  const double span = t.back() - t.front();
  q.effective_rate_hz = span > 0.0 ? static_cast<double>(t.size() - 1) / span : 0.0;
  double threshold = 0.0;
  if (q.nominal_rate_hz > 0.0) {
    threshold = gap_factor / q.nominal_rate_hz;
  } else {
    std::vector<double> dt(t.size() - 1);
    for (std::size_t i = 1; i < t.size(); ++i) dt[i - 1] = t[i] - t[i - 1];
    std::nth_element(dt.begin(), dt.begin() + dt.size() / 2, dt.end());
    threshold = gap_factor * dt[dt.size() / 2];
  }
  if (!(threshold > 0.0)) return q;
  for (std::size_t i = 1; i < t.size(); ++i) {
    const double dt = t[i] - t[i - 1];
    if (dt > threshold) {
      ++q.gaps;
      q.longest_gap_s = std::max(q.longest_gap_s, dt);
    }
  }
  return q;
}

std::vector<StreamQuality> SessionQuality(const Session& s) {
  std::vector<StreamQuality> out;
  for (const ImuStream& imu : s.imus) {
    out.push_back(TimestampQuality("imu/" + imu.sensor_id, imu.t, imu.rate_hz));
  }
  if (!s.wifi.empty()) out.push_back(TimestampQuality("wifi", DistinctTimes(s.wifi), 0.0, 3.0));
  if (s.audio && !s.audio->t.empty()) {
    out.push_back(TimestampQuality("audio", s.audio->t, 0.0, 3.0));
  }
  if (!s.skeleton.empty()) {
    out.push_back(TimestampQuality("skeleton", DistinctTimes(s.skeleton), 0.0, 3.0));
  }
  if (!s.hand.empty()) {
    std::vector<double> t;
    t.reserve(s.hand.size());
    for (const HandSample& h : s.hand) t.push_back(h.t);
    out.push_back(TimestampQuality("hand", t, 0.0, 3.0));
  }
  return out;
}

}  // namespace ambulo::motion::clinical

#include "motion/clinical/falls.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace ambulo::motion::clinical {
namespace {

struct WindowStats {
  bool ok = false;
  double mean[3] = {0, 0, 0};
  double mag_mean = 0.0;
  double mag_std = 0.0;
};

// Statistics of frames with t in [t0, t1).
WindowStats Stats(const ImuStream& imu, const std::vector<double>& mag, double t0, double t1,
                  double min_frames) {
  WindowStats w;
  const auto lo = std::lower_bound(imu.t.begin(), imu.t.end(), t0);
  const auto hi = std::lower_bound(imu.t.begin(), imu.t.end(), t1);
  const auto n = static_cast<double>(hi - lo);
  if (n < std::max(2.0, min_frames)) return w;
  double s = 0.0, ss = 0.0;
  for (auto it = lo; it != hi; ++it) {
    const auto i = static_cast<std::size_t>(it - imu.t.begin());
    const float* f = imu.frame(i);
    for (int k = 0; k < 3; ++k) w.mean[k] += f[ImuLayout::kAcc + k];
    s += mag[i];
    ss += mag[i] * mag[i];
  }
  for (double& m : w.mean) m /= n;
  w.mag_mean = s / n;
  w.mag_std = std::sqrt(std::max(0.0, ss / n - w.mag_mean * w.mag_mean));
  w.ok = true;
  return w;
}

double AngleDeg(const double a[3], const double b[3]) {
  const double na = std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
  const double nb = std::sqrt(b[0] * b[0] + b[1] * b[1] + b[2] * b[2]);
  if (na <= 0.0 || nb <= 0.0) return 0.0;
  const double c = std::clamp((a[0] * b[0] + a[1] * b[1] + a[2] * b[2]) / (na * nb), -1.0, 1.0);
  return std::acos(c) * 180.0 / std::numbers::pi;
}

}  // namespace

StatusOr<std::vector<FallEvent>> DetectFalls(const ImuStream& imu, const FallParams& p) {
  if (!(imu.rate_hz > 0.0)) {
    return InvalidArgument("imu/" + imu.sensor_id + ": rate_hz must be positive");
  }
  if (!(p.impact_threshold_mps2 > 0.0) || !(p.pre_window_s > 0.0) || !(p.still_window_s > 0.0) ||
      p.pre_gap_s < 0.0 || p.settle_s < 0.0 || p.refractory_s < 0.0 || p.min_coverage < 0.0 ||
      p.min_coverage > 1.0) {
    return InvalidArgument("fall parameters: thresholds and windows must be positive");
  }
  const std::size_t n = imu.num_frames();
  std::vector<double> mag(n);
  for (std::size_t i = 0; i < n; ++i) {
    const float* f = imu.frame(i);
    mag[i] = std::sqrt(double(f[0]) * f[0] + double(f[1]) * f[1] + double(f[2]) * f[2]);
  }
  std::vector<FallEvent> events;
  double blocked_until = -1e300;
  std::size_t i = 0;
  while (i < n) {
    if (mag[i] < p.impact_threshold_mps2 || imu.t[i] < blocked_until) {
      ++i;
      continue;
    }
    // The peak of this excursion above the threshold (within 0.5 s).
    std::size_t peak = i;
    std::size_t j = i;
    while (j < n && imu.t[j] <= imu.t[i] + 0.5) {
      if (mag[j] > mag[peak]) peak = j;
      ++j;
    }
    const double ti = imu.t[peak];
    const WindowStats pre =
        Stats(imu, mag, ti - p.pre_gap_s - p.pre_window_s, ti - p.pre_gap_s,
              p.min_coverage * p.pre_window_s * imu.rate_hz);
    const double post_t0 = ti + p.settle_s;
    const double post_t1 = post_t0 + p.still_window_s;
    const WindowStats post =
        Stats(imu, mag, post_t0, post_t1, p.min_coverage * p.still_window_s * imu.rate_hz);
    bool free_fall = false;
    {
      const auto lo = std::lower_bound(imu.t.begin(), imu.t.end(), ti - p.free_fall_lookback_s);
      for (auto k = static_cast<std::size_t>(lo - imu.t.begin()); k < peak; ++k) {
        if (mag[k] < p.free_fall_threshold_mps2) free_fall = true;
      }
    }
    if (pre.ok && post.ok && (free_fall || !p.require_free_fall)) {
      const double tilt = AngleDeg(pre.mean, post.mean);
      if (post.mag_std <= p.still_std_mps2 && tilt >= p.min_tilt_deg) {
        FallEvent e;
        e.impact_s = ti;
        e.start_s = ti - p.pre_gap_s - p.pre_window_s;
        e.end_s = post_t1;
        e.peak_mps2 = mag[peak];
        e.tilt_deg = tilt;
        e.post_std_mps2 = post.mag_std;
        e.free_fall = free_fall;
        events.push_back(e);
        blocked_until = ti + p.refractory_s;
      }
    }
    i = j;
  }
  return events;
}

}  // namespace ambulo::motion::clinical

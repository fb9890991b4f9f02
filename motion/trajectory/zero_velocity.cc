#include "motion/trajectory/zero_velocity.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace ambulo::motion::trajectory {
namespace {

Eigen::Vector3d Vec(const float* p) {
  return {static_cast<double>(p[0]), static_cast<double>(p[1]), static_cast<double>(p[2])};
}

// Half window in samples from a duration and the mean sample period.
std::size_t HalfWindow(const ImuStream& imu, double window_s) {
  const std::size_t n = imu.num_frames();
  if (n < 2) return 0;
  const double period = (imu.t.back() - imu.t.front()) / static_cast<double>(n - 1);
  if (!(period > 0)) return 0;
  return static_cast<std::size_t>(std::max(0.0, std::round(0.5 * window_s / period)));
}

// Centred moving average of x over [i - h, i + h] (clipped at the ends), via prefix sums.
std::vector<double> MovingMean(const std::vector<double>& x, std::size_t h) {
  const std::size_t n = x.size();
  std::vector<double> prefix(n + 1, 0.0);
  for (std::size_t i = 0; i < n; ++i) prefix[i + 1] = prefix[i] + x[i];
  std::vector<double> out(n);
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t lo = i >= h ? i - h : 0;
    const std::size_t hi = std::min(n, i + h + 1);
    out[i] = (prefix[hi] - prefix[lo]) / static_cast<double>(hi - lo);
  }
  return out;
}

}  // namespace

std::string_view ZuptDetectorName(ZuptDetector d) {
  switch (d) {
    case ZuptDetector::kAccMagnitude: return "acc";
    case ZuptDetector::kAngularRate: return "gyro";
    case ZuptDetector::kShoe: return "shoe";
  }
  return "?";
}

StatusOr<ZuptDetector> ParseZuptDetector(std::string_view name) {
  for (ZuptDetector d : {ZuptDetector::kAccMagnitude, ZuptDetector::kAngularRate,
                         ZuptDetector::kShoe}) {
    if (name == ZuptDetectorName(d)) return d;
  }
  return InvalidArgument("unknown zero-velocity detector '" + std::string(name) +
                         "' (expected acc, gyro or shoe)");
}

void DropShortRuns(std::span<const double> t, std::vector<std::uint8_t>& stationary,
                   double min_s) {
  const std::size_t n = stationary.size();
  std::size_t i = 0;
  while (i < n) {
    if (!stationary[i]) {
      ++i;
      continue;
    }
    std::size_t j = i;
    while (j + 1 < n && stationary[j + 1]) ++j;
    if (t[j] - t[i] < min_s) std::fill(stationary.begin() + static_cast<std::ptrdiff_t>(i),
                                       stationary.begin() + static_cast<std::ptrdiff_t>(j + 1), 0);
    i = j + 1;
  }
}

StatusOr<std::vector<std::uint8_t>> DetectStationary(const ImuStream& imu,
                                                     std::span<const Eigen::Quaterniond> q,
                                                     const ZuptParams& p) {
  const std::size_t n = imu.num_frames();
  std::vector<std::uint8_t> st(n, 0);
  if (n == 0) return st;
  switch (p.detector) {
    case ZuptDetector::kAccMagnitude: {
      if (q.size() != n) {
        return InvalidArgument("acceleration-magnitude detector needs one orientation per frame");
      }
      std::vector<std::uint8_t> moving(n, 0);
      for (std::size_t i = 0; i < n; ++i) {
        const Eigen::Vector3d a = q[i] * Vec(imu.frame(i) + ImuLayout::kAcc);
        const Eigen::Vector3d lin = a - Eigen::Vector3d(0, 0, kStandardGravity);
        moving[i] = lin.norm() > p.acc_threshold_m_s2 ? 1 : 0;
      }
      // Widen every moving sample by margin_s on both sides (two sweeps over time).
      std::vector<std::uint8_t> wide = moving;
      double last = -1e300;
      for (std::size_t i = 0; i < n; ++i) {
        if (moving[i]) last = imu.t[i];
        if (imu.t[i] - last <= p.margin_s) wide[i] = 1;
      }
      last = 1e300;
      for (std::size_t i = n; i-- > 0;) {
        if (moving[i]) last = imu.t[i];
        if (last - imu.t[i] <= p.margin_s) wide[i] = 1;
      }
      for (std::size_t i = 0; i < n; ++i) st[i] = wide[i] ? 0 : 1;
      break;
    }
    case ZuptDetector::kAngularRate: {
      std::vector<double> e(n);
      for (std::size_t i = 0; i < n; ++i) e[i] = Vec(imu.frame(i) + ImuLayout::kGyro).squaredNorm();
      const std::vector<double> m = MovingMean(e, HalfWindow(imu, p.window_s));
      const double th = p.gyro_threshold_rad_s * p.gyro_threshold_rad_s;
      for (std::size_t i = 0; i < n; ++i) st[i] = m[i] < th ? 1 : 0;
      break;
    }
    case ZuptDetector::kShoe: {
      const std::size_t h = HalfWindow(imu, p.window_s);
      std::vector<double> ax(n), ay(n), az(n);
      for (std::size_t i = 0; i < n; ++i) {
        const float* f = imu.frame(i);
        ax[i] = f[0];
        ay[i] = f[1];
        az[i] = f[2];
      }
      const std::vector<double> mx = MovingMean(ax, h), my = MovingMean(ay, h),
                                mz = MovingMean(az, h);
      const double ia = 1.0 / (p.shoe_sigma_acc_m_s2 * p.shoe_sigma_acc_m_s2);
      const double ig = 1.0 / (p.shoe_sigma_gyro_rad_s * p.shoe_sigma_gyro_rad_s);
      // Per-sample terms against the window mean direction of the sample's own window: the
      // exact GLRT uses the mean of the window being tested; using each sample's centred window
      // keeps it O(n) and differs only at window edges.
      std::vector<double> term(n);
      for (std::size_t i = 0; i < n; ++i) {
        const float* f = imu.frame(i);
        Eigen::Vector3d mean(mx[i], my[i], mz[i]);
        const double norm = mean.norm();
        Eigen::Vector3d gdir = Eigen::Vector3d::UnitZ();
        if (norm > 1e-9) gdir = mean / norm;
        const Eigen::Vector3d a = Vec(f + ImuLayout::kAcc);
        const Eigen::Vector3d w = Vec(f + ImuLayout::kGyro);
        term[i] = (a - kStandardGravity * gdir).squaredNorm() * ia + w.squaredNorm() * ig;
      }
      const std::vector<double> stat = MovingMean(term, h);
      for (std::size_t i = 0; i < n; ++i) st[i] = stat[i] < p.shoe_threshold ? 1 : 0;
      break;
    }
  }
  DropShortRuns(imu.t, st, p.min_stationary_s);
  return st;
}

}  // namespace ambulo::motion::trajectory

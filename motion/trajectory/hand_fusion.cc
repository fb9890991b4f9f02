#include "motion/trajectory/hand_fusion.h"

#include <algorithm>
#include <array>
#include <limits>
#include <numbers>
#include <cmath>
#include <cstdio>
#include <string>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>

namespace ambulo::motion::trajectory {
namespace {

std::string Num(double v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.3f", v);
  return buf;
}

// Linear interpolation of (t, y) at x (t increasing); held at the ends.
double Interp(std::span<const double> t, std::span<const double> y, double x, std::size_t& hint) {
  const std::size_t n = t.size();
  if (x <= t[0]) return y[0];
  if (x >= t[n - 1]) return y[n - 1];
  while (hint + 1 < n && t[hint + 1] < x) ++hint;
  while (hint > 0 && t[hint] > x) --hint;
  const double span = t[hint + 1] - t[hint];
  if (span <= 0) return y[hint + 1];
  const double a = (x - t[hint]) / span;
  return y[hint] + a * (y[hint + 1] - y[hint]);
}

// Centred box filter of `width` samples (odd), clipped at the ends.
std::vector<double> Box(const std::vector<double>& x, std::size_t width) {
  const std::size_t n = x.size();
  const std::size_t h = width / 2;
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

struct Peak {
  double offset_s = 0.0;
  double correlation = -2.0;
};

// Normalised cross-correlation of tracker-grid window [j0, j1) against the IMU grid, over the
// integer shifts m in [m_lo, m_hi]: IMU index = j + m.
Peak BestShift(const std::vector<double>& tracker, std::size_t j0, std::size_t j1,
               const std::vector<double>& imu, long m_lo, long m_hi, double base_offset_s,
               double dt) {
  std::vector<double> score(static_cast<std::size_t>(m_hi - m_lo + 1), -2.0);
  const long ni = static_cast<long>(imu.size());
  const std::size_t min_overlap = (j1 - j0) / 2;
  for (long m = m_lo; m <= m_hi; ++m) {
    const long lo = std::max<long>(static_cast<long>(j0), -m);
    const long hi = std::min<long>(static_cast<long>(j1), ni - m);
    if (hi - lo < static_cast<long>(std::max<std::size_t>(min_overlap, 8))) continue;
    double sa = 0, sb = 0;
    for (long j = lo; j < hi; ++j) {
      sa += tracker[static_cast<std::size_t>(j)];
      sb += imu[static_cast<std::size_t>(j + m)];
    }
    const double cnt = static_cast<double>(hi - lo);
    const double ma = sa / cnt, mb = sb / cnt;
    double sab = 0, saa = 0, sbb = 0;
    for (long j = lo; j < hi; ++j) {
      const double a = tracker[static_cast<std::size_t>(j)] - ma;
      const double b = imu[static_cast<std::size_t>(j + m)] - mb;
      sab += a * b;
      saa += a * a;
      sbb += b * b;
    }
    if (saa <= 0 || sbb <= 0) continue;
    score[static_cast<std::size_t>(m - m_lo)] = sab / std::sqrt(saa * sbb);
  }
  Peak best;
  std::size_t arg = 0;
  for (std::size_t i = 0; i < score.size(); ++i) {
    if (score[i] > best.correlation) {
      best.correlation = score[i];
      arg = i;
    }
  }
  if (best.correlation < -1.5) return best;
  double frac = 0.0;
  if (arg > 0 && arg + 1 < score.size() && score[arg - 1] > -1.5 && score[arg + 1] > -1.5) {
    const double ym = score[arg - 1], y0 = score[arg], yp = score[arg + 1];
    const double den = ym - 2 * y0 + yp;
    if (den < 0) frac = std::clamp(0.5 * (ym - yp) / den, -0.5, 0.5);
  }
  best.offset_s = base_offset_s + (static_cast<double>(m_lo) + static_cast<double>(arg) + frac) * dt;
  return best;
}

// Moving average of the usable tracker positions over ±half_s (the α reference without a
// pattern); frames without usable neighbours keep their own value.
std::vector<Eigen::Vector3d> SmoothTracker(std::span<const double> t, const TrackerOnImu& tr,
                                           double gate, double half_s) {
  const std::size_t n = t.size();
  std::vector<Eigen::Vector3d> out(tr.position_m);
  std::vector<Eigen::Vector3d> prefix(n + 1, Eigen::Vector3d::Zero());
  std::vector<double> count(n + 1, 0.0);
  for (std::size_t i = 0; i < n; ++i) {
    const bool ok = tr.confidence[i] > gate;
    prefix[i + 1] = prefix[i] + (ok ? tr.position_m[i] : Eigen::Vector3d::Zero());
    count[i + 1] = count[i] + (ok ? 1.0 : 0.0);
  }
  std::size_t lo = 0, hi = 0;
  for (std::size_t i = 0; i < n; ++i) {
    while (lo < i && t[i] - t[lo] > half_s) ++lo;
    while (hi < n && t[hi] - t[i] <= half_s) ++hi;
    const double c = count[hi] - count[lo];
    if (c > 0) out[i] = (prefix[hi] - prefix[lo]) / c;
  }
  return out;
}

void Summarise(FusedTrajectory& f) {
  f.final_position_m = f.position_m.empty() ? Eigen::Vector3d::Zero() : f.position_m.back();
  f.distance_m = 0.0;
  for (std::size_t i = 1; i < f.position_m.size(); ++i) {
    f.distance_m += (f.position_m[i] - f.position_m[i - 1]).norm();
  }
}

std::vector<Eigen::Vector3d> CentralDifference(std::span<const double> t,
                                               std::span<const Eigen::Vector3d> p) {
  const std::size_t n = p.size();
  std::vector<Eigen::Vector3d> v(n, Eigen::Vector3d::Zero());
  for (std::size_t i = 0; i < n && n > 1; ++i) {
    const std::size_t a = i == 0 ? 0 : i - 1, b = i + 1 < n ? i + 1 : n - 1;
    const double dt = t[b] - t[a];
    if (dt > 0) v[i] = (p[b] - p[a]) / dt;
  }
  return v;
}

void ThesisFusion(const FusionOptions& o, FusedTrajectory& f) {
  const std::size_t n = f.t.size();
  const double gate = o.confidence_gate;
  auto cf = [&](std::size_t i, double alpha) -> Eigen::Vector3d {
    if (f.tracker.confidence[i] > gate) {
      return alpha * f.imu_in_tracker_m[i] + (1.0 - alpha) * f.tracker.position_m[i];
    }
    return f.imu_in_tracker_m[i];
  };
  double alpha = o.fixed_alpha;
  if (alpha < 0.0 || alpha > 1.0) {
    std::vector<std::size_t> train;
    for (std::size_t i = 0; i < n; ++i) {
      if (f.t[i] >= o.training_start_s && f.t[i] <= o.training_end_s) train.push_back(i);
    }
    std::vector<Eigen::Vector3d> ref;
    if (o.training_pattern.empty()) ref = SmoothTracker(f.t, f.tracker, gate, 0.05);
    double best = std::numeric_limits<double>::infinity();
    alpha = 0.0;
    const double step = o.alpha_step > 0 ? o.alpha_step : 0.01;
    const int steps = static_cast<int>(std::round(1.0 / step));
    for (int s = 0; s <= steps; ++s) {
      const double a = std::min(1.0, s * step);
      double sum = 0.0;
      std::size_t cnt = 0;
      for (std::size_t i : train) {
        const Eigen::Vector3d p = cf(i, a);
        if (!o.training_pattern.empty()) {
          const double d = DistanceToPattern(p, o.training_pattern);
          sum += d * d;
          ++cnt;
        } else if (f.tracker.confidence[i] > gate) {
          sum += (p - ref[i]).squaredNorm();
          ++cnt;
        }
      }
      const double mse = cnt ? sum / static_cast<double>(cnt) : 0.0;
      if (mse < best - 1e-15) {
        best = mse;
        alpha = a;
      }
    }
  }
  f.alpha = alpha;
  f.position_m.resize(n);
  for (std::size_t i = 0; i < n; ++i) f.position_m[i] = cf(i, alpha);
  f.velocity_m_s = CentralDifference(f.t, f.position_m);
}

// Robust jitter of the raw tracker frames in [t0, t1] (tracker clock), scaled to confidence 1:
// 1.4826 · median |(p_i − mean of the other usable frames within ±0.05 s) · c_i| per axis.
double TrackerNoise(std::span<const HandSample> hand, double t0, double t1, double gate) {
  std::vector<double> r;
  std::size_t lo = 0;
  for (std::size_t i = 0; i < hand.size(); ++i) {
    const HandSample& h = hand[i];
    if (h.t < t0 || h.t > t1 || !(h.confidence > gate)) continue;
    while (lo < i && hand[lo].t < h.t - 0.05) ++lo;
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    int cnt = 0;
    for (std::size_t j = lo; j < hand.size() && hand[j].t <= h.t + 0.05; ++j) {
      if (j == i || !(hand[j].confidence > gate)) continue;
      sum += Eigen::Vector3d(hand[j].position_m[0], hand[j].position_m[1], hand[j].position_m[2]);
      ++cnt;
    }
    if (cnt < 2) continue;
    const Eigen::Vector3d d =
        (Eigen::Vector3d(h.position_m[0], h.position_m[1], h.position_m[2]) - sum / cnt) *
        static_cast<double>(h.confidence);
    for (int a = 0; a < 3; ++a) r.push_back(std::abs(d(a)));
  }
  if (r.size() < 30) return 0.0;
  std::nth_element(r.begin(), r.begin() + static_cast<std::ptrdiff_t>(r.size() / 2), r.end());
  return 1.4826 * r[r.size() / 2];
}

void KalmanFusion(const ImuStream& imu, const FusionOptions& o, FusedTrajectory& f) {
  const std::size_t n = f.t.size();
  KalmanFusionParams kp = o.kalman;
  kp.sigma_tracker_m = std::max(kp.sigma_tracker_m, f.tracker_sigma_m);
  f.tracker_sigma_m = kp.sigma_tracker_m;
  const double gate = o.confidence_gate;
  const std::vector<Eigen::Vector3d> aw = RemoveGravity(imu, f.imu.orientation);
  std::vector<Eigen::Vector3d> acc(n);
  for (std::size_t i = 0; i < n; ++i) acc[i] = f.registration.rotation * aw[i];

  using Vec3 = Eigen::Vector3d;
  using Mat3 = Eigen::Matrix3d;
  struct Axis {
    Vec3 x = Vec3::Zero();
    Mat3 p = Mat3::Zero();
  };
  // Storage for the RTS pass: per frame and axis the prior and posterior.
  std::vector<std::array<Vec3, 3>> x_prior(n), x_post(n);
  std::vector<std::array<Mat3, 3>> p_prior(n), p_post(n);
  std::array<Axis, 3> ax;
  for (int a = 0; a < 3; ++a) {
    ax[a].x << f.imu_in_tracker_m[0](a), 0.0, 0.0;
    ax[a].p.diagonal() << 0.02 * 0.02, 1e-4, kp.init_bias_sigma_m_s2 * kp.init_bias_sigma_m_s2;
  }
  const double qa2 = kp.acc_noise_m_s2_sqrt_hz * kp.acc_noise_m_s2_sqrt_hz;
  const double qb2 = kp.bias_walk_m_s2_sqrt_s * kp.bias_walk_m_s2_sqrt_s;
  const double rz = kp.zupt_sigma_m_s * kp.zupt_sigma_m_s;
  std::vector<std::uint8_t> zupt = f.imu.stationary;
  DropShortRuns(f.t, zupt, kp.zupt_min_run_s);
  double rejected_since = -1.0;  // time of the first of consecutive rejections
  auto update = [](Axis& s, int row, double z, double r) {
    const double sv = s.p(row, row) + r;
    const Vec3 k = s.p.col(row) / sv;
    const double y = z - s.x(row);
    s.x += k * y;
    Mat3 ikh = Mat3::Identity();
    ikh.col(row) -= k;
    s.p = ikh * s.p * ikh.transpose() + k * r * k.transpose();
  };
  auto store = [&](std::vector<std::array<Vec3, 3>>& xs, std::vector<std::array<Mat3, 3>>& ps,
                   std::size_t k) {
    for (int a = 0; a < 3; ++a) {
      xs[k][a] = ax[a].x;
      ps[k][a] = ax[a].p;
    }
  };
  auto measure = [&](std::size_t k) {
    const float c = f.tracker.confidence[k];
    if (c > gate) {
      const double sigma = kp.sigma_tracker_m / static_cast<double>(c);
      const double r = sigma * sigma;
      double d2 = 0.0;
      for (int a = 0; a < 3; ++a) {
        const double y = f.tracker.position_m[k](a) - ax[a].x(0);
        d2 += y * y / (ax[a].p(0, 0) + r);
      }
      // Innovations beyond the gate are glitches, unless the tracker has disagreed for longer
      // than a glitch lasts (then the filter, not the tracker, is off).
      bool accept = d2 <= kp.glitch_chi2;
      if (!accept) {
        if (rejected_since < 0) rejected_since = f.t[k];
        if (f.t[k] - rejected_since > 0.3) accept = true;
        else ++f.rejected_glitches;
      }
      if (accept) {
        rejected_since = -1.0;
        for (int a = 0; a < 3; ++a) update(ax[a], 0, f.tracker.position_m[k](a), r);
      }
    }
    if (zupt[k] && (kp.zupt_when_tracked || !(c > gate))) {
      for (int a = 0; a < 3; ++a) update(ax[a], 1, 0.0, rz);
    }
  };
  store(x_prior, p_prior, 0);
  measure(0);
  store(x_post, p_post, 0);
  for (std::size_t k = 1; k < n; ++k) {
    const double dt = f.t[k] - f.t[k - 1];
    Mat3 fm;
    fm << 1, dt, -0.5 * dt * dt, 0, 1, -dt, 0, 0, 1;
    Mat3 q = Mat3::Zero();
    q(0, 0) = qa2 * dt * dt * dt / 3.0;
    q(0, 1) = q(1, 0) = qa2 * dt * dt / 2.0;
    q(1, 1) = qa2 * dt;
    q(2, 2) = qb2 * dt;
    const Vec3 u = 0.5 * (acc[k] + acc[k - 1]);
    for (int a = 0; a < 3; ++a) {
      Vec3 x = fm * ax[a].x;
      x(0) += 0.5 * u(a) * dt * dt;
      x(1) += u(a) * dt;
      ax[a].x = x;
      ax[a].p = fm * ax[a].p * fm.transpose() + q;
    }
    store(x_prior, p_prior, k);
    measure(k);
    store(x_post, p_post, k);
  }
  // Rauch–Tung–Striebel: x_s[k] = x⁺[k] + C (x_s[k+1] − x⁻[k+1]), C = P⁺[k] Fᵀ (P⁻[k+1])⁻¹.
  std::array<Vec3, 3> xs = x_post[n - 1];
  f.position_m.assign(n, Vec3::Zero());
  f.velocity_m_s.assign(n, Vec3::Zero());
  for (int a = 0; a < 3; ++a) {
    f.position_m[n - 1](a) = xs[a](0);
    f.velocity_m_s[n - 1](a) = xs[a](1);
  }
  for (std::size_t k = n - 1; k-- > 0;) {
    const double dt = f.t[k + 1] - f.t[k];
    Mat3 fm;
    fm << 1, dt, -0.5 * dt * dt, 0, 1, -dt, 0, 0, 1;
    for (int a = 0; a < 3; ++a) {
      const Mat3 c = p_post[k][a] * fm.transpose() * p_prior[k + 1][a].inverse();
      xs[a] = x_post[k][a] + c * (xs[a] - x_prior[k + 1][a]);
      f.position_m[k](a) = xs[a](0);
      f.velocity_m_s[k](a) = xs[a](1);
    }
  }
}

}  // namespace

ReconstructOptions WristReconstructOptions() {
  ReconstructOptions o;
  o.zupt.detector = ZuptDetector::kShoe;
  o.zupt.shoe_sigma_acc_m_s2 = 0.1;
  o.zupt.shoe_sigma_gyro_rad_s = 0.02;
  o.zupt.window_s = 0.2;
  o.zupt.shoe_threshold = 6.0;
  o.zupt.min_stationary_s = 0.1;
  return o;
}

std::string_view FusionModeName(FusionMode m) {
  switch (m) {
    case FusionMode::kThesis: return "thesis";
    case FusionMode::kKalman: return "kalman";
  }
  return "?";
}

StatusOr<FusionMode> ParseFusionMode(std::string_view name) {
  if (name == "thesis") return FusionMode::kThesis;
  if (name == "kalman") return FusionMode::kKalman;
  return InvalidArgument("unknown fusion mode '" + std::string(name) +
                         "' (expected kalman or thesis)");
}

StatusOr<ClockSync> EstimateClockOffset(std::span<const double> imu_t,
                                        std::span<const double> vertical_acc,
                                        std::span<const HandSample> hand,
                                        const Eigen::Vector3d& tracker_up,
                                        const ClockSyncParams& p, double gate) {
  if (imu_t.size() != vertical_acc.size() || imu_t.size() < 2) {
    return InvalidArgument("clock sync: need one vertical acceleration per IMU frame (>= 2)");
  }
  if (!(p.grid_rate_hz > 0) || !(p.max_offset_s >= 0) || !(p.signature_window_s > 0)) {
    return InvalidArgument("clock sync: grid_rate_hz and signature_window_s must be > 0 and "
                           "max_offset_s >= 0");
  }
  if (tracker_up.norm() < 1e-9) return InvalidArgument("hand_tracker.up must be non-zero");
  const Eigen::Vector3d up = tracker_up.normalized();
  std::vector<double> ht, hh;
  for (const HandSample& s : hand) {
    if (s.confidence > gate) {
      ht.push_back(s.t);
      hh.push_back(up.dot(Eigen::Vector3d(s.position_m[0], s.position_m[1], s.position_m[2])));
    }
  }
  if (ht.size() < 10) {
    return FailedPrecondition("hand: fewer than 10 frames with confidence > " + Num(gate) +
                              "; cannot synchronise the tracker clock");
  }
  const double i0 = imu_t.front(), i1 = imu_t.back(), h0 = ht.front(), h1 = ht.back();
  if (h1 + p.max_offset_s < i0 || h0 - p.max_offset_s > i1) {
    return FailedPrecondition("hand: the tracker record (t " + Num(h0) + ".." + Num(h1) +
                              " s) never overlaps the IMU record (t " + Num(i0) + ".." +
                              Num(i1) + " s) for any clock offset within ±" +
                              Num(p.max_offset_s) + " s");
  }
  const double dt = 1.0 / p.grid_rate_hz;
  const std::size_t width = std::max<std::size_t>(1, static_cast<std::size_t>(
                                                         std::round(p.smoothing_s / dt)) | 1);
  // IMU vertical acceleration on its grid.
  const std::size_t ni = static_cast<std::size_t>((i1 - i0) / dt) + 1;
  std::vector<double> gi(ni);
  std::size_t hint = 0;
  for (std::size_t k = 0; k < ni; ++k) gi[k] = Interp(imu_t, vertical_acc, i0 + k * dt, hint);
  gi = Box(Box(gi, width), width);
  // Tracker height, smoothed identically, then differentiated twice.
  const std::size_t nh = static_cast<std::size_t>((h1 - h0) / dt) + 1;
  if (nh < 16) return FailedPrecondition("hand: the tracker record is too short to synchronise");
  std::vector<double> gh(nh);
  hint = 0;
  for (std::size_t k = 0; k < nh; ++k) gh[k] = Interp(ht, hh, h0 + k * dt, hint);
  gh = Box(Box(gh, width), width);
  std::vector<double> ah(nh, 0.0);
  for (std::size_t k = 1; k + 1 < nh; ++k) ah[k] = (gh[k + 1] - 2 * gh[k] + gh[k - 1]) / (dt * dt);
  ah[0] = ah[1];
  ah[nh - 1] = ah[nh - 2];
  // Candidate offsets base + m·dt with |offset| <= max_offset_s; IMU index = tracker index + m.
  const double base = i0 - h0;
  const long m_lo = static_cast<long>(std::ceil((-p.max_offset_s - base) / dt));
  const long m_hi = static_cast<long>(std::floor((p.max_offset_s - base) / dt));
  const std::size_t nw = std::min(nh, static_cast<std::size_t>(p.signature_window_s / dt));
  ClockSync out;
  const Peak start = BestShift(ah, 0, nw, gi, m_lo, m_hi, base, dt);
  const Peak end = BestShift(ah, nh - nw, nh, gi, m_lo, m_hi, base, dt);
  out.start_correlation = start.correlation;
  out.end_correlation = end.correlation;
  const bool s_ok = start.correlation >= p.min_correlation;
  const bool e_ok = end.correlation >= p.min_correlation && nh > nw;
  if (s_ok) out.start_offset_s = start.offset_s;
  if (e_ok) out.end_offset_s = end.offset_s;
  if (!s_ok && !e_ok) {
    return FailedPrecondition(
        "hand: no tap signature found (normalised correlation of vertical accelerations " +
        Num(std::max(start.correlation, end.correlation)) + " < " + Num(p.min_correlation) +
        " in the first and last " + Num(p.signature_window_s) +
        " s); tap the box three times at the start and the end, or give the clock offset");
  }
  if (s_ok && e_ok) {
    if (std::abs(start.offset_s - end.offset_s) <= p.max_disagreement_s) {
      out.offset_s = 0.5 * (start.offset_s + end.offset_s);
    } else {
      out.offset_s = start.correlation >= end.correlation ? start.offset_s : end.offset_s;
    }
  } else {
    out.offset_s = s_ok ? start.offset_s : end.offset_s;
  }
  return out;
}

TrackerOnImu InterpolateTracker(std::span<const HandSample> hand, double offset_s,
                                std::span<const double> imu_t, double max_gap_s) {
  TrackerOnImu out;
  const std::size_t n = imu_t.size();
  out.position_m.assign(n, Eigen::Vector3d::Zero());
  out.confidence.assign(n, 0.0f);
  const std::size_t m = hand.size();
  if (m == 0) return out;
  auto pos = [&](std::size_t j) {
    return Eigen::Vector3d(hand[j].position_m[0], hand[j].position_m[1], hand[j].position_m[2]);
  };
  std::size_t j = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double tau = imu_t[i] - offset_s;
    if (tau < hand[0].t || tau > hand[m - 1].t) continue;
    while (j + 1 < m && hand[j + 1].t < tau) ++j;
    if (j + 1 >= m || hand[j].t >= tau) {
      // Exactly on a frame (or the last one).
      const std::size_t k = (j + 1 < m && hand[j + 1].t == tau) ? j + 1 : j;
      out.position_m[i] = pos(k);
      out.confidence[i] = hand[k].confidence;
      continue;
    }
    const double span = hand[j + 1].t - hand[j].t;
    if (span > max_gap_s) continue;
    const double a = span > 0 ? (tau - hand[j].t) / span : 1.0;
    out.position_m[i] = (1.0 - a) * pos(j) + a * pos(j + 1);
    out.confidence[i] = std::min(hand[j].confidence, hand[j + 1].confidence);
  }
  return out;
}

StatusOr<Registration> Register(std::span<const double> t,
                                std::span<const Eigen::Vector3d> world_m,
                                const TrackerOnImu& tracker, double start_s, double end_s,
                                double gate, std::size_t min_pairs) {
  std::vector<std::size_t> idx;
  for (std::size_t i = 0; i < t.size(); ++i) {
    if (t[i] >= start_s && t[i] <= end_s && tracker.confidence[i] > gate) idx.push_back(i);
  }
  if (idx.size() < std::max<std::size_t>(min_pairs, 3)) {
    return FailedPrecondition("fusion: the training segment (IMU t " + Num(start_s) + ".." +
                              Num(end_s) + " s) has " + std::to_string(idx.size()) +
                              " frames with tracker confidence > " + Num(gate) + ", need " +
                              std::to_string(std::max<std::size_t>(min_pairs, 3)) +
                              " to register the IMU to the tracker");
  }
  Eigen::Matrix3Xd src(3, idx.size()), dst(3, idx.size());
  for (std::size_t k = 0; k < idx.size(); ++k) {
    src.col(static_cast<Eigen::Index>(k)) = world_m[idx[k]];
    dst.col(static_cast<Eigen::Index>(k)) = tracker.position_m[idx[k]];
  }
  // The training motion must span a plane (three squares do) for the rotation to be determined.
  const Eigen::Matrix3Xd centred = src.colwise() - src.rowwise().mean();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(centred * centred.transpose() /
                                                          static_cast<double>(idx.size()));
  if (es.eigenvalues()(1) < 0.01 * 0.01) {
    return FailedPrecondition("fusion: the IMU path in the training segment spans less than a "
                              "plane (second principal spread " +
                              Num(std::sqrt(std::max(0.0, es.eigenvalues()(1)))) +
                              " m < 0.01 m); trace the training squares");
  }
  const Eigen::Matrix4d tf = Eigen::umeyama(src, dst, false);
  Registration r;
  r.rotation = tf.topLeftCorner<3, 3>();
  r.translation = tf.topRightCorner<3, 1>();
  double sum = 0.0;
  for (std::size_t k = 0; k < idx.size(); ++k) {
    sum += (r.Apply(src.col(static_cast<Eigen::Index>(k))) -
            dst.col(static_cast<Eigen::Index>(k))).squaredNorm();
  }
  r.residual_rms_m = std::sqrt(sum / static_cast<double>(idx.size()));
  r.pairs = idx.size();
  return r;
}

std::vector<Eigen::Vector3d> TrackerOnly(const TrackerOnImu& tracker, double gate) {
  const std::size_t n = tracker.confidence.size();
  std::vector<Eigen::Vector3d> out(n, Eigen::Vector3d::Zero());
  std::ptrdiff_t prev = -1;
  for (std::size_t i = 0; i <= n; ++i) {
    if (i < n && !(tracker.confidence[i] > gate)) continue;
    // Fill (prev, i) between usable frames prev and i.
    for (std::size_t k = static_cast<std::size_t>(prev + 1); k < i; ++k) {
      if (prev < 0 && i == n) break;
      if (prev < 0) out[k] = tracker.position_m[i];
      else if (i == n) out[k] = tracker.position_m[static_cast<std::size_t>(prev)];
      else {
        const double a = static_cast<double>(k - static_cast<std::size_t>(prev)) /
                         static_cast<double>(i - static_cast<std::size_t>(prev));
        out[k] = (1 - a) * tracker.position_m[static_cast<std::size_t>(prev)] +
                 a * tracker.position_m[i];
      }
    }
    if (i < n) {
      out[i] = tracker.position_m[i];
      prev = static_cast<std::ptrdiff_t>(i);
    }
  }
  return out;
}

double DistanceToPattern(const Eigen::Vector3d& p, std::span<const Eigen::Vector3d> pattern) {
  if (pattern.empty()) return 0.0;
  if (pattern.size() == 1) return (p - pattern[0]).norm();
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < pattern.size(); ++i) {
    const Eigen::Vector3d& a = pattern[i];
    const Eigen::Vector3d& b = pattern[(i + 1) % pattern.size()];
    const Eigen::Vector3d ab = b - a;
    const double l2 = ab.squaredNorm();
    const double s = l2 > 0 ? std::clamp((p - a).dot(ab) / l2, 0.0, 1.0) : 0.0;
    best = std::min(best, (p - (a + s * ab)).norm());
  }
  return best;
}

namespace {
void PlaneAxes(const Eigen::Vector3d& up_in, Eigen::Vector3d& up, Eigen::Vector3d& e1,
               Eigen::Vector3d& e2) {
  up = up_in.norm() > 1e-9 ? up_in.normalized() : Eigen::Vector3d::UnitY();
  e1 = Eigen::Vector3d::UnitX() - up.x() * up;
  if (e1.norm() < 1e-6) e1 = Eigen::Vector3d::UnitZ() - up.z() * up;
  e1.normalize();
  e2 = up.cross(e1).normalized();
}
}  // namespace

std::vector<Eigen::Vector3d> SquarePattern(double side_m, double height_m,
                                           const Eigen::Vector3d& up_in) {
  Eigen::Vector3d up, e1, e2;
  PlaneAxes(up_in, up, e1, e2);
  const Eigen::Vector3d c = height_m * up;
  const double h = 0.5 * side_m;
  return {c + h * e1 + h * e2, c - h * e1 + h * e2, c - h * e1 - h * e2, c + h * e1 - h * e2};
}

std::vector<Eigen::Vector3d> TrianglePattern(double side_m, double height_m,
                                             const Eigen::Vector3d& up_in) {
  Eigen::Vector3d up, e1, e2;
  PlaneAxes(up_in, up, e1, e2);
  const Eigen::Vector3d c = height_m * up;
  const double r = side_m / std::sqrt(3.0);
  std::vector<Eigen::Vector3d> out;
  for (int k = 0; k < 3; ++k) {
    const double a = std::numbers::pi / 2 + k * 2 * std::numbers::pi / 3;
    out.push_back(c + r * (std::cos(a) * e1 + std::sin(a) * e2));
  }
  return out;
}

StatusOr<FusedTrajectory> FuseHand(const ImuStream& imu, std::span<const HandSample> hand,
                                   const FusionOptions& o) {
  if (hand.empty()) return InvalidArgument("hand: no tracker frames to fuse");
  for (std::size_t i = 0; i < hand.size(); ++i) {
    const HandSample& s = hand[i];
    if (!std::isfinite(s.t) || !std::isfinite(s.position_m[0]) || !std::isfinite(s.position_m[1]) ||
        !std::isfinite(s.position_m[2]) || !std::isfinite(s.confidence)) {
      return InvalidArgument("hand: row " + std::to_string(i) + ": value is not finite");
    }
    if (s.confidence < 0.0f || s.confidence > 1.0f) {
      return InvalidArgument("hand: row " + std::to_string(i) + ": confidence " +
                             Num(s.confidence) + " outside [0, 1]");
    }
    if (i > 0 && s.t < hand[i - 1].t) {
      return InvalidArgument("hand: row " + std::to_string(i) + ": t decreases");
    }
  }
  if (!(o.confidence_gate >= 0.0 && o.confidence_gate < 1.0)) {
    return InvalidArgument("fusion: confidence_gate must be in [0, 1)");
  }
  FusedTrajectory f;
  f.mode = o.mode;
  AMBULO_ASSIGN_OR_RETURN(f.imu, Reconstruct(imu, o.imu));
  f.t = f.imu.t;
  const std::size_t n = f.t.size();
  if (o.fixed_offset) {
    f.sync.offset_s = o.fixed_offset_s;
    f.sync.estimated = false;
  } else {
    const std::vector<Eigen::Vector3d> aw = RemoveGravity(imu, f.imu.orientation);
    std::vector<double> vz(n);
    for (std::size_t i = 0; i < n; ++i) vz[i] = aw[i].z();
    AMBULO_ASSIGN_OR_RETURN(f.sync, EstimateClockOffset(f.t, vz, hand, o.tracker_up, o.sync,
                                                        o.confidence_gate));
  }
  f.tracker = InterpolateTracker(hand, f.sync.offset_s, f.t, o.max_interp_gap_s);
  std::size_t usable = 0;
  for (float c : f.tracker.confidence) usable += c > o.confidence_gate;
  f.usable_fraction = n ? static_cast<double>(usable) / static_cast<double>(n) : 0.0;
  if (usable == 0) {
    return FailedPrecondition("hand: with clock offset " + Num(f.sync.offset_s) +
                              " s no tracker frame with confidence > " +
                              Num(o.confidence_gate) + " overlaps the IMU record");
  }
  FusionOptions opt = o;
  if (!std::isfinite(opt.training_start_s)) opt.training_start_s = f.t.front();
  if (!std::isfinite(opt.training_end_s)) opt.training_end_s = opt.training_start_s + o.default_training_s;
  if (opt.training_end_s <= opt.training_start_s) {
    return InvalidArgument("fusion: training_end_s must be after training_start_s");
  }
  AMBULO_ASSIGN_OR_RETURN(f.registration,
                          Register(f.t, f.imu.position_m, f.tracker, opt.training_start_s,
                                   opt.training_end_s, o.confidence_gate, o.min_training_pairs));
  f.imu_in_tracker_m.resize(n);
  for (std::size_t i = 0; i < n; ++i) f.imu_in_tracker_m[i] = f.registration.Apply(f.imu.position_m[i]);
  switch (o.mode) {
    case FusionMode::kThesis: ThesisFusion(opt, f); break;
    case FusionMode::kKalman:
      if (o.kalman.estimate_tracker_noise) {
        f.tracker_sigma_m = TrackerNoise(hand, opt.training_start_s - f.sync.offset_s,
                                         opt.training_end_s - f.sync.offset_s, o.confidence_gate);
      }
      KalmanFusion(imu, opt, f);
      break;
  }
  Summarise(f);
  return f;
}

}  // namespace ambulo::motion::trajectory

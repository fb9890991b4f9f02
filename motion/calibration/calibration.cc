#include "motion/calibration/calibration.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>

#include "motion/signal/rotation.h"

namespace ambulo::motion::calibration {
namespace {

constexpr double kRadToDeg = 180.0 / std::numbers::pi;

std::string Fmt(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.4g", v);
  return buf;
}

// Box averages of an IMU's accelerometer and gyroscope over time windows (prefix sums).
class ImuWindows {
 public:
  explicit ImuWindows(const ImuStream& imu) : t_(imu.t) {
    const std::size_t n = t_.size();
    acc_.assign(n + 1, Eigen::Vector3d::Zero());
    gyro_.assign(n + 1, Eigen::Vector3d::Zero());
    for (std::size_t i = 0; i < n; ++i) {
      const float* f = imu.frame(i);
      acc_[i + 1] = acc_[i] + Eigen::Vector3d(f[0], f[1], f[2]);
      gyro_[i + 1] = gyro_[i] + Eigen::Vector3d(f[3], f[4], f[5]);
    }
    max_gap_ = 3.0 * signal::MedianInterval(t_);
  }

  double front() const { return t_.front(); }
  double back() const { return t_.back(); }

  // Triangle-weighted mean over samples in (c − h, c + h), weight 1 − |t − c| / h. With h the
  // camera interval this is the kernel that the second difference of positions sampled every h
  // applies to the true acceleration, so both sides see the same averaging. With no sample
  // inside, linear interpolation at c between neighbours closer than 3 IMU intervals. False
  // when the IMU does not cover c.
  bool At(double c, double h, Eigen::Vector3d* acc, Eigen::Vector3d* gyro) const {
    const std::size_t n = t_.size();
    if (n < 2 || c < t_.front() - 0.5 * h || c > t_.back() + 0.5 * h) return false;
    const auto lo = static_cast<std::size_t>(std::upper_bound(t_.begin(), t_.end(), c - h) - t_.begin());
    const auto hi = static_cast<std::size_t>(std::lower_bound(t_.begin(), t_.end(), c + h) - t_.begin());
    if (hi > lo) {
      Eigen::Vector3d sa = Eigen::Vector3d::Zero(), sg = Eigen::Vector3d::Zero();
      double sw = 0;
      for (std::size_t i = lo; i < hi; ++i) {
        const double w = 1.0 - std::abs(t_[i] - c) / h;
        if (w <= 0) continue;
        sa += w * (acc_[i + 1] - acc_[i]);
        sg += w * (gyro_[i + 1] - gyro_[i]);
        sw += w;
      }
      if (sw > 0) {
        *acc = sa / sw;
        *gyro = sg / sw;
        return true;
      }
    }
    const auto j = static_cast<std::size_t>(std::upper_bound(t_.begin(), t_.end(), c) - t_.begin());
    if (j == 0 || j >= n) return false;
    const double span = t_[j] - t_[j - 1];
    if (span > max_gap_ || span <= 0) return false;
    const double a = (c - t_[j - 1]) / span;
    *acc = (1 - a) * (acc_[j] - acc_[j - 1]) + a * (acc_[j + 1] - acc_[j]);
    *gyro = (1 - a) * (gyro_[j] - gyro_[j - 1]) + a * (gyro_[j + 1] - gyro_[j]);
    return true;
  }

  // As At() for the accelerometer, but every sample is first rotated by rot(t_sample).
  template <typename Rot>
  bool RotatedAt(double c, double h, const Rot& rot, Eigen::Vector3d* acc) const {
    const std::size_t n = t_.size();
    if (n < 2 || c < t_.front() - 0.5 * h || c > t_.back() + 0.5 * h) return false;
    const auto lo = static_cast<std::size_t>(std::upper_bound(t_.begin(), t_.end(), c - h) - t_.begin());
    const auto hi = static_cast<std::size_t>(std::lower_bound(t_.begin(), t_.end(), c + h) - t_.begin());
    Eigen::Vector3d sa = Eigen::Vector3d::Zero();
    double sw = 0;
    for (std::size_t i = lo; i < hi; ++i) {
      const double w = 1.0 - std::abs(t_[i] - c) / h;
      if (w <= 0) continue;
      sa += w * (rot(t_[i]) * Eigen::Vector3d(acc_[i + 1] - acc_[i]));
      sw += w;
    }
    if (sw > 0) {
      *acc = sa / sw;
      return true;
    }
    Eigen::Vector3d a, g;
    if (!At(c, h, &a, &g)) return false;
    *acc = rot(c) * a;
    return true;
  }

 private:
  std::vector<double> t_;
  std::vector<Eigen::Vector3d> acc_, gyro_;  // prefix sums, size n + 1
  double max_gap_ = 0.0;
};

struct CameraFrame {
  double t = 0.0;
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
  bool tracked = false;
  bool usable = false;  // tracked and (for a wrist) thumb tracked and hand open
};

// Camera-derived quantities of one tracked run.
struct Run {
  std::vector<double> t;
  std::vector<Eigen::Vector3d> r;      // virtual specific force, correct sensor frame
  std::vector<double> cam_rate;        // |ω| of the joint, rad/s
  std::vector<char> good;              // usable and past warm-up
  std::vector<Eigen::Quaterniond> sensor_to_cam;  // smoothed joint orientation ⊗ mount
};

double Pearson(const std::vector<double>& a, const std::vector<double>& b) {
  const std::size_t n = a.size();
  if (n < 3) return std::nan("");
  double ma = 0, mb = 0;
  for (std::size_t i = 0; i < n; ++i) { ma += a[i]; mb += b[i]; }
  ma /= static_cast<double>(n);
  mb /= static_cast<double>(n);
  double sab = 0, saa = 0, sbb = 0;
  for (std::size_t i = 0; i < n; ++i) {
    sab += (a[i] - ma) * (b[i] - mb);
    saa += (a[i] - ma) * (a[i] - ma);
    sbb += (b[i] - mb) * (b[i] - mb);
  }
  if (saa <= 1e-12 * static_cast<double>(n) || sbb <= 1e-12 * static_cast<double>(n)) return std::nan("");
  return sab / std::sqrt(saa * sbb);
}

struct Measured {
  std::vector<std::vector<Eigen::Vector3d>> m;   // per run, smoothed IMU acc
  std::vector<std::vector<double>> imu_rate;     // per run, |smoothed gyro|
  std::vector<std::vector<char>> covered;        // per run
};

StatusOr<Measured> MeasureAt(const std::vector<Run>& runs, const ImuWindows& imu, double offset,
                             double half_window, const signal::SmoothingParams& sp) {
  Measured out;
  for (const Run& run : runs) {
    const std::size_t n = run.t.size();
    std::vector<Eigen::Vector3d> acc(n), gyro(n);
    std::vector<char> cov(n, 0);
    for (std::size_t i = 0; i < n; ++i)
      cov[i] = imu.At(run.t[i] + offset, half_window, &acc[i], &gyro[i]) ? 1 : 0;
    // Holes are filled with the nearest covered value so that the smoother sees a continuous
    // input; they stay marked as not covered.
    std::ptrdiff_t last = -1;
    for (std::size_t i = 0; i < n; ++i) {
      if (cov[i]) {
        if (last < 0)
          for (std::size_t j = 0; j < i; ++j) { acc[j] = acc[i]; gyro[j] = gyro[i]; }
        last = static_cast<std::ptrdiff_t>(i);
      } else if (last >= 0) {
        acc[i] = acc[static_cast<std::size_t>(last)];
        gyro[i] = gyro[static_cast<std::size_t>(last)];
      }
    }
    std::vector<Eigen::Vector3d> ms(n), gs(n);
    std::vector<double> c(n);
    if (last >= 0) {
      for (int k = 0; k < 3; ++k) {
        for (std::size_t i = 0; i < n; ++i) c[i] = acc[i][k];
        AMBULO_ASSIGN_OR_RETURN(std::vector<double> s, signal::Smooth(run.t, c, sp));
        for (std::size_t i = 0; i < n; ++i) ms[i][k] = s[i];
        for (std::size_t i = 0; i < n; ++i) c[i] = gyro[i][k];
        AMBULO_ASSIGN_OR_RETURN(std::vector<double> g, signal::Smooth(run.t, c, sp));
        for (std::size_t i = 0; i < n; ++i) gs[i][k] = g[i];
      }
    }
    std::vector<double> rate(n);
    for (std::size_t i = 0; i < n; ++i) rate[i] = gs[i].norm();
    out.m.push_back(std::move(ms));
    out.imu_rate.push_back(std::move(rate));
    out.covered.push_back(std::move(cov));
  }
  return out;
}

// The accelerometer filtered in the camera frame: every IMU sample is rotated into the correct
// sensor frame by the current estimate q and into the camera frame by the joint orientation at
// its time, averaged and smoothed there exactly like the camera signal, and rotated back into
// the correct sensor frame at the frame time. With q right, this is the same operation the
// camera side went through, so the smoother and the rotation no longer have to commute.
StatusOr<std::vector<std::vector<Eigen::Vector3d>>> MeasureInCameraFrame(
    const std::vector<Run>& runs, const ImuWindows& imu, double offset, double half_window,
    const signal::SmoothingParams& sp, const Eigen::Quaterniond& q) {
  std::vector<std::vector<Eigen::Vector3d>> out;
  for (const Run& run : runs) {
    const std::size_t n = run.t.size();
    std::vector<Eigen::Vector3d> a(n, Eigen::Vector3d::Zero());
    std::vector<char> cov(n, 0);
    auto rot = [&](double t_imu) {
      const double tc = t_imu - offset;
      const auto j = static_cast<std::size_t>(std::upper_bound(run.t.begin(), run.t.end(), tc) - run.t.begin());
      if (j == 0) return Eigen::Quaterniond(run.sensor_to_cam.front() * q);
      if (j >= n) return Eigen::Quaterniond(run.sensor_to_cam.back() * q);
      const double u = (tc - run.t[j - 1]) / (run.t[j] - run.t[j - 1]);
      return Eigen::Quaterniond(run.sensor_to_cam[j - 1].slerp(u, run.sensor_to_cam[j]) * q);
    };
    for (std::size_t i = 0; i < n; ++i) cov[i] = imu.RotatedAt(run.t[i] + offset, half_window, rot, &a[i]) ? 1 : 0;
    std::ptrdiff_t last = -1;
    for (std::size_t i = 0; i < n; ++i) {
      if (cov[i]) {
        if (last < 0)
          for (std::size_t j = 0; j < i; ++j) a[j] = a[i];
        last = static_cast<std::ptrdiff_t>(i);
      } else if (last >= 0) {
        a[i] = a[static_cast<std::size_t>(last)];
      }
    }
    std::vector<Eigen::Vector3d> m(n, Eigen::Vector3d::Zero());
    std::vector<double> c(n);
    for (int k = 0; k < 3; ++k) {
      for (std::size_t i = 0; i < n; ++i) c[i] = a[i][k];
      AMBULO_ASSIGN_OR_RETURN(std::vector<double> sm, signal::Smooth(run.t, c, sp));
      for (std::size_t i = 0; i < n; ++i) m[i][k] = sm[i];
    }
    for (std::size_t i = 0; i < n; ++i) m[i] = run.sensor_to_cam[i].conjugate() * m[i];
    out.push_back(std::move(m));
  }
  return out;
}

// Mean correlation of |r| with |m| and of the camera's with the gyro's angular speed.
double OffsetScore(const std::vector<Run>& runs, const Measured& meas) {
  std::vector<double> ra, ma, rw, mw;
  for (std::size_t k = 0; k < runs.size(); ++k) {
    for (std::size_t i = 0; i < runs[k].t.size(); ++i) {
      if (!runs[k].good[i] || !meas.covered[k][i]) continue;
      ra.push_back(runs[k].r[i].norm());
      ma.push_back(meas.m[k][i].norm());
      rw.push_back(runs[k].cam_rate[i]);
      mw.push_back(meas.imu_rate[k][i]);
    }
  }
  const double ca = Pearson(ra, ma);
  const double cw = Pearson(rw, mw);
  double s = 0;
  int n = 0;
  if (std::isfinite(ca)) { s += ca; ++n; }
  if (std::isfinite(cw)) { s += cw; ++n; }
  return n > 0 ? s / n : std::nan("");
}

bool EndsWith(std::string_view s, std::string_view suffix) {
  return s.size() >= suffix.size() && s.substr(s.size() - suffix.size()) == suffix;
}

}  // namespace

std::string_view EstimatorName(Estimator e) { return e == Estimator::kWahba ? "wahba" : "thesis"; }

StatusOr<Estimator> ParseEstimator(std::string_view name) {
  if (name == "wahba") return Estimator::kWahba;
  if (name == "thesis") return Estimator::kThesis;
  return InvalidArgument("unknown calibration method '" + std::string(name) + "' (expected wahba or thesis)");
}

Status CheckUnitQuaternion(const Eigen::Quaterniond& q, std::string_view what) {
  const double n = q.norm();
  if (!std::isfinite(n) || std::abs(n - 1.0) > 1e-3)
    return InvalidArgument(std::string(what) + ": not a unit quaternion (norm " + Fmt(n) + ")");
  return Status::Ok();
}

StatusOr<Eigen::Quaterniond> SolveWahba(std::span<const Eigen::Vector3d> reference,
                                        std::span<const Eigen::Vector3d> measured,
                                        std::span<const double> weights) {
  if (reference.size() != measured.size() || (!weights.empty() && weights.size() != measured.size()))
    return InvalidArgument("wahba: vector lists differ in length");
  Eigen::Matrix3d b = Eigen::Matrix3d::Zero();
  int used = 0;
  for (std::size_t i = 0; i < measured.size(); ++i) {
    if (!reference[i].allFinite() || !measured[i].allFinite()) return InvalidArgument("wahba: non-finite vector");
    if (reference[i].norm() < 1e-12 || measured[i].norm() < 1e-12) continue;
    b += (weights.empty() ? 1.0 : weights[i]) * reference[i] * measured[i].transpose();
    ++used;
  }
  if (used < 2) return FailedPrecondition("wahba: need at least 2 non-zero vector pairs, got " + std::to_string(used));
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(b, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Vector3d sv = svd.singularValues();
  if (!(sv[1] > 1e-9 * sv[0]))
    return FailedPrecondition("wahba: the vectors span only one direction; the rotation about it is unobservable");
  const double d = (svd.matrixU().determinant() * svd.matrixV().determinant()) < 0 ? -1.0 : 1.0;
  const Eigen::Matrix3d r = svd.matrixU() * Eigen::Vector3d(1, 1, d).asDiagonal() * svd.matrixV().transpose();
  Eigen::Quaterniond q(r);
  q.normalize();
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  return q;
}

StatusOr<Eigen::Quaterniond> ThesisAverage(std::span<const Eigen::Vector3d> reference,
                                           std::span<const Eigen::Vector3d> measured) {
  if (reference.size() != measured.size()) return InvalidArgument("thesis: vector lists differ in length");
  Eigen::Vector4d sum = Eigen::Vector4d::Zero();
  int used = 0;
  for (std::size_t i = 0; i < measured.size(); ++i) {
    if (reference[i].norm() < 1e-12 || measured[i].norm() < 1e-12) continue;
    const Eigen::Vector3d m = measured[i].normalized();
    const Eigen::Vector3d r = reference[i].normalized();
    const Eigen::Vector3d axis = m.cross(r);
    const double s = axis.norm();
    const double angle = std::atan2(s, m.dot(r));
    Eigen::Vector3d u;
    if (s > 1e-12) {
      u = axis / s;
    } else {
      u = m.unitOrthogonal();  // parallel (angle 0) or antiparallel (angle π): any perpendicular axis
    }
    const Eigen::Quaterniond q(Eigen::AngleAxisd(angle, u));
    sum += q.coeffs();
    ++used;
  }
  if (used == 0 || sum.norm() < 1e-12) return FailedPrecondition("thesis: no usable vector pairs");
  Eigen::Quaterniond q;
  q.coeffs() = sum.normalized();
  return q;
}

double Excitation(std::span<const Eigen::Vector3d> v) {
  Eigen::Matrix3d s = Eigen::Matrix3d::Zero();
  int n = 0;
  for (const Eigen::Vector3d& x : v) {
    if (x.norm() < 1e-12) continue;
    const Eigen::Vector3d u = x.normalized();
    s += u * u.transpose();
    ++n;
  }
  if (n == 0) return 0.0;
  s /= n;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(s, Eigen::EigenvaluesOnly);
  return es.eigenvalues()[1];  // ascending: [0] smallest, [1] middle
}

double ResidualDeg(const Eigen::Quaterniond& q, std::span<const Eigen::Vector3d> reference,
                   std::span<const Eigen::Vector3d> measured) {
  double s = 0;
  int n = 0;
  for (std::size_t i = 0; i < measured.size() && i < reference.size(); ++i) {
    if (reference[i].norm() < 1e-12 || measured[i].norm() < 1e-12) continue;
    const Eigen::Vector3d a = q * measured[i];
    const double ang = std::atan2(a.cross(reference[i]).norm(), a.dot(reference[i]));
    s += ang * ang;
    ++n;
  }
  return n > 0 ? std::sqrt(s / n) * kRadToDeg : 0.0;
}

StatusOr<CalibrationResult> EstimateFromPairs(std::span<const Eigen::Vector3d> reference,
                                              std::span<const Eigen::Vector3d> measured,
                                              int buffer_frames, const CalibrationParams& params) {
  if (reference.size() != measured.size()) return InvalidArgument("calibration: vector lists differ in length");
  if (buffer_frames < 3) return InvalidArgument("calibration: a buffer needs at least 3 frames");
  const std::size_t nb = measured.size() / static_cast<std::size_t>(buffer_frames);
  if (nb == 0)
    return FailedPrecondition("too few good frames: " + std::to_string(measured.size()) + ", one " +
                              Fmt(params.buffer_s) + " s buffer needs " + std::to_string(buffer_frames));
  const std::size_t bf = static_cast<std::size_t>(buffer_frames);
  CalibrationResult res;
  if (params.estimator == Estimator::kThesis) {
    const auto r = reference.subspan(0, bf);
    const auto m = measured.subspan(0, bf);
    AMBULO_ASSIGN_OR_RETURN(res.q, ThesisAverage(r, m));
    res.residual_deg = ResidualDeg(res.q, r, m);
    res.frames_used = buffer_frames;
    res.buffers_used = 1;
    res.excitation = Excitation(m);
  } else {
    std::vector<Eigen::Quaterniond> qs;
    std::vector<double> excitation;
    std::vector<std::size_t> starts;
    double best_refused = 0;
    const std::size_t limit = params.max_buffers > 0 ? std::min<std::size_t>(nb, static_cast<std::size_t>(params.max_buffers)) : nb;
    for (std::size_t b = 0; b < limit; ++b) {
      const auto r = reference.subspan(b * bf, bf);
      const auto m = measured.subspan(b * bf, bf);
      const double e = Excitation(m);
      if (e < params.min_excitation) {
        ++res.buffers_refused;
        best_refused = std::max(best_refused, e);
        continue;
      }
      auto q = SolveWahba(r, m);
      if (!q.ok()) {
        ++res.buffers_refused;
        continue;
      }
      qs.push_back(*q);
      excitation.push_back(e);
      starts.push_back(b * bf);
    }
    if (qs.empty())
      return FailedPrecondition("the buffers do not excite two independent directions (best excitation " +
                                Fmt(best_refused) + " < " + Fmt(params.min_excitation) + " in " +
                                std::to_string(res.buffers_refused) +
                                " buffers): rotate the limb through different orientations");
    Eigen::Quaterniond avg = signal::AverageQuaternions(qs);
    // Drop buffers far from the consensus (more than 3× the median deviation and 2°), re-average.
    if (qs.size() >= 4) {
      std::vector<double> dev(qs.size());
      for (std::size_t i = 0; i < qs.size(); ++i) dev[i] = signal::AngleBetween(avg, qs[i]);
      std::vector<double> sorted = dev;
      std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() / 2), sorted.end());
      const double cut = std::max(3.0 * sorted[sorted.size() / 2], 2.0 / kRadToDeg);
      std::vector<Eigen::Quaterniond> keep;
      std::vector<double> keep_e;
      std::vector<std::size_t> keep_s;
      for (std::size_t i = 0; i < qs.size(); ++i) {
        if (dev[i] <= cut) {
          keep.push_back(qs[i]);
          keep_e.push_back(excitation[i]);
          keep_s.push_back(starts[i]);
        }
      }
      if (!keep.empty() && keep.size() < qs.size()) {
        qs = std::move(keep);
        excitation = std::move(keep_e);
        starts = std::move(keep_s);
        avg = signal::AverageQuaternions(qs);
      }
    }
    res.q = avg;
    res.buffers_used = static_cast<int>(qs.size());
    res.frames_used = res.buffers_used * buffer_frames;
    std::vector<Eigen::Vector3d> r_used, m_used;
    for (std::size_t s : starts) {
      r_used.insert(r_used.end(), reference.begin() + static_cast<std::ptrdiff_t>(s),
                    reference.begin() + static_cast<std::ptrdiff_t>(s + bf));
      m_used.insert(m_used.end(), measured.begin() + static_cast<std::ptrdiff_t>(s),
                    measured.begin() + static_cast<std::ptrdiff_t>(s + bf));
    }
    res.residual_deg = ResidualDeg(res.q, r_used, m_used);
    std::nth_element(excitation.begin(), excitation.begin() + static_cast<std::ptrdiff_t>(excitation.size() / 2), excitation.end());
    res.excitation = excitation[excitation.size() / 2];
  }
  if (res.q.w() < 0) res.q.coeffs() = -res.q.coeffs();
  res.angle_deg = signal::RotationAngle(res.q) * kRadToDeg;
  res.verdict = res.residual_deg > params.poor_fit_residual_deg ? "poor_fit" : "ok";
  return res;
}

StatusOr<CalibrationResult> Calibrate(const Session& session, std::string_view sensor_id,
                                      std::string_view joint, const CalibrationParams& params) {
  AMBULO_RETURN_IF_ERROR(CheckUnitQuaternion(params.mount, "mount quaternion"));
  AMBULO_RETURN_IF_ERROR(signal::ValidateSmoothingParams(params.smoothing));
  if (!(params.buffer_s > 0) || !(params.max_acc_mps2 > 0) || !(params.time_offset_step_s > 0) ||
      !(params.max_time_offset_s >= 0) || params.warmup_frames < 0 || !(params.max_gap_factor >= 1))
    return InvalidArgument("calibration: bad parameters (buffer, bound, offset step/range, warm-up or gap factor)");
  const ImuStream* imu = session.FindImu(sensor_id);
  if (imu == nullptr) {
    std::string have;
    for (const ImuStream& s : session.imus) have += (have.empty() ? "" : ", ") + s.sensor_id;
    return InvalidArgument("unknown sensor '" + std::string(sensor_id) + "' (session has: " + have + ")");
  }
  if (imu->num_frames() < 2) return FailedPrecondition("imu '" + imu->sensor_id + "' has fewer than 2 frames");
  if (!IsKinectJoint(joint)) return InvalidArgument("unknown joint '" + std::string(joint) + "' (Kinect v2 names, e.g. WristRight)");
  const bool right = EndsWith(joint, "Right");
  const bool wrist = params.wrist_rules.value_or(joint.starts_with("Wrist") || joint.starts_with("Hand"));
  const std::string thumb = right ? "ThumbRight" : "ThumbLeft";
  const std::string hand = right ? "HandRight" : "HandLeft";

  std::vector<CameraFrame> frames;
  std::map<double, bool> thumb_tracked, hand_open;
  for (const SkeletonSample& s : session.skeleton) {
    if (s.joint == joint) {
      CameraFrame f;
      f.t = s.t;
      f.p = Eigen::Vector3d(s.position_m[0], s.position_m[1], s.position_m[2]);
      f.q = Eigen::Quaterniond(s.orientation[0], s.orientation[1], s.orientation[2], s.orientation[3]);
      AMBULO_RETURN_IF_ERROR(CheckUnitQuaternion(f.q, "skeleton.csv: " + std::string(joint) + " at t=" + Fmt(s.t)));
      f.q.normalize();
      f.tracked = s.tracking == TrackingState::kTracked;
      frames.push_back(f);
    }
    if (wrist) {
      if (s.joint == thumb) thumb_tracked[s.t] = s.tracking == TrackingState::kTracked;
      if (s.joint == hand) hand_open[s.t] = s.hand_state == HandState::kOpen && s.tracking == TrackingState::kTracked;
    }
  }
  if (frames.empty()) return NotFound("joint '" + std::string(joint) + "' does not appear in skeleton.csv");
  std::stable_sort(frames.begin(), frames.end(), [](const CameraFrame& a, const CameraFrame& b) { return a.t < b.t; });
  int tracked = 0;
  for (CameraFrame& f : frames) {
    if (!f.tracked) continue;
    ++tracked;
    f.usable = true;
    if (wrist) {
      const auto it = thumb_tracked.find(f.t);
      const auto ih = hand_open.find(f.t);
      f.usable = it != thumb_tracked.end() && it->second && ih != hand_open.end() && ih->second;
    }
  }
  if (tracked == 0) return FailedPrecondition("joint '" + std::string(joint) + "' is never tracked in skeleton.csv");
  const double off_lo = params.time_offset_s.value_or(params.estimator == Estimator::kWahba ? -params.max_time_offset_s : 0.0);
  const double off_hi = params.time_offset_s.value_or(params.estimator == Estimator::kWahba ? params.max_time_offset_s : 0.0);
  if (frames.back().t + off_hi < imu->t.front() || frames.front().t + off_lo > imu->t.back())
    return FailedPrecondition("camera (t " + Fmt(frames.front().t) + ".." + Fmt(frames.back().t) + " s) and imu '" +
                              imu->sensor_id + "' (t " + Fmt(imu->t.front()) + ".." + Fmt(imu->t.back()) +
                              " s) do not overlap in time");

  std::vector<double> tt;
  for (const CameraFrame& f : frames) tt.push_back(f.t);
  const double cam_dt = signal::MedianInterval(tt);
  if (!(cam_dt > 0)) return FailedPrecondition("skeleton.csv: timestamps of '" + std::string(joint) + "' do not advance");
  const Eigen::Vector3d up = Eigen::Vector3d(session.meta.camera_up[0], session.meta.camera_up[1], session.meta.camera_up[2]);
  if (!(up.norm() > 0)) return InvalidArgument("session.json: camera.up is zero");
  const Eigen::Vector3d g_up = params.gravity_mps2 * up.normalized();

  // Tracked runs -> camera-side quantities.
  CalibrationResult res;
  res.camera_frames = static_cast<int>(frames.size());
  std::vector<Run> runs;
  std::size_t i0 = 0;
  while (i0 < frames.size()) {
    if (!frames[i0].tracked) { ++res.rejected_tracking; ++i0; continue; }
    std::size_t i1 = i0 + 1;
    while (i1 < frames.size() && frames[i1].tracked && frames[i1].t - frames[i1 - 1].t <= params.max_gap_factor * cam_dt &&
           frames[i1].t > frames[i1 - 1].t)
      ++i1;
    const std::size_t n = i1 - i0;
    if (n < static_cast<std::size_t>(params.warmup_frames) + 3) {
      res.rejected_tracking += static_cast<int>(n);
      i0 = i1;
      continue;
    }
    Run run;
    std::vector<double> c(n);
    std::vector<Eigen::Quaterniond> q(n);
    run.t.resize(n);
    for (std::size_t k = 0; k < n; ++k) {
      run.t[k] = frames[i0 + k].t;
      q[k] = frames[i0 + k].q;
    }
    std::vector<Eigen::Vector3d> acc(n);
    for (int ax = 0; ax < 3; ++ax) {
      for (std::size_t k = 0; k < n; ++k) c[k] = frames[i0 + k].p[ax];
      AMBULO_ASSIGN_OR_RETURN(std::vector<double> s, signal::Smooth(run.t, c, params.smoothing));
      const std::vector<double> a = signal::SecondDerivative(run.t, s);
      for (std::size_t k = 0; k < n; ++k) acc[k][ax] = a[k];
    }
    AMBULO_ASSIGN_OR_RETURN(std::vector<Eigen::Quaterniond> qs, signal::SmoothQuaternions(run.t, q, params.smoothing));
    const std::vector<Eigen::Vector3d> w = signal::BodyRates(run.t, qs);
    run.r.resize(n);
    run.cam_rate.resize(n);
    run.good.resize(n);
    run.sensor_to_cam.resize(n);
    for (std::size_t k = 0; k < n; ++k) {
      const Eigen::Quaterniond sensor_to_cam = qs[k] * params.mount;
      run.sensor_to_cam[k] = sensor_to_cam;
      run.r[k] = sensor_to_cam.conjugate() * (acc[k] + g_up);
      run.cam_rate[k] = w[k].norm();
      run.good[k] = frames[i0 + k].usable && k >= static_cast<std::size_t>(params.warmup_frames) ? 1 : 0;
      if (!run.good[k]) ++res.rejected_tracking;
    }
    runs.push_back(std::move(run));
    i0 = i1;
  }
  if (runs.empty())
    return FailedPrecondition("too few good frames: joint '" + std::string(joint) + "' is never tracked for " +
                              std::to_string(params.warmup_frames + 3) + " consecutive frames");

  const ImuWindows windows(*imu);
  const double half = cam_dt;
  double offset = 0.0;
  if (params.time_offset_s) {
    offset = *params.time_offset_s;
  } else if (params.estimator == Estimator::kWahba && params.max_time_offset_s > 0) {
    // Coarse grid, then the fine step around the best coarse candidate.
    const double coarse = std::max(params.time_offset_step_s, std::min(0.02, cam_dt / 2));
    double best = std::nan(""), best_off = 0.0;
    auto scan = [&](double lo, double hi, double step) -> Status {
      for (double o = lo; o <= hi + 1e-12; o += step) {
        AMBULO_ASSIGN_OR_RETURN(Measured m, MeasureAt(runs, windows, o, half, params.smoothing));
        const double s = OffsetScore(runs, m);
        if (std::isfinite(s) && (!std::isfinite(best) || s > best)) { best = s; best_off = o; }
      }
      return Status::Ok();
    };
    AMBULO_RETURN_IF_ERROR(scan(-params.max_time_offset_s, params.max_time_offset_s, coarse));
    if (std::isfinite(best)) {
      const double c0 = best_off;
      AMBULO_RETURN_IF_ERROR(scan(std::max(-params.max_time_offset_s, c0 - coarse),
                                  std::min(params.max_time_offset_s, c0 + coarse), params.time_offset_step_s));
      offset = best_off;
      res.offset_score = best;
    }
  }
  res.time_offset_s = offset;
  AMBULO_ASSIGN_OR_RETURN(Measured meas, MeasureAt(runs, windows, offset, half, params.smoothing));
  std::vector<Eigen::Vector3d> ref, mea;
  bool any_covered = false;
  for (std::size_t k = 0; k < runs.size(); ++k) {
    for (std::size_t i = 0; i < runs[k].t.size(); ++i) {
      if (meas.covered[k][i]) any_covered = true;
      if (!runs[k].good[i]) continue;
      if (!meas.covered[k][i]) { ++res.rejected_no_imu; continue; }
      if (runs[k].r[i].norm() >= params.max_acc_mps2 || meas.m[k][i].norm() >= params.max_acc_mps2) {
        ++res.rejected_acc;
        continue;
      }
      ref.push_back(runs[k].r[i]);
      mea.push_back(meas.m[k][i]);
    }
  }
  if (!any_covered)
    return FailedPrecondition("camera and imu '" + imu->sensor_id + "' do not overlap in time (offset " + Fmt(offset) + " s)");
  const int buffer_frames = std::max(3, static_cast<int>(std::lround(params.buffer_s / cam_dt)));
  auto est = EstimateFromPairs(ref, mea, buffer_frames, params);
  if (!est.ok()) {
    if (est.status().code() == StatusCode::kFailedPrecondition && ref.size() < static_cast<std::size_t>(buffer_frames))
      return FailedPrecondition(est.status().message() + " (camera frames " + std::to_string(res.camera_frames) +
                                ", rejected: tracking/hand/warm-up " + std::to_string(res.rejected_tracking) +
                                ", no imu " + std::to_string(res.rejected_no_imu) + ", |a| >= " +
                                Fmt(params.max_acc_mps2) + " m/s² " + std::to_string(res.rejected_acc) + ")");
    return est.status();
  }
  CalibrationResult out = *est;
  for (int pass = 0; pass < params.refine_passes && params.estimator == Estimator::kWahba; ++pass) {
    AMBULO_ASSIGN_OR_RETURN(auto mc, MeasureInCameraFrame(runs, windows, offset, half, params.smoothing, out.q));
    std::vector<Eigen::Vector3d> r2, m2;
    for (std::size_t k = 0; k < runs.size(); ++k) {
      for (std::size_t i = 0; i < runs[k].t.size(); ++i) {
        if (!runs[k].good[i] || !meas.covered[k][i]) continue;
        if (runs[k].r[i].norm() >= params.max_acc_mps2 || mc[k][i].norm() >= params.max_acc_mps2) continue;
        r2.push_back(runs[k].r[i]);
        m2.push_back(mc[k][i]);
      }
    }
    auto refined = EstimateFromPairs(r2, m2, buffer_frames, params);
    if (!refined.ok()) break;
    const Eigen::Quaterniond q = (refined->q * out.q).normalized();
    out = *refined;
    out.q = q.w() < 0 ? Eigen::Quaterniond(-q.coeffs()) : q;
    out.angle_deg = signal::RotationAngle(out.q) * kRadToDeg;
  }
  out.time_offset_s = res.time_offset_s;
  out.offset_score = res.offset_score;
  out.camera_frames = res.camera_frames;
  out.rejected_tracking = res.rejected_tracking;
  out.rejected_no_imu = res.rejected_no_imu;
  out.rejected_acc = res.rejected_acc;
  return out;
}

StatusOr<ImuStream> Rectify(const ImuStream& imu, const Eigen::Quaterniond& q_in) {
  AMBULO_RETURN_IF_ERROR(CheckUnitQuaternion(q_in, "calibration quaternion"));
  const Eigen::Quaterniond q = q_in.normalized();
  const Eigen::Matrix3d r = q.toRotationMatrix();
  ImuStream out = imu;
  const int mag = imu.layout.mag_offset();
  const int quat = imu.layout.quat_offset();
  for (std::size_t i = 0; i < out.num_frames(); ++i) {
    float* f = out.frame(i);
    auto rotate = [&](int o) {
      const Eigen::Vector3d v = r * Eigen::Vector3d(f[o], f[o + 1], f[o + 2]);
      for (int k = 0; k < 3; ++k) f[o + k] = static_cast<float>(v[k]);
    };
    rotate(ImuLayout::kAcc);
    rotate(ImuLayout::kGyro);
    if (mag >= 0) rotate(mag);
    if (quat >= 0) {
      Eigen::Quaterniond d(f[quat], f[quat + 1], f[quat + 2], f[quat + 3]);
      d = (d * q.conjugate()).normalized();
      f[quat] = static_cast<float>(d.w());
      f[quat + 1] = static_cast<float>(d.x());
      f[quat + 2] = static_cast<float>(d.y());
      f[quat + 3] = static_cast<float>(d.z());
    }
  }
  return out;
}

}  // namespace ambulo::motion::calibration

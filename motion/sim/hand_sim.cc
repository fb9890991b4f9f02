#include "motion/sim/hand_sim.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <string>

#include <Eigen/Geometry>

#include "motion/orientation/quaternion.h"
#include "motion/sim/simulator.h"

namespace ambulo::motion::sim {
namespace {

using Eigen::Vector3d;
constexpr double kPi = std::numbers::pi;

// Platform-independent random numbers from mt19937_64 (the standard distributions are not).
class Rng {
 public:
  explicit Rng(std::uint64_t seed) : g_(seed) {}
  double Uniform() { return static_cast<double>(g_() >> 11) * 0x1.0p-53; }
  double Uniform(double a, double b) { return a + (b - a) * Uniform(); }
  double Normal() {
    double u = Uniform();
    while (u <= 0.0) u = Uniform();
    return std::sqrt(-2.0 * std::log(u)) * std::cos(2 * kPi * Uniform());
  }
  Vector3d Normal3() { return {Normal(), Normal(), Normal()}; }
  Vector3d UnitVector() {
    Vector3d v = Normal3();
    while (v.norm() < 1e-6) v = Normal3();
    return v.normalized();
  }

 private:
  std::mt19937_64 g_;
};

double MinJerk(double tau) {
  if (tau <= 0) return 0.0;
  if (tau >= 1) return 1.0;
  return tau * tau * tau * (10 - 15 * tau + 6 * tau * tau);
}

// One minimum-jerk stroke: displacement, a sideways bow (zero at both ends) and a wrist rotation
// increment (rotation vector), all following the same profile.
struct Stroke {
  double t0 = 0.0, duration = 1.0;
  Vector3d displacement = Vector3d::Zero();
  Vector3d bow = Vector3d::Zero();
  Vector3d rotation = Vector3d::Zero();
};

class Script {
 public:
  Script(Vector3d start, Rng* rng, double wobble_m, double wrist_rad)
      : start_(start), cursor_(start), rng_(rng), wobble_m_(wobble_m), wrist_rad_(wrist_rad) {}

  double time() const { return time_; }
  const Vector3d& cursor() const { return cursor_; }
  void Wait(double s) { time_ += s; }
  // A stroke to `to` lasting `d` s starting now; the clock then advances by `advance`.
  void StrokeTo(const Vector3d& to, double d, double advance, bool trace, const Vector3d& up) {
    Stroke s;
    s.t0 = time_;
    s.duration = d;
    s.displacement = to - cursor_;
    if (trace && s.displacement.norm() > 1e-9) {
      const Vector3d side = up.cross(s.displacement).normalized();
      s.bow = side * rng_->Uniform(-wobble_m_, wobble_m_);
      const Vector3d target = wrist_rad_ * Vector3d(rng_->Uniform(-1, 1), rng_->Uniform(-1, 1),
                                                    rng_->Uniform(-1, 1));
      s.rotation = target - rotation_target_;
      rotation_target_ = target;
    }
    strokes_.push_back(s);
    cursor_ = to;
    time_ += advance;
  }
  // Position (tracker frame) and wrist rotation vector at t.
  void Eval(double t, Vector3d& p, Vector3d& rv) const {
    p = start_;
    rv.setZero();
    for (const Stroke& s : strokes_) {
      if (t <= s.t0) break;  // strokes are in start order
      const double m = MinJerk((t - s.t0) / s.duration);
      p += s.displacement * m + s.bow * std::sin(kPi * m);
      rv += s.rotation * m;
    }
  }

 private:
  Vector3d start_, cursor_;
  Rng* rng_;
  double wobble_m_, wrist_rad_;
  double time_ = 0.0;
  Vector3d rotation_target_ = Vector3d::Zero();
  std::vector<Stroke> strokes_;
};

std::vector<Vector3d> Shape(DrawShape shape, double side, double height, const Vector3d& up) {
  const Vector3d e1 = Vector3d::UnitX(), e2 = up.cross(e1).normalized();
  const Vector3d c = height * up;
  std::vector<Vector3d> out;
  if (shape == DrawShape::kSquare) {
    const double h = 0.5 * side;
    out = {c + h * e1 + h * e2, c - h * e1 + h * e2, c - h * e1 - h * e2, c + h * e1 - h * e2};
  } else {
    const double r = side / std::sqrt(3.0);
    for (int k = 0; k < 3; ++k) {
      const double a = kPi / 2 + k * 2 * kPi / 3;
      out.push_back(c + r * (std::cos(a) * e1 + std::sin(a) * e2));
    }
  }
  return out;
}

void Draw(Script& s, const std::vector<Vector3d>& corners, int reps, bool fast,
          const Vector3d& up) {
  const double stroke = fast ? 0.35 : 0.9;
  const double overlap = fast ? 0.35 : 0.0;
  const double pause = fast ? 0.0 : 0.3;
  const std::size_t k = corners.size();
  for (int r = 0; r < reps; ++r) {
    for (std::size_t i = 1; i <= k; ++i) {
      s.StrokeTo(corners[i % k], stroke, stroke * (1 - overlap) + pause, true, up);
    }
  }
  s.Wait(stroke * overlap);
}

void Taps(Script& s, const Vector3d& up) {
  for (int i = 0; i < 3; ++i) {
    const Vector3d base = s.cursor();
    s.StrokeTo(base + 0.08 * up, 0.25, 0.25, false, up);
    s.StrokeTo(base, 0.12, 0.12 + 0.45, false, up);
  }
}

}  // namespace

std::string_view DrawShapeName(DrawShape s) {
  return s == DrawShape::kSquare ? "square" : "triangle";
}

StatusOr<HandSimulation> SimulateHandSession(const HandSimParams& p) {
  if (!(p.imu_rate_hz >= 20 && p.imu_rate_hz <= 2000)) {
    return InvalidArgument("hand sim: imu_rate_hz must be in [20, 2000]");
  }
  if (!(p.tracker_min_rate_hz > 0 && p.tracker_max_rate_hz >= p.tracker_min_rate_hz)) {
    return InvalidArgument("hand sim: need 0 < tracker_min_rate_hz <= tracker_max_rate_hz");
  }
  if (!(p.blocked_fraction >= 0 && p.blocked_fraction <= 0.95)) {
    return InvalidArgument("hand sim: blocked_fraction must be in [0, 0.95]");
  }
  if (p.repetitions < 1 || p.repetitions > 100 || !(p.side_m > 0.01 && p.side_m < 1.0)) {
    return InvalidArgument("hand sim: repetitions in [1, 100], side_m in (0.01, 1)");
  }
  if (!(p.block_min_s > 0 && p.block_max_s >= p.block_min_s)) {
    return InvalidArgument("hand sim: need 0 < block_min_s <= block_max_s");
  }
  const Vector3d up = Vector3d::UnitY();
  Rng script_rng(p.seed * 1000003 + 1), imu_rng(p.seed * 1000003 + 2),
      tracker_rng(p.seed * 1000003 + 3), glitch_rng(p.seed * 1000003 + 4),
      block_rng(p.seed * 1000003 + 5), setup_rng(p.seed * 1000003 + 6);

  HandSimulation out;
  out.training_pattern = Shape(DrawShape::kSquare, p.side_m, p.box_height_m, up);
  out.pattern = Shape(p.shape, p.side_m, p.box_height_m, up);
  out.clock_offset_s = std::isfinite(p.clock_offset_s) ? p.clock_offset_s
                                                       : setup_rng.Uniform(-4.0, 0.5);
  // Mounting: an arbitrary rotation of the IMU on the wrist (sensor -> hand).
  const Eigen::Quaterniond mount =
      orientation::QuatFromRotationVector(setup_rng.UnitVector() * setup_rng.Uniform(0, kPi));

  Script s(out.training_pattern[0], &script_rng, p.trace_wobble_m,
           p.wrist_rotation_deg * kPi / 180.0);
  std::vector<Label> labels;
  s.Wait(2.5);
  double t0 = s.time();
  Taps(s, up);
  labels.push_back({t0, s.time(), "sync_taps", ""});
  s.Wait(1.0);
  out.training_start_s = s.time();
  Draw(s, out.training_pattern, 3, false, up);
  out.training_end_s = s.time();
  labels.push_back({out.training_start_s, out.training_end_s, "training", ""});
  s.Wait(1.0);
  s.StrokeTo(out.pattern[0], 0.8, 0.8 + 0.7, false, up);
  out.task_start_s = s.time();
  Draw(s, out.pattern, p.repetitions, p.fast, up);
  out.task_end_s = s.time();
  labels.push_back({out.task_start_s, out.task_end_s,
                    "draw_" + std::string(DrawShapeName(p.shape)) + (p.fast ? "_fast" : ""), ""});
  s.Wait(1.0);
  s.StrokeTo(out.training_pattern[0], 0.8, 0.8 + 0.5, false, up);
  t0 = s.time();
  Taps(s, up);
  labels.push_back({t0, s.time(), "sync_taps", ""});
  s.Wait(2.5);
  const double duration = s.time();

  auto pose = [&](double t, Vector3d& pos, Eigen::Quaterniond& q) {
    Vector3d rv;
    s.Eval(t, pos, rv);
    q = orientation::QuatFromRotationVector(rv) * mount;  // sensor -> tracker frame
  };

  // IMU.
  ImuStream imu;
  imu.sensor_id = "wrist";
  imu.location = "right_wrist";
  imu.rate_hz = p.imu_rate_hz;
  const Vector3d acc_bias = imu_rng.Normal3() * p.acc_bias_mps2;
  const Vector3d gyro_bias = imu_rng.Normal3() * p.gyro_bias_rps;
  const std::size_t n = static_cast<std::size_t>(duration * p.imu_rate_hz) + 1;
  const double h = 1e-4;
  imu.t.reserve(n);
  imu.data.reserve(n * 6);
  out.truth_m.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) / p.imu_rate_hz;
    Vector3d pa, pb, pc;
    Eigen::Quaterniond qa, qb, qc;
    pose(t - h, pa, qa);
    pose(t, pb, qb);
    pose(t + h, pc, qc);
    const Vector3d acc = (pa - 2.0 * pb + pc) / (h * h);
    const Vector3d f = qb.conjugate() * (acc + kStandardGravity * up);
    const Vector3d w = orientation::RotationVectorFromQuat(qa.conjugate() * qc) / (2.0 * h);
    imu.t.push_back(t);
    for (int k = 0; k < 3; ++k) {
      imu.data.push_back(static_cast<float>(f(k) + acc_bias(k) + p.acc_noise_mps2 * imu_rng.Normal()));
    }
    for (int k = 0; k < 3; ++k) {
      imu.data.push_back(static_cast<float>(w(k) + gyro_bias(k) + p.gyro_noise_rps * imu_rng.Normal()));
    }
    out.truth_m.push_back(pb);
  }

  // Blocking intervals (true time) inside the task.
  std::vector<std::pair<double, double>> blocks;
  const double task = out.task_end_s - out.task_start_s;
  const double target = p.blocked_fraction * task;
  if (target > 0) {
    std::vector<double> lengths;
    double sum = 0;
    while (sum < target) {
      const double l = std::min(block_rng.Uniform(p.block_min_s, p.block_max_s), target - sum);
      lengths.push_back(l);
      sum += l;
    }
    // Free time split at random into len+1 gaps.
    std::vector<double> cuts;
    for (std::size_t i = 0; i < lengths.size(); ++i) cuts.push_back(block_rng.Uniform());
    std::sort(cuts.begin(), cuts.end());
    const double free_time = task - target;
    double prev_cut = 0.0, cursor = out.task_start_s;
    for (std::size_t i = 0; i < lengths.size(); ++i) {
      cursor += (cuts[i] - prev_cut) * free_time;
      prev_cut = cuts[i];
      blocks.emplace_back(cursor, cursor + lengths[i]);
      cursor += lengths[i];
    }
  }
  out.blocked_fraction = task > 0 ? target / task : 0.0;

  // Tracker frames.
  const double phase1 = tracker_rng.Uniform(0, 2 * kPi), phase2 = tracker_rng.Uniform(0, 2 * kPi);
  double tt = tracker_rng.Uniform(0.3, 0.8);
  const double t_end = duration - tracker_rng.Uniform(0.3, 0.8);
  double next_glitch = out.task_start_s > 0 ? tt + (-std::log(1.0 - glitch_rng.Uniform()) /
                                                     std::max(p.glitch_rate_hz, 1e-9))
                                            : 0.0;
  int glitch_left = 0;
  Vector3d glitch_offset = Vector3d::Zero();
  float glitch_conf = 0.0f;
  std::size_t bi = 0;
  while (tt <= t_end) {
    Vector3d pos;
    Eigen::Quaterniond q;
    pose(tt, pos, q);
    const double c = 0.8 + 0.2 * (0.6 * std::sin(2 * kPi * 0.13 * tt + phase1) +
                                  0.4 * std::sin(2 * kPi * 0.41 * tt + phase2));
    HandSample hs;
    hs.t = tt - out.clock_offset_s;
    Vector3d meas = pos + tracker_rng.Normal3() * (p.tracker_jitter_m / c);
    float conf = static_cast<float>(c);
    if (p.glitch_rate_hz > 0 && tt >= next_glitch && glitch_left == 0) {
      glitch_left = 1 + static_cast<int>(glitch_rng.Uniform() * 4);
      glitch_offset = glitch_rng.UnitVector() * p.glitch_size_m * glitch_rng.Uniform(0.5, 1.5);
      glitch_conf = static_cast<float>(glitch_rng.Uniform(0.05, 0.3));
      next_glitch = tt + (-std::log(1.0 - glitch_rng.Uniform()) / p.glitch_rate_hz);
    }
    if (glitch_left > 0) {
      meas += glitch_offset;
      conf = glitch_conf;
      --glitch_left;
    }
    while (bi < blocks.size() && blocks[bi].second < tt) ++bi;
    if (bi < blocks.size() && tt >= blocks[bi].first && tt <= blocks[bi].second) {
      meas.setZero();
      conf = 0.0f;
    }
    hs.position_m = {static_cast<float>(meas.x()), static_cast<float>(meas.y()),
                     static_cast<float>(meas.z())};
    hs.confidence = conf;
    out.session.hand.push_back(hs);
    tt += 1.0 / tracker_rng.Uniform(p.tracker_min_rate_hz, p.tracker_max_rate_hz);
  }

  SessionMeta& m = out.session.meta;
  m.session_id = DerivedUuid(p.seed, 0x4c454150ULL + static_cast<std::uint64_t>(p.shape) * 2 +
                                         (p.fast ? 1 : 0));
  m.patient_id = "P0001";
  m.device_id = "LEAPBOX1";
  m.start_time = "2026-12-01T10:00:00Z";
  m.start_time_unix_us = 1796119200000000LL;
  m.timezone = "UTC";
  m.sensors.push_back({imu.sensor_id, imu.location, imu.rate_hz, "imu/wrist.csv"});
  m.has_hand_tracker = true;
  m.hand_tracker_up = {0, 1, 0};
  out.session.imus.push_back(std::move(imu));
  out.session.labels = std::move(labels);
  return out;
}

}  // namespace ambulo::motion::sim

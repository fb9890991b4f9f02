// `ambulo eval ...` commands of the calibration area (docs/evaluation-calibration.md).
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <map>
#include <memory>
#include <numbers>
#include <random>
#include <sstream>

#include <nlohmann/json.hpp>

#include "clients/calibration/commands_internal.h"
#include "clients/calibration/data_io.h"
#include "clients/calibration/virtual_session.h"
#include "motion/calibration/calibration.h"
#include "motion/mocap/virtual_imu.h"
#include "motion/signal/rotation.h"

namespace ambulo::cli::calibration {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
constexpr double kDeg = std::numbers::pi / 180.0;

double Quantile(std::vector<double> v, double p) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const double pos = p * static_cast<double>(v.size() - 1);
  const auto i = static_cast<std::size_t>(std::floor(pos));
  const std::size_t j = std::min(i + 1, v.size() - 1);
  return v[i] + (pos - static_cast<double>(i)) * (v[j] - v[i]);
}

std::string F(double v, int digits = 3) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(digits) << v;
  return s.str();
}

bool Selected(const std::string& name, const std::string& filter) {
  if (filter.empty()) return true;
  std::stringstream ss(filter);
  std::string item;
  while (std::getline(ss, item, ','))
    if (name.find(item) != std::string::npos) return true;
  return false;
}

Eigen::Quaterniond RandomRotation(std::mt19937_64& rng, double min_deg, double max_deg) {
  std::normal_distribution<double> n01(0.0, 1.0);
  std::uniform_real_distribution<double> u(min_deg, max_deg);
  Eigen::Vector3d axis(n01(rng), n01(rng), n01(rng));
  axis.normalize();
  return Eigen::Quaterniond(Eigen::AngleAxisd(u(rng) * kDeg, axis));
}

// ---------------------------------------------------------------- (a) virtual vs real IMU

struct Method {
  std::string label;
  motion::signal::SmoothingParams params;
  double piece_s = 0.0;  // > 0: smooth pieces of this length separately (thesis LOWESS on short records)
};

struct Accum {
  double acc_se = 0, gyro_se = 0;
  std::size_t n = 0;
  std::vector<double> va, ma, vg, mg;  // components, for the correlation
};

double Pearson(const std::vector<double>& a, const std::vector<double>& b) {
  const double n = static_cast<double>(a.size());
  if (a.size() < 3) return std::nan("");
  double ma = 0, mb = 0;
  for (std::size_t i = 0; i < a.size(); ++i) { ma += a[i]; mb += b[i]; }
  ma /= n;
  mb /= n;
  double sab = 0, saa = 0, sbb = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    sab += (a[i] - ma) * (b[i] - mb);
    saa += (a[i] - ma) * (a[i] - ma);
    sbb += (b[i] - mb) * (b[i] - mb);
  }
  return sab / std::sqrt(saa * sbb);
}

void RunVirtualBroad(const std::string& dir, const std::string& trials, double short_s, int edge) {
  const std::vector<Method> methods = {
      {"none", {.method = motion::signal::SmoothingMethod::kNone}},
      {"lowess 0.1 s", {.method = motion::signal::SmoothingMethod::kLowess, .span_s = 0.1}},
      {"lowess 0.2 s", {.method = motion::signal::SmoothingMethod::kLowess, .span_s = 0.2}},
      {"savgol 0.2 s o3", {.method = motion::signal::SmoothingMethod::kSavitzkyGolay, .span_s = 0.2, .savgol_order = 3}},
      {"butterworth 8 Hz", {.method = motion::signal::SmoothingMethod::kButterworth, .cutoff_hz = 8.0, .butter_order = 4}},
      {"holt 0.35/0.53", {.method = motion::signal::SmoothingMethod::kHolt}},
      {"lowess-thesis 0.02 whole", {.method = motion::signal::SmoothingMethod::kLowessThesis, .lowess_fraction = 0.02}},
      {"lowess-thesis 0.02 short", {.method = motion::signal::SmoothingMethod::kLowessThesis, .lowess_fraction = 0.02}, short_s},
  };
  std::map<std::string, std::vector<double>> sum_acc_rmse, sum_acc_r, sum_gyro_rmse, sum_gyro_r;
  std::cout << "| trial | smoothing | acc RMSE m/s² | acc r | gyro RMSE rad/s | gyro r |\n|---|---|---|---|---|---|\n";
  json out = json::array();
  for (const fs::path& file : BroadTrialFiles(dir)) {
    if (!Selected(file.filename().string(), trials)) continue;
    auto tr = ReadBroad(file);
    if (!tr.ok()) Fail(tr.status());
    std::cerr << "trial " << tr->name << ": " << tr->t.size() << " samples\n";
    // Contiguous runs of valid optical poses.
    std::vector<std::pair<std::size_t, std::size_t>> runs;
    for (std::size_t i = 0; i < tr->t.size();) {
      if (!tr->pose_valid[i]) { ++i; continue; }
      std::size_t j = i;
      while (j < tr->t.size() && tr->pose_valid[j]) ++j;
      if (j - i > static_cast<std::size_t>(4 * edge)) runs.emplace_back(i, j);
      i = j;
    }
    for (const Method& m : methods) {
      Accum acc;
      std::vector<std::pair<std::size_t, std::size_t>> pieces;
      for (auto [b, e] : runs) {
        if (m.piece_s <= 0) { pieces.emplace_back(b, e); continue; }
        const auto len = static_cast<std::size_t>(m.piece_s * kBroadRateHz);
        for (std::size_t s = b; s < e; s += len) {
          const std::size_t f = std::min(e, s + len);
          if (f - s > static_cast<std::size_t>(4 * edge)) pieces.emplace_back(s, f);
        }
      }
      for (auto [b, e] : pieces) {
        motion::mocap::VirtualImuParams p;
        p.position_smoothing = m.params;
        p.orientation_smoothing = m.params;
        p.up = Eigen::Vector3d::UnitZ();
        const auto n = static_cast<std::ptrdiff_t>(e - b);
        auto v = motion::mocap::VirtualImuFromPoses(
            std::span(tr->t).subspan(b, e - b), std::span(tr->pos_m).subspan(b, e - b),
            std::span(tr->q).subspan(b, e - b), p);
        if (!v.ok()) Fail(v.status());
        for (std::ptrdiff_t k = edge; k < n - edge; ++k) {
          const std::size_t i = b + static_cast<std::size_t>(k);
          if (!tr->movement[i]) continue;
          const Eigen::Vector3d& va = v->acc[static_cast<std::size_t>(k)];
          const Eigen::Vector3d& vg = v->gyro[static_cast<std::size_t>(k)];
          acc.acc_se += (va - tr->acc[i]).squaredNorm();
          acc.gyro_se += (vg - tr->gyro[i]).squaredNorm();
          ++acc.n;
          for (int c = 0; c < 3; ++c) {
            acc.va.push_back(va[c]);
            acc.ma.push_back(tr->acc[i][c]);
            acc.vg.push_back(vg[c]);
            acc.mg.push_back(tr->gyro[i][c]);
          }
        }
      }
      const double nn = static_cast<double>(std::max<std::size_t>(acc.n, 1));
      const double ar = std::sqrt(acc.acc_se / nn), gr = std::sqrt(acc.gyro_se / nn);
      const double ac = Pearson(acc.va, acc.ma), gc = Pearson(acc.vg, acc.mg);
      sum_acc_rmse[m.label].push_back(ar);
      sum_acc_r[m.label].push_back(ac);
      sum_gyro_rmse[m.label].push_back(gr);
      sum_gyro_r[m.label].push_back(gc);
      std::cout << "| " << tr->name << " | " << m.label << " | " << F(ar) << " | " << F(ac) << " | " << F(gr)
                << " | " << F(gc) << " |\n";
      out.push_back({{"trial", tr->name}, {"method", m.label}, {"acc_rmse", ar}, {"acc_r", ac},
                     {"gyro_rmse", gr}, {"gyro_r", gc}, {"samples", acc.n}});
    }
  }
  std::cout << "\n| smoothing | median acc RMSE | median acc r | median gyro RMSE | median gyro r |\n|---|---|---|---|---|\n";
  for (const Method& m : methods)
    std::cout << "| " << m.label << " | " << F(Quantile(sum_acc_rmse[m.label], 0.5)) << " | "
              << F(Quantile(sum_acc_r[m.label], 0.5)) << " | " << F(Quantile(sum_gyro_rmse[m.label], 0.5)) << " | "
              << F(Quantile(sum_gyro_r[m.label], 0.5)) << " |\n";
  std::cerr << out.dump() << "\n";
}

// ---------------------------------------------------------------- (b) calibration on BROAD

struct CalibArgs {
  std::string dir, trials;
  int rotations = 5;
  double jitter_m = 0.004, jitter_deg = 2.0, camera_rate = 30.0, window_s = 0.0, min_deg = 10, max_deg = 90;
  double holt_alpha = 0.35, holt_beta = 0.53;
  double time_offset_s = 0.0;  // added to the IMU clock (IMU time = camera time + offset)
  std::uint64_t seed = 1;
};

struct Tally {
  std::vector<double> err;
  int failed = 0;
  std::map<std::string, int> reasons;
};

void Record(Tally& t, const motion::StatusOr<motion::calibration::CalibrationResult>& r, const Eigen::Quaterniond& truth) {
  if (!r.ok()) {
    ++t.failed;
    ++t.reasons[motion::StatusCodeName(r.status().code())];
    return;
  }
  t.err.push_back(motion::signal::AngleBetween(r->q, truth) / kDeg);
}

std::string Summary(const Tally& t) {
  std::string s = "| " + std::to_string(t.err.size()) + " | " + F(Quantile(t.err, 0.5), 2) + " | " +
                  F(Quantile(t.err, 0.9), 2) + " | " + F(t.err.empty() ? std::nan("") : *std::max_element(t.err.begin(), t.err.end()), 2) +
                  " | " + std::to_string(t.failed);
  if (!t.reasons.empty()) {
    s += " (";
    for (const auto& [k, v] : t.reasons) s += k + " " + std::to_string(v) + " ";
    s.pop_back();
    s += ")";
  }
  return s + " |";
}

void RunCalibrationBroad(const CalibArgs& a) {
  std::mt19937_64 rng(a.seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  Tally all_w, all_t;
  std::vector<double> offsets;
  std::cout << "| trial | estimator | runs ok | median err ° | p90 ° | max ° | failed |\n|---|---|---|---|---|---|---|\n";
  for (const fs::path& file : BroadTrialFiles(a.dir)) {
    if (!Selected(file.filename().string(), a.trials)) continue;
    auto tr = ReadBroad(file);
    if (!tr.ok()) Fail(tr.status());
    std::cerr << "trial " << tr->name << "\n";
    // The camera: the optical pose at 30 Hz with Kinect-like jitter; lost poses are not tracked.
    std::vector<motion::SkeletonSample> skeleton;
    const double t_end = tr->t.back();
    for (std::size_t k = 0;; ++k) {
      const double x = static_cast<double>(k) / a.camera_rate;
      if (x > t_end) break;
      const auto i = std::min(tr->t.size() - 1, static_cast<std::size_t>(std::lround(x * kBroadRateHz)));
      motion::SkeletonSample s;
      s.t = x;
      s.joint = "ElbowRight";
      Eigen::Vector3d p = tr->pos_m[i] + a.jitter_m * Eigen::Vector3d(n01(rng), n01(rng), n01(rng));
      Eigen::Quaterniond q = (tr->q[i] * motion::signal::ExpMap(a.jitter_deg * kDeg * Eigen::Vector3d(n01(rng), n01(rng), n01(rng)))).normalized();
      s.position_m = {static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())};
      s.orientation = {static_cast<float>(q.w()), static_cast<float>(q.x()), static_cast<float>(q.y()), static_cast<float>(q.z())};
      s.tracking = tr->pose_valid[i] ? motion::TrackingState::kTracked : motion::TrackingState::kNotTracked;
      skeleton.push_back(s);
    }
    Tally tw, tt;
    for (int r = 0; r < a.rotations; ++r) {
      const Eigen::Quaterniond truth = RandomRotation(rng, a.min_deg, a.max_deg);
      motion::Session session;
      session.meta.session_id = "broad";
      session.meta.patient_id = "broad";
      session.meta.camera_up = {0, 0, 1};
      motion::ImuStream imu;
      imu.sensor_id = "imu";
      imu.location = "right_upper_arm";
      imu.rate_hz = kBroadRateHz;
      imu.t = tr->t;
      for (double& t : imu.t) t += a.time_offset_s;
      imu.data.reserve(tr->t.size() * 6);
      for (std::size_t i = 0; i < tr->t.size(); ++i) {
        const Eigen::Vector3d ma = truth.conjugate() * tr->acc[i];
        const Eigen::Vector3d mg = truth.conjugate() * tr->gyro[i];
        for (int c = 0; c < 3; ++c) imu.data.push_back(static_cast<float>(ma[c]));
        for (int c = 0; c < 3; ++c) imu.data.push_back(static_cast<float>(mg[c]));
      }
      session.imus.push_back(std::move(imu));
      std::vector<std::pair<double, double>> windows;
      if (a.window_s > 0) {
        for (double w0 = 0; w0 + a.window_s <= t_end + 1e-9; w0 += a.window_s) windows.emplace_back(w0, w0 + a.window_s);
      } else {
        windows.emplace_back(0.0, t_end + 1.0);
      }
      for (auto [w0, w1] : windows) {
        session.skeleton.clear();
        for (const auto& s : skeleton)
          if (s.t >= w0 && s.t < w1) session.skeleton.push_back(s);
        motion::calibration::CalibrationParams p;
        p.wrist_rules = false;
        p.smoothing.holt_alpha = a.holt_alpha;
        p.smoothing.holt_beta = a.holt_beta;
        auto rw = motion::calibration::Calibrate(session, "imu", "ElbowRight", p);
        if (rw.ok()) offsets.push_back(rw->time_offset_s);
        Record(tw, rw, truth);
        Record(all_w, rw, truth);
        p.estimator = motion::calibration::Estimator::kThesis;
        auto rt = motion::calibration::Calibrate(session, "imu", "ElbowRight", p);
        Record(tt, rt, truth);
        Record(all_t, rt, truth);
      }
    }
    std::cout << "| " << tr->name << " | wahba " << Summary(tw) << "\n| " << tr->name << " | thesis " << Summary(tt) << "\n";
  }
  std::cout << "| **all** | wahba " << Summary(all_w) << "\n| **all** | thesis " << Summary(all_t) << "\n";
  std::cout << "\nwahba time offset found: median " << F(Quantile(offsets, 0.5), 4) << " s, p10 "
            << F(Quantile(offsets, 0.1), 4) << " s, p90 " << F(Quantile(offsets, 0.9), 4) << " s (truth " << a.time_offset_s << ")\n";
}

// ---------------------------------------------------------------- (c) synthetic wrist cases

struct MocapArgs {
  std::string dir, motions = "02_05,02_06,02_07,02_08,02_09,02_10";
  double jitter_m = 0.004, jitter_deg = 2.0, camera_rate = 30.0, rate = 100.0, along = 0.9;
  std::string noise = "mems";
  int random_cases = 3;
  double holt_alpha = 0.35, holt_beta = 0.53;
  std::uint64_t seed = 1;
};

void RunCalibrationMocap(const MocapArgs& a) {
  auto noise = motion::mocap::ParseNoiseModel(a.noise);
  if (!noise.ok()) Fail(noise.status());
  std::mt19937_64 rng(a.seed);
  std::map<std::string, Tally> by_case_w, by_case_t;
  Tally all_w, all_t;
  std::cout << "| motion | case | true angle ° | wahba err ° | thesis err ° | wahba frames | residual ° |\n|---|---|---|---|---|---|---|\n";
  std::vector<fs::path> amcs;
  for (const auto& e : fs::recursive_directory_iterator(fs::path(a.dir) / "subjects"))
    if (e.path().string().find(".amc") != std::string::npos) amcs.push_back(e.path());
  std::sort(amcs.begin(), amcs.end());
  for (const fs::path& amc : amcs) {
    const std::string name = amc.filename().string().substr(0, amc.filename().string().find('.'));
    if (!Selected(name, a.motions)) continue;
    const fs::path asf = amc.parent_path() / (name.substr(0, name.find('_')) + ".asf");
    auto tracks = LoadMocap(asf, amc, 120.0);
    if (!tracks.ok()) Fail(tracks.status());
    const int seg = tracks->SegmentIndex("rradius");
    if (seg < 0) Fail(motion::NotFound(asf.string() + ": no rradius"));
    const motion::mocap::SensorPlacement nominal = motion::mocap::PlacementAlongBone(*tracks, seg, a.along);
    std::vector<std::pair<std::string, motion::mocap::SensorPlacement>> cases = {
        {"correct", nominal},
        {"misorient 30°", motion::mocap::Misorient(nominal, 30 * kDeg)},
        {"rot. displacement 60°", motion::mocap::RotationallyDisplace(nominal, *tracks, 60 * kDeg)},
        {"misorient 20° + rot. displ. 45°", motion::mocap::RotationallyDisplace(motion::mocap::Misorient(nominal, 20 * kDeg), *tracks, 45 * kDeg)},
        {"misorient 30° + lin. displ. 3 cm", motion::mocap::LinearlyDisplace(motion::mocap::Misorient(nominal, 30 * kDeg), *tracks, -0.03)},
    };
    for (int r = 0; r < a.random_cases; ++r) {
      motion::mocap::SensorPlacement p = nominal;
      p.rotation = RandomRotation(rng, 10, 90);
      cases.emplace_back("random " + std::to_string(r + 1), p);
    }
    for (const auto& [label, placement] : cases) {
      VirtualSessionOptions o;
      o.sensors = {{"rradius", placement}};
      o.imu.output_rate_hz = a.rate;
      o.imu.noise = *noise;
      o.imu.noise.seed = a.seed + by_case_w[label].err.size() + 17;
      o.camera_rate_hz = a.camera_rate;
      o.jitter_m = a.jitter_m;
      o.jitter_deg = a.jitter_deg;
      o.seed = rng();
      auto session = BuildVirtualSession(*tracks, o);
      if (!session.ok()) Fail(session.status());
      const Eigen::Quaterniond truth = motion::mocap::CalibrationBetween(nominal, placement);
      motion::calibration::CalibrationParams p;
      p.mount = nominal.rotation;
      p.smoothing.holt_alpha = a.holt_alpha;
      p.smoothing.holt_beta = a.holt_beta;
      auto rw = motion::calibration::Calibrate(*session, "rradius", "WristRight", p);
      p.estimator = motion::calibration::Estimator::kThesis;
      auto rt = motion::calibration::Calibrate(*session, "rradius", "WristRight", p);
      Record(by_case_w[label], rw, truth);
      Record(by_case_t[label], rt, truth);
      Record(all_w, rw, truth);
      Record(all_t, rt, truth);
      auto err = [&](const auto& r) { return r.ok() ? F(motion::signal::AngleBetween(r->q, truth) / kDeg, 2) : std::string(motion::StatusCodeName(r.status().code())); };
      std::cout << "| " << name << " | " << label << " | " << F(motion::signal::RotationAngle(truth) / kDeg, 1) << " | "
                << err(rw) << " | " << err(rt) << " | " << (rw.ok() ? std::to_string(rw->frames_used) : "-") << " | "
                << (rw.ok() ? F(rw->residual_deg, 1) : "-") << " |\n";
    }
  }
  std::cout << "\n| estimator | runs ok | median err ° | p90 ° | max ° | failed |\n|---|---|---|---|---|---|\n";
  std::cout << "| wahba " << Summary(all_w) << "\n| thesis " << Summary(all_t) << "\n";
}

}  // namespace

void RegisterEvalCommands(CLI::App* eval) {
  {
    auto dir = std::make_shared<std::string>();
    auto trials = std::make_shared<std::string>();
    auto short_s = std::make_shared<double>(10.0);
    auto edge = std::make_shared<int>(60);
    CLI::App* c = eval->add_subcommand("virtual-imu-broad", "virtual IMU from the BROAD optical track vs the real IMU");
    c->add_option("broad-dir", *dir, "BROAD folder")->required();
    c->add_option("--trials", *trials, "comma-separated substrings of trial names (default all)");
    c->add_option("--short-s", *short_s, "record length of the thesis LOWESS 'short' setting, s")->capture_default_str();
    c->add_option("--edge", *edge, "samples skipped at both ends of each record")->capture_default_str();
    c->callback([=] { RunVirtualBroad(*dir, *trials, *short_s, *edge); });
  }
  {
    auto a = std::make_shared<CalibArgs>();
    CLI::App* c = eval->add_subcommand("calibration-broad", "recover known IMU rotations on BROAD with a 30 Hz jittered camera");
    c->add_option("broad-dir", a->dir, "BROAD folder")->required();
    c->add_option("--trials", a->trials, "comma-separated substrings of trial names (default all)");
    c->add_option("--rotations", a->rotations, "random rotations per trial")->capture_default_str();
    c->add_option("--jitter-m", a->jitter_m, "camera position jitter SD, m")->capture_default_str();
    c->add_option("--jitter-deg", a->jitter_deg, "camera orientation jitter SD, deg")->capture_default_str();
    c->add_option("--camera-rate", a->camera_rate, "camera rate, Hz")->capture_default_str();
    c->add_option("--time-offset", a->time_offset_s, "shift the IMU clock by this many s")->capture_default_str();
    c->add_option("--window-s", a->window_s, "calibrate separate windows of this length (0 = whole trial)")->capture_default_str();
    c->add_option("--min-deg", a->min_deg, "smallest rotation angle")->capture_default_str();
    c->add_option("--max-deg", a->max_deg, "largest rotation angle")->capture_default_str();
    c->add_option("--holt-alpha", a->holt_alpha, "Holt level gain")->capture_default_str();
    c->add_option("--holt-beta", a->holt_beta, "Holt trend gain")->capture_default_str();
    c->add_option("--seed", a->seed)->capture_default_str();
    c->callback([a] { RunCalibrationBroad(*a); });
  }
  {
    auto a = std::make_shared<MocapArgs>();
    CLI::App* c = eval->add_subcommand("calibration-mocap", "synthetic wrist calibration cases from CMU mocap");
    c->add_option("cmu-dir", a->dir, "cmu-mocap folder (with subjects/)")->required();
    c->add_option("--motions", a->motions, "comma-separated trial names")->capture_default_str();
    c->add_option("--jitter-m", a->jitter_m)->capture_default_str();
    c->add_option("--jitter-deg", a->jitter_deg)->capture_default_str();
    c->add_option("--camera-rate", a->camera_rate)->capture_default_str();
    c->add_option("--rate", a->rate, "IMU rate, Hz")->capture_default_str();
    c->add_option("--along", a->along, "sensor position along the forearm (0 elbow, 1 wrist)")->capture_default_str();
    c->add_option("--noise", a->noise, "IMU noise model")->capture_default_str();
    c->add_option("--random-cases", a->random_cases)->capture_default_str();
    c->add_option("--holt-alpha", a->holt_alpha, "Holt level gain")->capture_default_str();
    c->add_option("--holt-beta", a->holt_beta, "Holt trend gain")->capture_default_str();
    c->add_option("--seed", a->seed)->capture_default_str();
    c->callback([a] { RunCalibrationMocap(*a); });
  }
}

}  // namespace ambulo::cli::calibration

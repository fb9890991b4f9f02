#include "clients/trajectory/commands.h"

#include <algorithm>
#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "clients/trajectory/datasets.h"
#include "motion/orientation/estimate.h"
#include "motion/trajectory/dead_reckoning.h"
#include "storage/format/session_dir.h"

namespace ambulo::cli::trajectory {
namespace {

namespace fs = std::filesystem;
namespace mo = motion::orientation;
namespace mt = motion::trajectory;
using motion::Status;
using motion::StatusOr;
using nlohmann::json;

[[noreturn]] void Fail(const Status& st) {
  std::cerr << "error: " << st.ToString() << "\n";
  throw CLI::RuntimeError(1);
}

template <typename T>
T OrFail(StatusOr<T> v) {
  if (!v.ok()) Fail(v.status());
  return std::move(v).value();
}

void OrFail(const Status& st) {
  if (!st.ok()) Fail(st);
}

CLI::App* Parent(CLI::App& app, const std::string& name, const std::string& description) {
  for (CLI::App* sub : app.get_subcommands({})) {
    if (sub->get_name() == name) return sub;
  }
  CLI::App* sub = app.add_subcommand(name, description);
  sub->require_subcommand(1);
  return sub;
}

// Writes `j` to stdout (one line) or to `file` when given.
void EmitJson(const json& j, const std::string& file) {
  if (file.empty() || file == "-") {
    std::cout << j.dump() << "\n";
    return;
  }
  std::ofstream out(file, std::ios::trunc);
  if (!out) Fail(motion::NotFound("cannot write " + file));
  out << j.dump(2) << "\n";
}

// The VQF anchors of issue 6 (9-axis total RMSE in degrees, default parameters).
const std::map<std::string, double>& VqfAnchors() {
  static const std::map<std::string, double> kAnchors = {
      {"01", 1.99}, {"06", 4.03}, {"10", 1.80}, {"15", 2.31}, {"21", 4.08},
      {"24", 1.55}, {"26", 1.75}, {"28", 4.04}, {"32", 7.67}};
  return kAnchors;
}

// Tuning knobs shared by orient and eval orientation.
struct AhrsFlags {
  std::string method = "ahrs";
  double tau_acc_s = mo::AttitudeFilterParams{}.tau_acc_s;
  double tau_mag_s = mo::AttitudeFilterParams{}.tau_mag_s;
  bool no_bias = false;
  bool motion_bias = false;
  bool no_mag_rejection = false;
  double max_gap_s = 0.5;

  void Add(CLI::App* cmd) {
    cmd->add_option("--method", method, "gyro | ahrs | ahrs6 | device")->capture_default_str();
    cmd->add_option("--tau-acc", tau_acc_s, "accelerometer time constant (s)")->capture_default_str();
    cmd->add_option("--tau-mag", tau_mag_s, "magnetometer time constant (s)")->capture_default_str();
    cmd->add_flag("--no-bias", no_bias, "disable gyroscope bias estimation");
    cmd->add_flag("--motion-bias", motion_bias, "also estimate the bias during motion");
    cmd->add_flag("--no-mag-rejection", no_mag_rejection, "disable magnetic disturbance rejection");
    cmd->add_option("--max-gap", max_gap_s, "largest allowed gap between samples (s)")
        ->capture_default_str();
  }
  mo::OrientationOptions Options() const {
    mo::OrientationOptions o;
    o.method = OrFail(mo::ParseOrientationMethod(method));
    o.ahrs.tau_acc_s = tau_acc_s;
    o.ahrs.tau_mag_s = tau_mag_s;
    o.ahrs.bias_estimation = !no_bias;
    o.ahrs.motion_bias_estimation = motion_bias;
    o.ahrs.mag_disturbance_rejection = !no_mag_rejection;
    o.max_gap_s = max_gap_s;
    return o;
  }
};

double Fraction(const std::vector<std::uint8_t>& v) {
  if (v.empty()) return 0.0;
  std::size_t n = 0;
  for (std::uint8_t x : v) n += x != 0;
  return static_cast<double>(n) / static_cast<double>(v.size());
}

const motion::ImuStream& FindImuOrFail(const motion::Session& s, const std::string& sensor) {
  if (sensor.empty()) {
    if (s.imus.size() == 1) return s.imus.front();
    Fail(motion::InvalidArgument("the session has several IMUs; choose one with --sensor"));
  }
  const motion::ImuStream* imu = s.FindImu(sensor);
  if (imu == nullptr) Fail(motion::NotFound("no IMU '" + sensor + "' in the session"));
  return *imu;
}

void WriteQuatCsv(const std::string& file, const std::vector<double>& t,
                  const std::vector<Eigen::Quaterniond>& q) {
  std::ofstream out(file, std::ios::trunc);
  if (!out) Fail(motion::NotFound("cannot write " + file));
  out << "t,qw,qx,qy,qz\n";
  char buf[200];
  for (std::size_t i = 0; i < q.size(); ++i) {
    std::snprintf(buf, sizeof(buf), "%.17g,%.9g,%.9g,%.9g,%.9g\n", t[i], q[i].w(), q[i].x(),
                  q[i].y(), q[i].z());
    out << buf;
  }
  if (!out) Fail(motion::Internal("write failed: " + file));
}

json ErrorsJson(const mo::OrientationErrors& e) {
  return json{{"total_rmse_deg", e.total_rmse_deg},
              {"heading_rmse_deg", e.heading_rmse_deg},
              {"inclination_rmse_deg", e.inclination_rmse_deg},
              {"frames", e.frames}};
}

// ---- import broad ---------------------------------------------------------------------------

void AddImportBroad(CLI::App& app) {
  CLI::App* import = Parent(app, "import", "import a public dataset into session directories");
  CLI::App* cmd = import->add_subcommand("broad", "BROAD: one session per trial");
  auto dir = std::make_shared<std::string>();
  auto out_root = std::make_shared<std::string>();
  auto as_json = std::make_shared<bool>(false);
  cmd->add_option("broad-dir", *dir, "folder with the BROAD NN_*.csv.xz files")->required();
  cmd->add_option("out-root", *out_root, "folder to create the sessions in")->required();
  cmd->add_flag("--json", *as_json, "print a JSON summary");
  cmd->callback([=] {
    const auto files = OrFail(ListBroadTrials(*dir));
    json sessions = json::array();
    for (const fs::path& f : files) {
      std::cerr << "importing " << f.filename().string() << "\n";
      BroadTrial trial = OrFail(ReadBroadTrial(f));
      motion::Session s = BroadSession(trial);
      s.meta.session_id = "broad-" + trial.name;
      const fs::path sdir = fs::path(*out_root) / trial.name;
      OrFail(storage::format::WriteSessionDir(s, sdir));
      OrFail(WriteBroadReference(trial, sdir));
      sessions.push_back({{"trial", trial.name}, {"dir", sdir.string()},
                          {"frames", trial.imu.num_frames()}});
    }
    if (*as_json) EmitJson(json{{"sessions", sessions}}, "");
    else std::cerr << "imported " << sessions.size() << " BROAD trials into " << *out_root << "\n";
  });
}

void AddImportXio(CLI::App& app) {
  CLI::App* import = Parent(app, "import", "import a public dataset into session directories");
  CLI::App* cmd = import->add_subcommand("xio", "x-io Gait-Tracking: one session per walk");
  auto dir = std::make_shared<std::string>();
  auto out_root = std::make_shared<std::string>();
  cmd->add_option("xio-dir", *dir, "folder with short_walk.csv.xz and long_walk.csv.xz")
      ->required();
  cmd->add_option("out-root", *out_root, "folder to create the sessions in")->required();
  cmd->callback([=] {
    json sessions = json::array();
    for (const char* name : {"short_walk", "long_walk"}) {
      fs::path file = fs::path(*dir) / (std::string(name) + ".csv.xz");
      if (!fs::exists(file)) file = fs::path(*dir) / (std::string(name) + ".csv");
      motion::ImuStream imu = OrFail(ReadXioWalk(file));
      motion::Session s;
      s.meta.session_id = std::string("xio-") + name;
      s.meta.patient_id = "xio";
      s.meta.device_id = "ngimu";
      s.meta.start_time = "2022-01-01T00:00:00Z";
      s.meta.start_time_unix_us = 1640995200000000LL;
      s.meta.sensors.push_back({imu.sensor_id, imu.location, imu.rate_hz, "imu/" + imu.sensor_id + ".csv"});
      s.imus.push_back(std::move(imu));
      const fs::path sdir = fs::path(*out_root) / name;
      OrFail(storage::format::WriteSessionDir(s, sdir));
      sessions.push_back({{"walk", name}, {"dir", sdir.string()}});
    }
    EmitJson(json{{"sessions", sessions}}, "");
  });
}

// ---- orient ---------------------------------------------------------------------------------

void AddOrient(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand("orient", "estimate the orientation of one IMU");
  auto session = std::make_shared<std::string>();
  auto sensor = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  auto json_file = std::make_shared<std::string>();
  auto as_json = std::make_shared<bool>(false);
  auto flags = std::make_shared<AhrsFlags>();
  cmd->add_option("session", *session, "session directory")->required();
  cmd->add_option("--sensor", *sensor, "IMU id (optional when the session has one IMU)");
  cmd->add_option("--out", *out, "output CSV t,qw,qx,qy,qz")->required();
  cmd->add_flag("--json", *as_json, "print a JSON summary on stdout");
  cmd->add_option("--json-file", *json_file, "write the JSON summary to this file");
  flags->Add(cmd);
  cmd->callback([=] {
    const motion::Session s = OrFail(storage::format::ReadSessionDir(*session));
    const motion::ImuStream& imu = FindImuOrFail(s, *sensor);
    const mo::OrientationResult r = OrFail(mo::EstimateOrientation(imu, flags->Options()));
    WriteQuatCsv(*out, imu.t, r.q);
    json j{{"method", std::string(mo::OrientationMethodName(r.method))},
           {"sensor", imu.sensor_id},
           {"frames", imu.num_frames()},
           {"used_mag", r.used_mag},
           {"rest_fraction", Fraction(r.rest)},
           {"mag_rejected_fraction", Fraction(r.mag_disturbed)},
           {"final_gyro_bias_rad_s", {r.final_bias.x(), r.final_bias.y(), r.final_bias.z()}}};
    const fs::path ref_file = fs::path(*session) / "reference" / "orientation.csv";
    if (fs::exists(ref_file)) {
      auto ref = ReadOrientationReference(*session);
      if (ref.ok() && ref->q.size() == r.q.size()) {
        auto e = mo::CompareOrientation(r.q, ref->q, ref->movement);
        if (e.ok()) j["reference_errors"] = ErrorsJson(*e);
      }
    }
    if (*as_json || !json_file->empty()) EmitJson(j, *json_file);
    std::cerr << "wrote " << r.q.size() << " orientations to " << *out << "\n";
  });
}

// ---- eval orientation -----------------------------------------------------------------------

void AddEvalOrientation(CLI::App& app) {
  CLI::App* eval = Parent(app, "eval", "evaluate against a dataset's ground truth");
  CLI::App* cmd = eval->add_subcommand(
      "orientation", "BROAD: total/heading/inclination RMSE over movement phases");
  auto dir = std::make_shared<std::string>();
  auto trials = std::make_shared<std::vector<std::string>>();
  auto json_file = std::make_shared<std::string>();
  auto flags = std::make_shared<AhrsFlags>();
  cmd->add_option("dir", *dir, "BROAD folder (NN_*.csv.xz) or a root of imported sessions")
      ->required();
  cmd->add_option("--trials", *trials, "only these trial numbers (e.g. 01 32)")->delimiter(',');
  auto json_flag = std::make_shared<bool>(true);
  cmd->add_flag("--json", *json_flag, "(the report is always JSON)");
  cmd->add_option("--json-file", *json_file, "write the JSON report to this file");
  flags->Add(cmd);
  cmd->callback([=] {
    const mo::OrientationOptions options = flags->Options();
    // Each trial: (name, imu, reference, movement).
    struct Item {
      std::string name;
      motion::ImuStream imu;
      std::vector<Eigen::Quaterniond> ref;
      std::vector<std::uint8_t> movement;
    };
    auto wanted = [&](const std::string& name) {
      if (trials->empty()) return true;
      for (const std::string& t : *trials) {
        if (name.rfind(t, 0) == 0) return true;
      }
      return false;
    };
    std::vector<std::function<StatusOr<Item>()>> loaders;
    auto raw = ListBroadTrials(*dir);
    if (raw.ok()) {
      for (const fs::path& f : *raw) {
        if (!wanted(f.filename().string())) continue;
        loaders.push_back([f]() -> StatusOr<Item> {
          AMBULO_ASSIGN_OR_RETURN(BroadTrial t, ReadBroadTrial(f));
          return Item{t.name, std::move(t.imu), std::move(t.reference), std::move(t.movement)};
        });
      }
    } else {
      std::error_code ec;
      std::vector<fs::path> dirs;
      for (const auto& e : fs::directory_iterator(*dir, ec)) {
        if (fs::exists(e.path() / "reference" / "orientation.csv")) dirs.push_back(e.path());
      }
      std::sort(dirs.begin(), dirs.end());
      if (dirs.empty()) Fail(motion::NotFound(*dir + ": neither BROAD files nor sessions with "
                                                     "reference/orientation.csv"));
      for (const fs::path& d : dirs) {
        if (!wanted(d.filename().string())) continue;
        loaders.push_back([d]() -> StatusOr<Item> {
          AMBULO_ASSIGN_OR_RETURN(motion::Session s, storage::format::ReadSessionDir(d));
          AMBULO_ASSIGN_OR_RETURN(OrientationReference r, ReadOrientationReference(d));
          if (s.imus.empty()) return motion::InvalidArgument(d.string() + ": no IMU");
          return Item{d.filename().string(), s.imus.front(), std::move(r.q),
                      std::move(r.movement)};
        });
      }
    }
    json rows = json::array();
    double sum = 0.0, sum_anchor = 0.0;
    int n_anchor = 0;
    bool all_within = true;
    for (auto& load : loaders) {
      Item item = OrFail(load());
      const mo::OrientationResult r = OrFail(mo::EstimateOrientation(item.imu, options));
      const mo::OrientationErrors e = OrFail(mo::CompareOrientation(r.q, item.ref, item.movement));
      json row = ErrorsJson(e);
      row["trial"] = item.name;
      row["rest_fraction"] = Fraction(r.rest);
      row["mag_rejected_fraction"] = Fraction(r.mag_disturbed);
      const auto it = VqfAnchors().find(item.name.substr(0, 2));
      if (it != VqfAnchors().end() && r.used_mag) {
        row["vqf_total_rmse_deg"] = it->second;
        row["delta_vs_vqf_deg"] = e.total_rmse_deg - it->second;
        sum_anchor += it->second;
        ++n_anchor;
        if (e.total_rmse_deg > it->second + 0.2) all_within = false;
      }
      sum += e.total_rmse_deg;
      std::fprintf(stderr, "%-40s total %6.2f  heading %6.2f  incl %6.2f deg\n",
                   item.name.c_str(), e.total_rmse_deg, e.heading_rmse_deg,
                   e.inclination_rmse_deg);
      rows.push_back(row);
    }
    json report{{"dataset", "broad"},
                {"method", std::string(mo::OrientationMethodName(options.method))},
                {"trials", rows},
                {"mean_total_rmse_deg", rows.empty() ? 0.0 : sum / static_cast<double>(rows.size())}};
    if (n_anchor > 0) {
      report["vqf_mean_total_rmse_deg"] = sum_anchor / n_anchor;
      report["all_within_0p2_deg_of_vqf"] = all_within;
    }
    EmitJson(report, *json_file);
  });
}

// ---- reconstruct / eval trajectory ------------------------------------------------------------

struct TrajectoryFlags {
  std::string method = "eskf-rts";
  std::string zupt = "shoe";
  double acc_threshold = mt::ZuptParams{}.acc_threshold_m_s2;
  double gyro_threshold = mt::ZuptParams{}.gyro_threshold_rad_s;
  double shoe_threshold = mt::ZuptParams{}.shoe_threshold;
  double window_s = mt::ZuptParams{}.window_s;
  double max_gap_s = mt::ReconstructOptions{}.max_gap_s;
  double rest_window_s = mt::ReconstructOptions{}.initial_rest_window_s;

  void Add(CLI::App* cmd) {
    cmd->add_option("--method", method, "drift | eskf | eskf-rts")->capture_default_str();
    cmd->add_option("--zupt", zupt, "zero-velocity detector: acc | gyro | shoe")
        ->capture_default_str();
    cmd->add_option("--acc-threshold", acc_threshold, "acc detector threshold (m/s²)")
        ->capture_default_str();
    cmd->add_option("--gyro-threshold", gyro_threshold, "gyro detector RMS threshold (rad/s)")
        ->capture_default_str();
    cmd->add_option("--shoe-threshold", shoe_threshold, "SHOE test statistic threshold")
        ->capture_default_str();
    cmd->add_option("--window", window_s, "detector window (s)")->capture_default_str();
    cmd->add_option("--max-gap", max_gap_s, "largest allowed gap between samples (s)")
        ->capture_default_str();
    cmd->add_option("--initial-rest-window", rest_window_s,
                    "a rest must start within this many seconds (0: no check)")
        ->capture_default_str();
  }
  mt::ReconstructOptions Options() const {
    mt::ReconstructOptions o;
    o.method = OrFail(mt::ParseReconstructMethod(method));
    o.zupt.detector = OrFail(mt::ParseZuptDetector(zupt));
    o.zupt.acc_threshold_m_s2 = acc_threshold;
    o.zupt.gyro_threshold_rad_s = gyro_threshold;
    o.zupt.shoe_threshold = shoe_threshold;
    o.zupt.window_s = window_s;
    o.max_gap_s = max_gap_s;
    o.initial_rest_window_s = rest_window_s;
    return o;
  }
};

json TrajectoryJson(const mt::Trajectory& tr) {
  const Eigen::Vector3d& f = tr.final_position_m;
  return json{{"method", std::string(mt::ReconstructMethodName(tr.method))},
              {"frames", tr.t.size()},
              {"final_position_m", {f.x(), f.y(), f.z()}},
              {"final_displacement_m", f.norm()},
              {"distance_m", tr.distance_m},
              {"stationary_fraction", tr.stationary_fraction},
              {"moving_periods", tr.moving_periods}};
}

void AddReconstruct(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand("reconstruct", "dead-reckon the path of one IMU");
  auto session = std::make_shared<std::string>();
  auto sensor = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  auto json_file = std::make_shared<std::string>();
  auto as_json = std::make_shared<bool>(false);
  auto flags = std::make_shared<TrajectoryFlags>();
  cmd->add_option("session", *session, "session directory")->required();
  cmd->add_option("--sensor", *sensor, "IMU id (optional when the session has one IMU)");
  cmd->add_option("--out", *out, "output CSV t,x,y,z (m, z-up world, origin at the first sample)");
  cmd->add_flag("--json", *as_json, "print the JSON summary on stdout");
  cmd->add_option("--json-file", *json_file, "write the JSON summary to this file");
  flags->Add(cmd);
  cmd->callback([=] {
    const motion::Session s = OrFail(storage::format::ReadSessionDir(*session));
    const motion::ImuStream& imu = FindImuOrFail(s, *sensor);
    const mt::Trajectory tr = OrFail(mt::Reconstruct(imu, flags->Options()));
    if (!out->empty()) {
      std::ofstream f(*out, std::ios::trunc);
      if (!f) Fail(motion::NotFound("cannot write " + *out));
      f << "t,x,y,z\n";
      char buf[160];
      for (std::size_t i = 0; i < tr.t.size(); ++i) {
        const Eigen::Vector3d& p = tr.position_m[i];
        std::snprintf(buf, sizeof(buf), "%.17g,%.9g,%.9g,%.9g\n", tr.t[i], p.x(), p.y(), p.z());
        f << buf;
      }
      if (!f) Fail(motion::Internal("write failed: " + *out));
    }
    json j = TrajectoryJson(tr);
    j["sensor"] = imu.sensor_id;
    if (*as_json || !json_file->empty()) EmitJson(j, *json_file);
    std::cerr << "final position " << tr.final_position_m.transpose() << " m after "
              << tr.distance_m << " m\n";
  });
}

void AddEvalTrajectory(CLI::App& app) {
  CLI::App* eval = Parent(app, "eval", "evaluate against a dataset's ground truth");
  CLI::App* cmd = eval->add_subcommand(
      "trajectory", "x-io closed-loop walks: final displacement (the foot ends where it started)");
  auto dir = std::make_shared<std::string>();
  auto json_file = std::make_shared<std::string>();
  auto flags = std::make_shared<TrajectoryFlags>();
  cmd->add_option("dir", *dir, "x-io Gait-Tracking folder (short_walk.csv.xz, long_walk.csv.xz)")
      ->required();
  auto json_flag = std::make_shared<bool>(true);
  cmd->add_flag("--json", *json_flag, "(the report is always JSON)");
  cmd->add_option("--json-file", *json_file, "write the JSON report to this file");
  flags->Add(cmd);
  cmd->callback([=] {
    const mt::ReconstructOptions options = flags->Options();
    struct Walk {
      const char* name;
      double anchor_m;
      double loop_m;
    };
    const Walk walks[] = {{"short_walk", 0.082, 25.0}, {"long_walk", 0.421, 60.0}};
    json rows = json::array();
    bool all_below = true;
    for (const Walk& w : walks) {
      fs::path file = fs::path(*dir) / (std::string(w.name) + ".csv.xz");
      if (!fs::exists(file)) file = fs::path(*dir) / (std::string(w.name) + ".csv");
      const motion::ImuStream imu = OrFail(ReadXioWalk(file));
      const mt::Trajectory tr = OrFail(mt::Reconstruct(imu, options));
      json row = TrajectoryJson(tr);
      row["walk"] = w.name;
      row["xio_final_displacement_m"] = w.anchor_m;
      row["loop_length_m"] = w.loop_m;
      if (tr.final_position_m.norm() >= w.anchor_m) all_below = false;
      std::fprintf(stderr, "%-12s final displacement %.3f m (x-io %.3f m), distance %.1f m\n",
                   w.name, tr.final_position_m.norm(), w.anchor_m, tr.distance_m);
      rows.push_back(row);
    }
    EmitJson(json{{"dataset", "xio-gait-tracking"},
                  {"method", flags->method},
                  {"zupt", flags->zupt},
                  {"walks", rows},
                  {"all_below_xio", all_below}},
             *json_file);
  });
}

}  // namespace

void RegisterTrajectoryCommands(CLI::App& app) {
  AddImportBroad(app);
  AddImportXio(app);
  AddOrient(app);
  AddEvalOrientation(app);
  AddReconstruct(app);
  AddEvalTrajectory(app);
}

}  // namespace ambulo::cli::trajectory

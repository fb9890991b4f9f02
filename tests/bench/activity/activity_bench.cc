// Activity benchmark (issue 3 point 10): feature extraction + classification on one core for a
// patient-day of 4 IMUs at 100 Hz (86 400 s × 100 Hz × 4 = 34.56 M frames), synthetic signal.
//
// The day is processed hour by hour as sessions (3 602 s each, so that the hour's last window is
// complete) through the same code as ClassifySession: ExtractSessionWindows (2 s windows, 1 s hop,
// feature set `standard`) and ModelClassifier over the trained hybrid tree. Signal generation and
// training are not timed. With --dump-training FILE the training windows are written as CSV so
// that tests/bench/activity/run.py can train the NumPy/scikit-learn pipeline on the same data.
//
//   activity_bench [--hours 24] [--json] [--dump-training FILE]
#include <time.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "motion/activity/model.h"

namespace {

namespace ma = ambulo::motion::activity;
using ambulo::motion::ImuStream;
using ambulo::motion::Session;

constexpr const char* kSensors[] = {"right_wrist", "right_knee", "right_ankle", "waist"};
constexpr double kRate = 100.0;

struct Act {
  const char* name;
  double freq, amp;
};
constexpr Act kActs[] = {{"sitting_straight", 0.3, 0.05}, {"standing", 0.5, 0.3},
                         {"walking_normal", 1.8, 2.5}, {"running", 2.8, 6.0}};

// `seconds` of activity `a` starting at `t0`, appended to the four streams.
void AppendActivity(Session& s, const Act& a, double t0, double seconds, std::mt19937& rng) {
  std::normal_distribution<double> noise(0.0, 0.08);
  const int n = static_cast<int>(std::lround(seconds * kRate));
  for (std::size_t k = 0; k < s.imus.size(); ++k) {
    ImuStream& imu = s.imus[k];
    const double gain = 0.6 + 0.3 * static_cast<double>(k), phase = 0.7 * static_cast<double>(k);
    for (int i = 0; i < n; ++i) {
      const double t = t0 + i / kRate;
      const double osc = gain * a.amp * std::sin(2 * std::numbers::pi * a.freq * t + phase);
      imu.t.push_back(t);
      imu.data.insert(imu.data.end(),
                      {static_cast<float>(0.4 * osc + noise(rng)), static_cast<float>(0.2 * osc + noise(rng)),
                       static_cast<float>(9.81 + osc + noise(rng)), static_cast<float>(0.3 * osc + noise(rng)),
                       static_cast<float>(0.1 * osc + noise(rng)), static_cast<float>(noise(rng))});
    }
  }
}

// CPU time of this thread, s (the machine is shared: wall time includes waiting for a core).
double ThreadCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

Session EmptySession(const std::string& id, const std::string& patient) {
  Session s;
  s.meta.session_id = id;
  s.meta.patient_id = patient;
  for (const char* sensor : kSensors) {
    ImuStream imu;
    imu.sensor_id = sensor;
    imu.location = sensor;
    imu.rate_hz = kRate;
    s.imus.push_back(std::move(imu));
    s.meta.sensors.push_back({sensor, sensor, kRate, std::string("imu/") + sensor + ".csv"});
  }
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"activity feature extraction + classification benchmark"};
  int hours = 24;
  bool as_json = false;
  std::string dump;
  std::string feature_set = "standard";
  app.add_option("--hours", hours, "hours of data (24 = a patient-day)");
  app.add_option("--feature-set", feature_set, "basic | standard | acc");
  app.add_flag("--json", as_json, "one JSON object on stdout");
  app.add_option("--dump-training", dump, "write the training windows (features + label) as CSV");
  CLI11_PARSE(app, argc, argv);

  // Training: 3 subjects × 4 activities × 30 s.
  std::vector<Session> train;
  std::mt19937 rng(5);
  for (int p = 0; p < 3; ++p) {
    for (const Act& a : kActs) {
      Session s = EmptySession("train-" + std::to_string(p) + "-" + a.name, "s" + std::to_string(p));
      AppendActivity(s, a, 0.0, 30.0, rng);
      s.labels.push_back({0.0, 30.0, a.name, ""});
      train.push_back(std::move(s));
    }
  }
  ma::TrainConfig config;
  auto spec = ma::FeatureSetByName(feature_set);
  if (!spec.ok()) {
    std::cerr << spec.status().ToString() << "\n";
    return 2;
  }
  config.feature_set = *spec;
  config.scenario = ma::Scenario{};  // the universal tree only
  config.structures.push_back({"bench", {"root", {{"still", {{"sitting_straight", {}}, {"standing", {}}}},
                                                  {"moving", {{"walking_normal", {}}, {"running", {}}}}}}});
  ma::TrainReport report;
  auto model = ma::TrainActivityModel(train, config, &report);
  if (!model.ok()) {
    std::cerr << "training failed: " << model.status().ToString() << "\n";
    return 1;
  }
  int support_vectors = 0;
  for (const ma::TreeNode& n : model->tree.nodes) support_vectors += n.rule.svm.num_support_vectors;
  if (!dump.empty()) {
    auto data = ma::BuildDataset(train, model->feature_set, model->window,
                                 {kSensors[0], kSensors[1], kSensors[2], kSensors[3]});
    std::ofstream out(dump);
    for (int r = 0; r < data->x.rows; ++r) {
      for (int c = 0; c < data->x.cols; ++c) out << data->x.at(r, c) << ",";
      out << data->class_names[static_cast<std::size_t>(data->y[static_cast<std::size_t>(r)])] << "\n";
    }
  }

  // The day, hour by hour: activities change every 5 minutes.
  double extract_s = 0, classify_s = 0, cpu_s = 0;
  long windows = 0, frames = 0;
  std::vector<long> counts(model->class_names.size(), 0);
  ma::ModelClassifier classifier(*model);
  ma::WindowResult result;
  for (int h = 0; h < hours; ++h) {
    Session s = EmptySession("day-" + std::to_string(h), "patient");
    for (int block = 0; block < 12; ++block) {
      AppendActivity(s, kActs[static_cast<std::size_t>((h * 12 + block) % 4)], block * 300.0,
                     block == 11 ? 302.0 : 300.0, rng);
    }
    frames += static_cast<long>(s.imus[0].num_frames() * s.imus.size());
    std::vector<ma::SensorInput> available;
    for (const ImuStream& imu : s.imus) available.push_back({imu.sensor_id, imu.rate_hz, false});
    auto fx = ma::ModelExtractor(*model, available);
    if (!fx.ok()) {
      std::cerr << fx.status().ToString() << "\n";
      return 1;
    }
    const double c0 = ThreadCpuSeconds();
    const auto t0 = std::chrono::steady_clock::now();
    auto w = ma::ExtractSessionWindows(s, *fx);
    const auto t1 = std::chrono::steady_clock::now();
    if (!w.ok()) {
      std::cerr << w.status().ToString() << "\n";
      return 1;
    }
    for (int r = 0; r < w->features.rows; ++r) {
      classifier.Classify(w->features.row(r), nullptr, ma::ContextMode::kNone, result);
      ++counts[static_cast<std::size_t>(result.activity)];
    }
    const auto t2 = std::chrono::steady_clock::now();
    cpu_s += ThreadCpuSeconds() - c0;
    extract_s += std::chrono::duration<double>(t1 - t0).count();
    classify_s += std::chrono::duration<double>(t2 - t1).count();
    windows += w->features.rows;
  }
  const double total = extract_s + classify_s;
  if (as_json) {
    std::cout << "{\"hours\": " << hours << ", \"frames\": " << frames << ", \"windows\": " << windows
              << ", \"features\": " << model->feature_names.size() << ", \"support_vectors\": " << support_vectors
              << ", \"extract_s\": " << extract_s << ", \"classify_s\": " << classify_s
              << ", \"total_s\": " << total << ", \"cpu_s\": " << cpu_s << "}\n";
  } else {
    std::printf("frames %ld (4 IMUs x 100 Hz x %d h), windows %ld, features %zu, SVs %d\n", frames, hours,
                windows, model->feature_names.size(), support_vectors);
    std::printf("wall: feature extraction %.3f s, classification %.3f s, total %.3f s; CPU time %.3f s "
                "(%.1f M frames per CPU second)\n",
                extract_s, classify_s, total, cpu_s, static_cast<double>(frames) / cpu_s * 1e-6);
    for (std::size_t c = 0; c < counts.size(); ++c) {
      std::printf("  %s: %ld windows\n", model->class_names[c].c_str(), counts[c]);
    }
  }
  return 0;
}

// trajectory_bench: samples per second on one core for every orientation and trajectory method,
// on a simulated chapter-5 session (200 Hz wrist IMU + hand tracker, motion/sim/hand_sim.h).
// The baseline, measured in the same run, is plain strapdown: gyroscope integration, gravity
// removal and double integration without any correction. Each method is repeated until it has
// run for at least --min-seconds; the best (fastest) repetition is reported.
//
//   trajectory_bench [--min-seconds 0.5] [--json]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <functional>
#include <string>
#include <vector>

#include "motion/orientation/attitude_filter.h"
#include "motion/orientation/estimate.h"
#include "motion/sim/hand_sim.h"
#include "motion/trajectory/dead_reckoning.h"
#include "motion/trajectory/hand_fusion.h"

namespace {

using namespace ambulo::motion;  // NOLINT(build/namespaces): a benchmark main

double Sink = 0.0;

// Plain strapdown: the baseline.
void Strapdown(const ImuStream& imu) {
  orientation::GyroIntegrator g;
  Eigen::Vector3d v = Eigen::Vector3d::Zero(), p = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < imu.num_frames(); ++i) {
    const float* f = imu.frame(i);
    const double dt = i ? imu.t[i] - imu.t[i - 1] : 0.0;
    g.Update({f[3], f[4], f[5]}, {f[0], f[1], f[2]}, std::nullopt, dt);
    const Eigen::Vector3d a = g.Quaternion() * Eigen::Vector3d(f[0], f[1], f[2]) -
                              Eigen::Vector3d(0, 0, kStandardGravity);
    v += a * dt;
    p += v * dt;
  }
  Sink += p.x();
}

double BestSeconds(const std::function<void()>& fn, double min_s) {
  double best = 1e300, total = 0.0;
  int runs = 0;
  while (total < min_s || runs < 3) {
    const auto a = std::chrono::steady_clock::now();
    fn();
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - a).count();
    best = std::min(best, s);
    total += s;
    ++runs;
  }
  return best;
}

}  // namespace

int main(int argc, char** argv) {
  double min_s = 0.5;
  bool json = false;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--json")) json = true;
    else if (!std::strcmp(argv[i], "--min-seconds") && i + 1 < argc) min_s = std::atof(argv[++i]);
    else {
      std::fprintf(stderr, "usage: %s [--min-seconds S] [--json]\n", argv[0]);
      return 2;
    }
  }
  sim::HandSimParams p;
  p.seed = 1;
  p.blocked_fraction = 0.4;
  const sim::HandSimulation s = sim::SimulateHandSession(p).value();
  const ImuStream& imu = s.session.imus.front();
  const double frames = static_cast<double>(imu.num_frames());
  trajectory::FusionOptions fo;
  fo.training_start_s = s.training_start_s;
  fo.training_end_s = s.training_end_s;
  fo.training_pattern = s.training_pattern;

  struct Case {
    std::string name;
    std::function<void()> fn;
  };
  auto orient = [&](orientation::OrientationMethod m) {
    return [&imu, m] {
      orientation::OrientationOptions o;
      o.method = m;
      Sink += orientation::EstimateOrientation(imu, o).value().q.back().w();
    };
  };
  auto recon = [&](trajectory::ReconstructMethod m) {
    return [&imu, m] {
      trajectory::ReconstructOptions o = trajectory::WristReconstructOptions();
      o.method = m;
      Sink += trajectory::Reconstruct(imu, o).value().final_position_m.x();
    };
  };
  auto fuse = [&](trajectory::FusionMode m) {
    return [&imu, &s, fo, m] {
      trajectory::FusionOptions o = fo;
      o.mode = m;
      Sink += trajectory::FuseHand(imu, s.session.hand, o).value().final_position_m.x();
    };
  };
  const std::vector<Case> cases = {
      {"strapdown (baseline)", [&] { Strapdown(imu); }},
      {"orientation gyro", orient(orientation::OrientationMethod::kGyro)},
      {"orientation ahrs6", orient(orientation::OrientationMethod::kAhrs6)},
      {"trajectory drift", recon(trajectory::ReconstructMethod::kDriftRemoval)},
      {"trajectory eskf", recon(trajectory::ReconstructMethod::kEskf)},
      {"trajectory eskf-rts", recon(trajectory::ReconstructMethod::kEskfRts)},
      {"fusion thesis (eskf-rts + sync + CF)", fuse(trajectory::FusionMode::kThesis)},
      {"fusion kalman (eskf-rts + sync + KF/RTS)", fuse(trajectory::FusionMode::kKalman)},
  };
  double base = 0.0;
  std::string out = "{\"frames\":" + std::to_string(imu.num_frames()) + ",\"methods\":[";
  if (!json) std::printf("%-42s %14s %10s\n", "method", "samples/s", "vs base");
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const double sec = BestSeconds(cases[i].fn, min_s);
    const double rate = frames / sec;
    if (i == 0) base = rate;
    if (json) {
      char buf[256];
      std::snprintf(buf, sizeof(buf), "%s{\"method\":\"%s\",\"samples_per_s\":%.0f,\"ratio\":%.4f}",
                    i ? "," : "", cases[i].name.c_str(), rate, rate / base);
      out += buf;
    } else {
      std::printf("%-42s %14.0f %9.3fx\n", cases[i].name.c_str(), rate, rate / base);
    }
  }
  if (json) std::printf("%s]}\n", out.c_str());
  return Sink == 12345.678 ? 1 : 0;
}

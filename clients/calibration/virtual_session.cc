#include "clients/calibration/virtual_session.h"

#include <cmath>
#include <cstdio>
#include <functional>
#include <random>

#include "motion/signal/rotation.h"

namespace ambulo::cli::calibration {
namespace {

bool Has(std::string_view s, std::string_view part) { return s.find(part) != std::string_view::npos; }

}  // namespace

std::string LocationForSegment(std::string_view seg) {
  const bool left = !seg.empty() && seg[0] == 'l' && seg != "lowerback" && seg != "lowerneck";
  const std::string side = left ? "left_" : "right_";
  if (Has(seg, "humerus") || Has(seg, "clavicle")) return side + "upper_arm";
  if (Has(seg, "radius") || Has(seg, "wrist") || Has(seg, "hand") || Has(seg, "finger") || Has(seg, "thumb"))
    return side + "wrist";
  if (Has(seg, "femur") || Has(seg, "hipjoint")) return side + "thigh";
  if (Has(seg, "tibia")) return side + "ankle";
  if (Has(seg, "foot") || Has(seg, "toes")) return side + "foot";
  if (Has(seg, "head") || Has(seg, "neck")) return "head";
  if (Has(seg, "thorax") || Has(seg, "upperback")) return "chest";
  return "waist";  // root, lowerback
}

std::string KinectJointForSegment(std::string_view seg) {
  static const std::pair<const char*, const char*> kMap[] = {
      {"root", "SpineBase"},       {"lowerback", "SpineMid"},   {"thorax", "SpineShoulder"},
      {"lowerneck", "Neck"},       {"head", "Head"},            {"rclavicle", "ShoulderRight"},
      {"rhumerus", "ElbowRight"},  {"rradius", "WristRight"},   {"rhand", "HandRight"},
      {"rfingers", "HandTipRight"}, {"rthumb", "ThumbRight"},   {"lclavicle", "ShoulderLeft"},
      {"lhumerus", "ElbowLeft"},   {"lradius", "WristLeft"},    {"lhand", "HandLeft"},
      {"lfingers", "HandTipLeft"}, {"lthumb", "ThumbLeft"},     {"rhipjoint", "HipRight"},
      {"rfemur", "KneeRight"},     {"rtibia", "AnkleRight"},    {"rfoot", "FootRight"},
      {"lhipjoint", "HipLeft"},    {"lfemur", "KneeLeft"},      {"ltibia", "AnkleLeft"},
      {"lfoot", "FootLeft"}};
  for (const auto& [s, j] : kMap)
    if (seg == s) return j;
  return "";
}

motion::StatusOr<motion::Session> BuildVirtualSession(const motion::mocap::MotionTracks& tracks,
                                                      const VirtualSessionOptions& o) {
  if (o.sensors.empty()) return motion::InvalidArgument("virtual session: no sensors");
  motion::Session s;
  s.meta.session_id = [&] {
    std::size_t h = std::hash<std::string>{}(o.sensors[0].id + std::to_string(o.seed) + std::to_string(tracks.t.size()));
    char buf[64];
    std::snprintf(buf, sizeof(buf), "00000000-0000-4000-8000-%012llx",
                  static_cast<unsigned long long>(h & 0xffffffffffffULL));
    return std::string(buf);
  }();
  s.meta.patient_id = "virtual";
  s.meta.device_id = "virtual-imu";
  s.meta.start_time = "2026-01-01T00:00:00Z";
  s.meta.start_time_unix_us = 1767225600LL * 1000000LL;
  const Eigen::Vector3d up = o.imu.up.normalized();
  s.meta.camera_up = {up.x(), up.y(), up.z()};
  for (std::size_t i = 0; i < o.sensors.size(); ++i) {
    motion::mocap::VirtualImuParams p = o.imu;
    p.noise.seed = o.imu.noise.seed + i;
    auto sim = motion::mocap::SimulateImu(tracks, o.sensors[i].placement, p);
    if (!sim.ok())
      return motion::Status(sim.status().code(), "sensor '" + o.sensors[i].id + "': " + sim.status().message());
    const std::string seg = tracks.segments[static_cast<std::size_t>(o.sensors[i].placement.segment)].name;
    motion::ImuStream imu = motion::mocap::ToImuStream(*sim, o.sensors[i].id, LocationForSegment(seg), false);
    if (p.output_rate_hz > 0) imu.rate_hz = p.output_rate_hz;
    s.meta.sensors.push_back({imu.sensor_id, imu.location, imu.rate_hz, "imu/" + imu.sensor_id + ".csv"});
    s.imus.push_back(std::move(imu));
  }
  if (!o.with_skeleton) return s;
  s.meta.has_camera = true;
  const double rate = o.camera_rate_hz > 0 ? o.camera_rate_hz : tracks.frame_rate_hz;
  const double t_end = tracks.t.back();
  std::mt19937_64 rng(o.seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  const double jitter_rad = o.jitter_deg * 3.14159265358979323846 / 180.0;
  for (std::size_t k = 0;; ++k) {
    const double x = static_cast<double>(k) / rate;
    if (x > t_end + 1e-9) break;
    const double fi = x * tracks.frame_rate_hz;
    const std::size_t i0 = std::min(static_cast<std::size_t>(std::floor(fi)), tracks.t.size() - 1);
    const std::size_t i1 = std::min(i0 + 1, tracks.t.size() - 1);
    const double a = std::clamp(fi - static_cast<double>(i0), 0.0, 1.0);
    for (const motion::mocap::SegmentTrack& seg : tracks.segments) {
      const std::string joint = KinectJointForSegment(seg.name);
      if (joint.empty()) continue;
      const auto& pos = seg.name == "root" ? seg.start_m : seg.end_m;
      Eigen::Vector3d p = (1 - a) * pos[i0] + a * pos[i1];
      Eigen::Quaterniond q = seg.orientation[i0].slerp(a, seg.orientation[i1]);
      if (o.jitter_m > 0) p += o.jitter_m * Eigen::Vector3d(n01(rng), n01(rng), n01(rng));
      if (jitter_rad > 0) q = q * motion::signal::ExpMap(jitter_rad * Eigen::Vector3d(n01(rng), n01(rng), n01(rng)));
      q.normalize();
      if (q.w() < 0) q.coeffs() = -q.coeffs();
      motion::SkeletonSample row;
      row.t = x;
      row.joint = joint;
      row.position_m = {static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())};
      row.orientation = {static_cast<float>(q.w()), static_cast<float>(q.x()), static_cast<float>(q.y()),
                         static_cast<float>(q.z())};
      row.tracking = motion::TrackingState::kTracked;
      row.hand_state = (joint == "HandRight" || joint == "HandLeft") ? motion::HandState::kOpen : motion::HandState::kNone;
      s.skeleton.push_back(row);
    }
  }
  return s;
}

}  // namespace ambulo::cli::calibration

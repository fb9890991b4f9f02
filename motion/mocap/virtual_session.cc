#include "motion/mocap/virtual_session.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <random>

#include "motion/signal/rotation.h"

namespace ambulo::motion::mocap {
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

StatusOr<Session> BuildVirtualSession(const MotionTracks& tracks,
                                                      const VirtualSessionOptions& o) {
  if (o.sensors.empty()) return InvalidArgument("virtual session: no sensors");
  Session s;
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
    VirtualImuParams p = o.imu;
    p.noise.seed = o.imu.noise.seed + i;
    auto sim = SimulateImu(tracks, o.sensors[i].placement, p);
    if (!sim.ok())
      return Status(sim.status().code(), "sensor '" + o.sensors[i].id + "': " + sim.status().message());
    const std::string seg = tracks.segments[static_cast<std::size_t>(o.sensors[i].placement.segment)].name;
    ImuStream imu = ToImuStream(*sim, o.sensors[i].id, LocationForSegment(seg), false);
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
    for (const SegmentTrack& seg : tracks.segments) {
      const std::string joint = KinectJointForSegment(seg.name);
      if (joint.empty()) continue;
      const auto& pos = seg.name == "root" ? seg.start_m : seg.end_m;
      Eigen::Vector3d p = (1 - a) * pos[i0] + a * pos[i1];
      Eigen::Quaterniond q = seg.orientation[i0].slerp(a, seg.orientation[i1]);
      if (o.jitter_m > 0) p += o.jitter_m * Eigen::Vector3d(n01(rng), n01(rng), n01(rng));
      if (jitter_rad > 0) q = q * signal::ExpMap(jitter_rad * Eigen::Vector3d(n01(rng), n01(rng), n01(rng)));
      q.normalize();
      if (q.w() < 0) q.coeffs() = -q.coeffs();
      SkeletonSample row;
      row.t = x;
      row.joint = joint;
      row.position_m = {static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())};
      row.orientation = {static_cast<float>(q.w()), static_cast<float>(q.x()), static_cast<float>(q.y()),
                         static_cast<float>(q.z())};
      row.tracking = TrackingState::kTracked;
      row.hand_state = (joint == "HandRight" || joint == "HandLeft") ? HandState::kOpen : HandState::kNone;
      s.skeleton.push_back(row);
    }
  }
  return s;
}

StatusOr<VirtualImuOutput> BuildVirtualImu(const MotionTracks& tracks, const VirtualImuSpec& spec) {
  const double norm = spec.rotation.norm();
  if (!std::isfinite(norm) || std::abs(norm - 1.0) > 1e-3) {
    char buf[64];
    std::snprintf(buf, sizeof(buf), "%.6g", norm);
    return InvalidArgument(std::string("rotation: not a unit quaternion (norm ") + buf + ")");
  }
  if (!std::isfinite(spec.along)) return InvalidArgument("along: not a finite number");
  if (spec.offset_m && !spec.offset_m->allFinite()) return InvalidArgument("offset_m: not finite");
  if (!std::isfinite(spec.misorient_rad) || !std::isfinite(spec.displace_rot_rad) ||
      !std::isfinite(spec.displace_lin_m)) {
    return InvalidArgument("misplacement: not a finite number");
  }
  if (tracks.segments.empty() || tracks.t.empty()) return InvalidArgument("motion: no frames");
  std::vector<int> segments;
  if (spec.all_segments) {
    for (std::size_t i = 0; i < tracks.segments.size(); ++i) segments.push_back(static_cast<int>(i));
  } else {
    const int idx = tracks.SegmentIndex(spec.segment);
    if (idx < 0) {
      std::string have;
      for (const SegmentTrack& seg : tracks.segments) have += " " + seg.name;
      return InvalidArgument("unknown segment '" + spec.segment + "'; the skeleton has:" + have);
    }
    segments.push_back(idx);
  }
  VirtualImuOutput out;
  VirtualSessionOptions options = spec.session;
  options.sensors.clear();
  for (int idx : segments) {
    SensorPlacement nominal = PlacementAlongBone(tracks, idx, spec.along, spec.rotation.normalized());
    if (spec.offset_m && !spec.all_segments) nominal.offset_m = *spec.offset_m;
    SensorPlacement actual = nominal;
    if (spec.misorient_rad != 0) actual = Misorient(actual, spec.misorient_rad);
    if (spec.displace_rot_rad != 0) actual = RotationallyDisplace(actual, tracks, spec.displace_rot_rad);
    if (spec.displace_lin_m != 0) actual = LinearlyDisplace(actual, tracks, spec.displace_lin_m);
    const std::string& name = tracks.segments[static_cast<std::size_t>(idx)].name;
    options.sensors.push_back({name, actual});
    out.sensors.push_back({name, nominal, actual, CalibrationBetween(nominal, actual)});
  }
  AMBULO_ASSIGN_OR_RETURN(out.session, BuildVirtualSession(tracks, options));
  return out;
}

}  // namespace ambulo::motion::mocap

#include "motion/core/session.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace ambulo::motion {
namespace {

constexpr std::array<std::string_view, 15> kLocations = {
    "right_wrist", "left_wrist",  "right_upper_arm", "left_upper_arm", "chest",
    "waist",       "right_thigh", "left_thigh",      "right_knee",     "left_knee",
    "right_ankle", "left_ankle",  "right_foot",      "left_foot",      "head"};

constexpr std::array<std::string_view, 25> kJoints = {
    "SpineBase",  "SpineMid",   "Neck",          "Head",       "ShoulderLeft",
    "ElbowLeft",  "WristLeft",  "HandLeft",      "ShoulderRight", "ElbowRight",
    "WristRight", "HandRight",  "HipLeft",       "KneeLeft",   "AnkleLeft",
    "FootLeft",   "HipRight",   "KneeRight",     "AnkleRight", "FootRight",
    "SpineShoulder", "HandTipLeft", "ThumbLeft", "HandTipRight", "ThumbRight"};

bool AllFinite(const float* v, int n) {
  for (int i = 0; i < n; ++i) {
    if (!std::isfinite(v[i])) return false;
  }
  return true;
}

Status CheckTimes(std::string_view stream, const std::vector<double>& t) {
  for (std::size_t i = 0; i < t.size(); ++i) {
    if (!std::isfinite(t[i])) {
      return InvalidArgument(std::string(stream) + ": row " + std::to_string(i) + ": t is not finite");
    }
    if (i > 0 && t[i] < t[i - 1]) {
      return InvalidArgument(std::string(stream) + ": row " + std::to_string(i) +
                             ": time goes backwards (" + std::to_string(t[i]) + " < " +
                             std::to_string(t[i - 1]) + ")");
    }
  }
  return Status::Ok();
}

}  // namespace

std::span<const std::string_view> BodyLocations() { return kLocations; }

bool IsValidLocation(std::string_view location) {
  return std::find(kLocations.begin(), kLocations.end(), location) != kLocations.end();
}

std::span<const std::string_view> KinectJoints() { return kJoints; }

bool IsKinectJoint(std::string_view joint) {
  return std::find(kJoints.begin(), kJoints.end(), joint) != kJoints.end();
}

std::vector<std::string> ImuLayout::ChannelNames() const {
  std::vector<std::string> names = {"ax", "ay", "az", "gx", "gy", "gz"};
  if (has_mag) names.insert(names.end(), {"mx", "my", "mz"});
  if (has_quat) names.insert(names.end(), {"qw", "qx", "qy", "qz"});
  return names;
}

std::string_view TrackingStateName(TrackingState s) {
  switch (s) {
    case TrackingState::kTracked: return "tracked";
    case TrackingState::kInferred: return "inferred";
    case TrackingState::kNotTracked: return "not_tracked";
  }
  return "not_tracked";
}

std::string_view HandStateName(HandState s) {
  switch (s) {
    case HandState::kNone: return "";
    case HandState::kOpen: return "open";
    case HandState::kClosed: return "closed";
    case HandState::kLasso: return "lasso";
    case HandState::kUnknown: return "unknown";
    case HandState::kNotTracked: return "not_tracked";
  }
  return "";
}

std::optional<TrackingState> ParseTrackingState(std::string_view s) {
  if (s == "tracked") return TrackingState::kTracked;
  if (s == "inferred") return TrackingState::kInferred;
  if (s == "not_tracked") return TrackingState::kNotTracked;
  return std::nullopt;
}

std::optional<HandState> ParseHandState(std::string_view s) {
  if (s.empty()) return HandState::kNone;
  if (s == "open") return HandState::kOpen;
  if (s == "closed") return HandState::kClosed;
  if (s == "lasso") return HandState::kLasso;
  if (s == "unknown") return HandState::kUnknown;
  if (s == "not_tracked") return HandState::kNotTracked;
  return std::nullopt;
}

const ImuStream* Session::FindImu(std::string_view sensor_id) const {
  for (const auto& imu : imus) {
    if (imu.sensor_id == sensor_id) return &imu;
  }
  return nullptr;
}

Status ValidateImu(const ImuStream& imu) {
  const std::string name = "imu/" + imu.sensor_id;
  if (imu.sensor_id.empty()) return InvalidArgument("imu: empty sensor id");
  if (!IsValidLocation(imu.location)) {
    return InvalidArgument(name + ": unknown location '" + imu.location + "'");
  }
  const int nc = imu.layout.num_channels();
  if (imu.data.size() != imu.t.size() * static_cast<std::size_t>(nc)) {
    return InvalidArgument(name + ": columns of unequal length (" + std::to_string(imu.t.size()) +
                           " timestamps, " + std::to_string(imu.data.size()) + " values for " +
                           std::to_string(nc) + " channels)");
  }
  AMBULO_RETURN_IF_ERROR(CheckTimes(name, imu.t));
  const auto names = imu.layout.ChannelNames();
  for (std::size_t i = 0; i < imu.t.size(); ++i) {
    const float* f = imu.frame(i);
    if (!AllFinite(f, nc)) {
      for (int c = 0; c < nc; ++c) {
        if (!std::isfinite(f[c])) {
          return InvalidArgument(name + ": frame " + std::to_string(i) + ": " + names[c] +
                                 " is not finite");
        }
      }
    }
    if (imu.layout.has_quat) {
      const float* q = f + imu.layout.quat_offset();
      const double n = std::sqrt(double(q[0]) * q[0] + double(q[1]) * q[1] +
                                 double(q[2]) * q[2] + double(q[3]) * q[3]);
      if (std::abs(n - 1.0) > 1e-3) {
        return InvalidArgument(name + ": frame " + std::to_string(i) +
                               ": quaternion is not unit (norm " + std::to_string(n) + ")");
      }
    }
  }
  return Status::Ok();
}

Status ValidateSession(const Session& s) {
  if (s.meta.format != kSessionFormatV1) {
    return InvalidArgument("session.json: format: expected '" + std::string(kSessionFormatV1) +
                           "', got '" + s.meta.format + "'");
  }
  if (s.meta.session_id.empty()) return InvalidArgument("session.json: session_id: missing");
  if (s.meta.patient_id.empty()) return InvalidArgument("session.json: patient_id: missing");
  if (s.imus.empty()) return InvalidArgument("session: at least one IMU is required");
  for (const auto& imu : s.imus) AMBULO_RETURN_IF_ERROR(ValidateImu(imu));

  std::vector<double> times;
  times.reserve(s.wifi.size());
  for (std::size_t i = 0; i < s.wifi.size(); ++i) {
    const auto& w = s.wifi[i];
    if (!std::isfinite(w.rssi_dbm)) {
      return InvalidArgument("wifi.csv: row " + std::to_string(i) + ": rssi_dbm is not finite");
    }
    if (w.bssid.empty()) return InvalidArgument("wifi.csv: row " + std::to_string(i) + ": empty bssid");
    times.push_back(w.t);
  }
  AMBULO_RETURN_IF_ERROR(CheckTimes("wifi.csv", times));

  if (s.audio) {
    const auto& a = *s.audio;
    if (a.names.empty()) return InvalidArgument("audio.csv: no feature columns");
    if (a.values.size() != a.t.size() * a.names.size()) {
      return InvalidArgument("audio.csv: columns of unequal length");
    }
    AMBULO_RETURN_IF_ERROR(CheckTimes("audio.csv", a.t));
    for (std::size_t i = 0; i < a.values.size(); ++i) {
      if (!std::isfinite(a.values[i])) {
        return InvalidArgument("audio.csv: row " + std::to_string(i / a.names.size()) + ": " +
                               a.names[i % a.names.size()] + " is not finite");
      }
    }
  }

  times.clear();
  for (std::size_t i = 0; i < s.skeleton.size(); ++i) {
    const auto& k = s.skeleton[i];
    if (!IsKinectJoint(k.joint)) {
      return InvalidArgument("skeleton.csv: row " + std::to_string(i) + ": unknown joint '" +
                             k.joint + "'");
    }
    if (!AllFinite(k.position_m.data(), 3) || !AllFinite(k.orientation.data(), 4)) {
      return InvalidArgument("skeleton.csv: row " + std::to_string(i) + ": value is not finite");
    }
    times.push_back(k.t);
  }
  AMBULO_RETURN_IF_ERROR(CheckTimes("skeleton.csv", times));

  times.clear();
  for (std::size_t i = 0; i < s.hand.size(); ++i) {
    const auto& h = s.hand[i];
    if (!AllFinite(h.position_m.data(), 3) || !std::isfinite(h.confidence)) {
      return InvalidArgument("hand.csv: row " + std::to_string(i) + ": value is not finite");
    }
    if (h.confidence < 0.0f || h.confidence > 1.0f) {
      return InvalidArgument("hand.csv: row " + std::to_string(i) + ": confidence outside [0, 1]");
    }
    times.push_back(h.t);
  }
  AMBULO_RETURN_IF_ERROR(CheckTimes("hand.csv", times));

  for (std::size_t i = 0; i < s.labels.size(); ++i) {
    const auto& l = s.labels[i];
    if (!std::isfinite(l.start) || !std::isfinite(l.end) || l.end < l.start) {
      return InvalidArgument("labels.csv: row " + std::to_string(i) + ": bad interval");
    }
    if (l.activity.empty()) return InvalidArgument("labels.csv: row " + std::to_string(i) + ": empty activity");
  }
  return Status::Ok();
}

}  // namespace ambulo::motion

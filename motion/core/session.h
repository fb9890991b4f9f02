// In-memory model of one recording session (shared/design/session-format.md, version 1).
//
// These are plain values: no files, no clocks. storage/format reads and writes them as session
// directories; services/common converts them to and from the v1 protobuf messages. Units are SI
// (s, m/s², rad/s, µT, m); quaternions are scalar-first [w, x, y, z].
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "motion/core/status.h"

namespace ambulo::motion {

inline constexpr std::string_view kSessionFormatV1 = "ambulo-session/1";
inline constexpr double kStandardGravity = 9.80665;  // m/s²

// The body locations a sensor may be worn at (session-format.md). Readers reject any other.
std::span<const std::string_view> BodyLocations();
bool IsValidLocation(std::string_view location);

// Channel layout of an IMU stream. The accelerometer and gyroscope are always present.
struct ImuLayout {
  bool has_mag = false;   // mx, my, mz (µT)
  bool has_quat = false;  // qw, qx, qy, qz: device orientation, sensor -> device reference frame
  int num_channels() const { return 6 + (has_mag ? 3 : 0) + (has_quat ? 4 : 0); }
  // Column offsets inside one frame; -1 when absent.
  static constexpr int kAcc = 0;
  static constexpr int kGyro = 3;
  int mag_offset() const { return has_mag ? 6 : -1; }
  int quat_offset() const { return has_quat ? (has_mag ? 9 : 6) : -1; }
  // Names in CSV order, without the leading "t".
  std::vector<std::string> ChannelNames() const;
  bool operator==(const ImuLayout&) const = default;
};

// One IMU: timestamps and a row-major frames × channels float32 block.
struct ImuStream {
  std::string sensor_id;
  std::string location;
  double rate_hz = 0.0;  // nominal; the timestamps are the truth
  ImuLayout layout;
  std::vector<double> t;     // s since session start, non-decreasing
  std::vector<float> data;   // t.size() * layout.num_channels() values

  std::size_t num_frames() const { return t.size(); }
  const float* frame(std::size_t i) const { return data.data() + i * layout.num_channels(); }
  float* frame(std::size_t i) { return data.data() + i * layout.num_channels(); }
  bool operator==(const ImuStream&) const = default;
};

// One access point heard in one scan; rows with the same t form a scan.
struct WifiObservation {
  double t = 0.0;
  std::string bssid;  // "aa:bb:cc:dd:ee:ff", lower case
  float rssi_dbm = 0.0f;
  bool operator==(const WifiObservation&) const = default;
};

// Audio features: named columns, one row per audio frame ending at t.
struct AudioFeatures {
  std::vector<std::string> names;
  std::vector<double> t;
  std::vector<float> values;  // row-major t.size() × names.size()
  bool operator==(const AudioFeatures&) const = default;
};

enum class TrackingState : std::uint8_t { kTracked, kInferred, kNotTracked };
enum class HandState : std::uint8_t { kNone, kOpen, kClosed, kLasso, kUnknown, kNotTracked };
std::string_view TrackingStateName(TrackingState s);
std::string_view HandStateName(HandState s);  // kNone -> ""
std::optional<TrackingState> ParseTrackingState(std::string_view s);
std::optional<HandState> ParseHandState(std::string_view s);  // "" -> kNone

// Kinect v2 joint names (session-format.md).
std::span<const std::string_view> KinectJoints();
bool IsKinectJoint(std::string_view joint);

// One joint in one camera frame.
struct SkeletonSample {
  double t = 0.0;
  std::string joint;
  std::array<float, 3> position_m{};   // camera frame
  std::array<float, 4> orientation{1, 0, 0, 0};  // joint -> camera, [w, x, y, z]
  TrackingState tracking = TrackingState::kNotTracked;
  HandState hand_state = HandState::kNone;
  bool operator==(const SkeletonSample&) const = default;
};

// One hand-tracker frame (its clock may be offset from the IMU's).
struct HandSample {
  double t = 0.0;
  std::array<float, 3> position_m{};  // tracker frame
  float confidence = 0.0f;            // [0, 1], 0 = not seen
  bool operator==(const HandSample&) const = default;
};

// A ground-truth interval.
struct Label {
  double start = 0.0;
  double end = 0.0;
  std::string activity;
  std::string context;  // may be empty
  bool operator==(const Label&) const = default;
};

struct SensorInfo {
  std::string id;
  std::string location;
  double rate_hz = 0.0;
  std::string file;  // "imu/<id>.csv"
  bool operator==(const SensorInfo&) const = default;
};

struct SessionMeta {
  std::string format = std::string(kSessionFormatV1);
  std::string session_id;  // UUID chosen by the client: the upload's idempotency key
  std::string patient_id;
  std::string device_id;
  std::string start_time;          // RFC 3339 UTC, as written
  std::int64_t start_time_unix_us = 0;  // parsed start_time
  std::string timezone = "UTC";    // IANA name
  std::vector<SensorInfo> sensors;
  std::array<double, 3> camera_up{0, 1, 0};
  std::array<double, 3> hand_tracker_up{0, 1, 0};
  bool has_camera = false;
  bool has_hand_tracker = false;
  bool operator==(const SessionMeta&) const = default;
};

struct Session {
  SessionMeta meta;
  std::vector<ImuStream> imus;  // in meta.sensors order
  std::vector<WifiObservation> wifi;
  std::optional<AudioFeatures> audio;
  std::vector<SkeletonSample> skeleton;
  std::vector<HandSample> hand;
  std::vector<Label> labels;

  const ImuStream* FindImu(std::string_view sensor_id) const;
  bool operator==(const Session&) const = default;
};

// Structural checks shared by every reader and the gateway: lengths agree, values finite, time
// non-decreasing, locations and joints known, quaternions unit. The message names the stream and
// the index of the first bad row ("imu/right_wrist: frame 17: gz is NaN").
Status ValidateImu(const ImuStream& imu);
Status ValidateSession(const Session& session);

}  // namespace ambulo::motion

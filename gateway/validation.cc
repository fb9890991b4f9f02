#include "gateway/validation.h"

#include <cmath>
#include <set>
#include <utility>
#include <vector>

#include "motion/core/session.h"
#include "storage/db/auth.h"
#include "storage/format/proto_convert.h"
#include "storage/format/session_dir.h"

namespace ambulo::gateway {
namespace {

using motion::InvalidArgument;
using motion::Status;
using motion::StatusCode;

bool IsHexDigit(char c) {
  return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'f') || (c >= 'A' && c <= 'F');
}

Status CheckUp(std::string_view field, const google::protobuf::RepeatedField<double>& up) {
  if (up.empty()) return Status::Ok();
  if (up.size() != 3) {
    return InvalidArgument("metadata." + std::string(field) + ": expected 3 values, got " +
                           std::to_string(up.size()));
  }
  double n2 = 0.0;
  for (double v : up) {
    if (!std::isfinite(v)) return InvalidArgument("metadata." + std::string(field) + ": not finite");
    n2 += v * v;
  }
  if (n2 == 0.0) return InvalidArgument("metadata." + std::string(field) + ": zero vector");
  return Status::Ok();
}

// The first stored time of a non-empty time column.
template <typename Column>
void SetTimes(const Column& t, ChunkSummary* s) {
  if (t.empty()) return;
  s->has_time = true;
  s->t_first = t.Get(0);
  s->t_last = t.Get(t.size() - 1);
}

Status TooMany(std::uint64_t rows, std::uint64_t max_samples) {
  return {StatusCode::kResourceExhausted,
          "too many samples in one chunk: " + std::to_string(rows) + " > limit " +
              std::to_string(max_samples) + " (--max-samples-per-chunk); split the stream"};
}

// motion::ValidateSession requires an IMU; non-IMU chunks are validated inside a session whose
// only IMU is an empty stream of the first declared sensor (valid by construction).
motion::Session SessionShell(const ambulo::v1::SessionMetadata& metadata) {
  motion::Session s;
  s.meta.format = metadata.format();
  s.meta.session_id = metadata.session_id();
  s.meta.patient_id = metadata.patient_id();
  motion::ImuStream shell;
  shell.sensor_id = metadata.sensors(0).id();
  shell.location = metadata.sensors(0).location();
  shell.rate_hz = metadata.sensors(0).rate_hz();
  s.imus.push_back(std::move(shell));
  return s;
}

}  // namespace

bool IsUuid(std::string_view s) {
  if (s.size() != 36) return false;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (i == 8 || i == 13 || i == 18 || i == 23) {
      if (s[i] != '-') return false;
    } else if (!IsHexDigit(s[i])) {
      return false;
    }
  }
  return true;
}

Status ValidateMetadata(const ambulo::v1::SessionMetadata& m) {
  if (m.format() != motion::kSessionFormatV1) {
    return InvalidArgument("metadata.format: expected '" + std::string(motion::kSessionFormatV1) +
                           "', got '" + m.format() + "'");
  }
  if (!IsUuid(m.session_id())) {
    return InvalidArgument("metadata.session_id: not a UUID: '" + m.session_id() + "'");
  }
  if (m.patient_id().empty()) return InvalidArgument("metadata.patient_id: missing");
  if (m.start_time().empty()) return InvalidArgument("metadata.start_time: missing");
  if (auto t = storage::format::ParseRfc3339(m.start_time()); !t.ok()) {
    return InvalidArgument("metadata.start_time: not RFC 3339: '" + m.start_time() + "'");
  }
  if (m.timezone().empty()) return InvalidArgument("metadata.timezone: missing");
  if (m.sensors().empty()) return InvalidArgument("metadata.sensors: at least one IMU is required");
  std::set<std::string> ids;
  for (int i = 0; i < m.sensors_size(); ++i) {
    const auto& s = m.sensors(i);
    const std::string field = "metadata.sensors[" + std::to_string(i) + "]";
    if (s.id().empty()) return InvalidArgument(field + ".id: missing");
    for (char c : s.id()) {
      const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                      c == '_' || c == '-' || c == '.';
      if (!ok || s.id() == "." || s.id() == "..") {
        return InvalidArgument(field + ".id: invalid sensor id '" + s.id() + "'");
      }
    }
    if (!ids.insert(s.id()).second) {
      return InvalidArgument(field + ".id: duplicate sensor id '" + s.id() + "'");
    }
    if (!motion::IsValidLocation(s.location())) {
      return InvalidArgument(field + ".location: unknown location '" + s.location() + "'");
    }
    if (!std::isfinite(s.rate_hz()) || s.rate_hz() < 0.0) {
      return InvalidArgument(field + ".rate_hz: must be finite and >= 0");
    }
  }
  AMBULO_RETURN_IF_ERROR(CheckUp("camera_up", m.camera_up()));
  AMBULO_RETURN_IF_ERROR(CheckUp("hand_tracker_up", m.hand_tracker_up()));
  return Status::Ok();
}

Status VerifyChunkHash(const ambulo::v1::Chunk& chunk) {
  if (chunk.content_sha256().size() != 32) {
    return InvalidArgument("content_sha256: expected 32 bytes, got " +
                           std::to_string(chunk.content_sha256().size()));
  }
  const std::string actual = storage::db::Sha256(chunk.payload());
  if (actual != chunk.content_sha256()) {
    return InvalidArgument("content_sha256: does not match the payload (payload hashes to " +
                           storage::db::ToHex(actual) + ", chunk says " +
                           storage::db::ToHex(chunk.content_sha256()) + ")");
  }
  return Status::Ok();
}

std::uint64_t PayloadRows(const ambulo::v1::ChunkPayload& p) {
  using P = ambulo::v1::ChunkPayload;
  switch (p.data_case()) {
    case P::kImu: return static_cast<std::uint64_t>(p.imu().t_size());
    case P::kWifi: return static_cast<std::uint64_t>(p.wifi().t_size());
    case P::kAudio: return static_cast<std::uint64_t>(p.audio().t_size());
    case P::kSkeleton: return static_cast<std::uint64_t>(p.skeleton().t_size());
    case P::kHand: return static_cast<std::uint64_t>(p.hand().t_size());
    case P::kLabels: return static_cast<std::uint64_t>(p.labels().labels_size());
    case P::DATA_NOT_SET: return 0;
  }
  return 0;
}

motion::StatusOr<ChunkSummary> ValidateChunkPayload(const ambulo::v1::ChunkPayload& p,
                                                    const ambulo::v1::SessionMetadata& metadata,
                                                    std::uint64_t max_samples) {
  using P = ambulo::v1::ChunkPayload;
  namespace fmt = storage::format;
  ChunkSummary summary;
  summary.rows = PayloadRows(p);
  if (summary.rows > max_samples) return TooMany(summary.rows, max_samples);
  if (metadata.sensors().empty()) return InvalidArgument("metadata.sensors: empty");

  switch (p.data_case()) {
    case P::DATA_NOT_SET:
      return InvalidArgument("payload: no stream set (expected one of imu, wifi, audio, "
                             "skeleton, hand, labels)");
    case P::kImu: {
      const auto& block = p.imu();
      const ambulo::v1::SensorInfo* sensor = nullptr;
      for (const auto& s : metadata.sensors()) {
        if (s.id() == block.sensor_id()) sensor = &s;
      }
      if (sensor == nullptr) {
        return InvalidArgument("imu.sensor_id: unknown sensor '" + block.sensor_id() +
                               "' (not in the session metadata)");
      }
      summary.stream = "imu";
      summary.sensor_id = block.sensor_id();
      summary.frames = summary.rows;
      const std::size_t channels = 6 + (block.has_mag() ? 3 : 0) + (block.has_quat() ? 4 : 0);
      if (static_cast<std::size_t>(block.values_size()) !=
          static_cast<std::size_t>(block.t_size()) * channels) {
        return InvalidArgument(summary.Name() + ": columns of unequal length (" +
                               std::to_string(block.t_size()) + " timestamps, " +
                               std::to_string(block.values_size()) + " values for " +
                               std::to_string(channels) + " channels)");
      }
      AMBULO_ASSIGN_OR_RETURN(motion::ImuStream imu,
                              fmt::FromProto(block, sensor->location(), sensor->rate_hz()));
      AMBULO_RETURN_IF_ERROR(motion::ValidateImu(imu));
      SetTimes(block.t(), &summary);
      return summary;
    }
    case P::kWifi: {
      summary.stream = "wifi";
      const auto& b = p.wifi();
      if (b.bssid_size() != b.t_size() || b.rssi_dbm_size() != b.t_size()) {
        return InvalidArgument("wifi: columns of unequal length (t " + std::to_string(b.t_size()) +
                               ", bssid " + std::to_string(b.bssid_size()) + ", rssi_dbm " +
                               std::to_string(b.rssi_dbm_size()) + ")");
      }
      motion::Session s = SessionShell(metadata);
      AMBULO_ASSIGN_OR_RETURN(s.wifi, fmt::FromProto(b));
      AMBULO_RETURN_IF_ERROR(motion::ValidateSession(s));
      SetTimes(b.t(), &summary);
      return summary;
    }
    case P::kAudio: {
      summary.stream = "audio";
      const auto& b = p.audio();
      if (static_cast<std::size_t>(b.values_size()) !=
          static_cast<std::size_t>(b.t_size()) * static_cast<std::size_t>(b.names_size())) {
        return InvalidArgument("audio: columns of unequal length (t " + std::to_string(b.t_size()) +
                               ", " + std::to_string(b.names_size()) + " names, values " +
                               std::to_string(b.values_size()) + ")");
      }
      motion::Session s = SessionShell(metadata);
      AMBULO_ASSIGN_OR_RETURN(motion::AudioFeatures audio, fmt::FromProto(b));
      s.audio = std::move(audio);
      AMBULO_RETURN_IF_ERROR(motion::ValidateSession(s));
      SetTimes(b.t(), &summary);
      return summary;
    }
    case P::kSkeleton: {
      summary.stream = "skeleton";
      const auto& b = p.skeleton();
      const auto n = static_cast<std::size_t>(b.t_size());
      if (static_cast<std::size_t>(b.joint_size()) != n ||
          static_cast<std::size_t>(b.position_size()) != 3 * n ||
          static_cast<std::size_t>(b.orientation_size()) != 4 * n ||
          static_cast<std::size_t>(b.tracking_size()) != n ||
          static_cast<std::size_t>(b.hand_state_size()) != n) {
        return InvalidArgument("skeleton: columns of unequal length (t " + std::to_string(n) +
                               ", joint " + std::to_string(b.joint_size()) + ", position " +
                               std::to_string(b.position_size()) + "/3, orientation " +
                               std::to_string(b.orientation_size()) + "/4, tracking " +
                               std::to_string(b.tracking_size()) + ", hand_state " +
                               std::to_string(b.hand_state_size()) + ")");
      }
      motion::Session s = SessionShell(metadata);
      AMBULO_ASSIGN_OR_RETURN(s.skeleton, fmt::FromProto(b));
      AMBULO_RETURN_IF_ERROR(motion::ValidateSession(s));
      SetTimes(b.t(), &summary);
      return summary;
    }
    case P::kHand: {
      summary.stream = "hand";
      const auto& b = p.hand();
      const auto n = static_cast<std::size_t>(b.t_size());
      if (static_cast<std::size_t>(b.position_size()) != 3 * n ||
          static_cast<std::size_t>(b.confidence_size()) != n) {
        return InvalidArgument("hand: columns of unequal length (t " + std::to_string(n) +
                               ", position " + std::to_string(b.position_size()) +
                               "/3, confidence " + std::to_string(b.confidence_size()) + ")");
      }
      motion::Session s = SessionShell(metadata);
      AMBULO_ASSIGN_OR_RETURN(s.hand, fmt::FromProto(b));
      AMBULO_RETURN_IF_ERROR(motion::ValidateSession(s));
      SetTimes(b.t(), &summary);
      return summary;
    }
    case P::kLabels: {
      summary.stream = "labels";
      motion::Session s = SessionShell(metadata);
      for (const auto& l : p.labels().labels()) s.labels.push_back(fmt::FromProto(l));
      AMBULO_RETURN_IF_ERROR(motion::ValidateSession(s));
      return summary;
    }
  }
  return InvalidArgument("payload: unknown stream");
}

}  // namespace ambulo::gateway

// Conversions between the pure library's session model and the v1 protobuf messages. This is
// the only place the two meet; both directions are lossless for every field of the format.
#pragma once

#include <vector>

#include "ambulo/v1/session.pb.h"
#include "motion/core/session.h"
#include "motion/core/status.h"

namespace ambulo::storage::format {

ambulo::v1::SessionMetadata ToProto(const motion::SessionMeta& meta);
ambulo::v1::ImuBlock ToProto(const motion::ImuStream& imu);
ambulo::v1::WifiBlock ToProto(const std::vector<motion::WifiObservation>& wifi);
ambulo::v1::AudioBlock ToProto(const motion::AudioFeatures& audio);
ambulo::v1::SkeletonBlock ToProto(const std::vector<motion::SkeletonSample>& skeleton);
ambulo::v1::HandBlock ToProto(const std::vector<motion::HandSample>& hand);
ambulo::v1::Label ToProto(const motion::Label& label);
ambulo::v1::Session ToProto(const motion::Session& session);

// FromProto checks shapes (e.g. values.size() == t.size() * channels) and returns
// INVALID_ARGUMENT naming the field; semantic validation is motion::ValidateSession's job.
motion::StatusOr<motion::SessionMeta> FromProto(const ambulo::v1::SessionMetadata& meta);
// `location` and `rate_hz` are not part of an ImuBlock: pass them from the metadata.
motion::StatusOr<motion::ImuStream> FromProto(const ambulo::v1::ImuBlock& block,
                                              const std::string& location, double rate_hz);
motion::StatusOr<std::vector<motion::WifiObservation>> FromProto(const ambulo::v1::WifiBlock& b);
motion::StatusOr<motion::AudioFeatures> FromProto(const ambulo::v1::AudioBlock& b);
motion::StatusOr<std::vector<motion::SkeletonSample>> FromProto(const ambulo::v1::SkeletonBlock& b);
motion::StatusOr<std::vector<motion::HandSample>> FromProto(const ambulo::v1::HandBlock& b);
motion::Label FromProto(const ambulo::v1::Label& label);
motion::StatusOr<motion::Session> FromProto(const ambulo::v1::Session& session);

}  // namespace ambulo::storage::format

#include "storage/format/proto_convert.h"

#include <gtest/gtest.h>

#include <bit>
#include <string>

#include "tests/format/example_session.h"

namespace ambulo::storage::format {
namespace {

using testdata::ExampleSession;

void ExpectInvalid(const motion::Status& status, const std::string& field) {
  ASSERT_FALSE(status.ok());
  EXPECT_EQ(status.code(), motion::StatusCode::kInvalidArgument);
  EXPECT_NE(status.message().find(field), std::string::npos) << status.message();
}

TEST(ProtoConvert, SessionRoundTripIsLossless) {
  const auto s = ExampleSession(21);
  auto back = FromProto(ToProto(s));
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_TRUE(*back == s);
  EXPECT_EQ(std::bit_cast<std::uint32_t>(back->imus[0].data[7]), 0x80000000u);
}

TEST(ProtoConvert, SurvivesTheWireFormat) {
  const auto s = ExampleSession(22);
  ambulo::v1::Session parsed;
  ASSERT_TRUE(parsed.ParseFromString(ToProto(s).SerializeAsString()));
  auto back = FromProto(parsed);
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_TRUE(*back == s);
}

TEST(ProtoConvert, EachBlockRoundTrips) {
  const auto s = ExampleSession(23);
  EXPECT_TRUE(*FromProto(ToProto(s.meta)) == s.meta);
  auto imu = FromProto(ToProto(s.imus[1]), s.imus[1].location, s.imus[1].rate_hz);
  ASSERT_TRUE(imu.ok());
  EXPECT_TRUE(*imu == s.imus[1]);
  EXPECT_TRUE(*FromProto(ToProto(s.wifi)) == s.wifi);
  EXPECT_TRUE(*FromProto(ToProto(*s.audio)) == *s.audio);
  EXPECT_TRUE(*FromProto(ToProto(s.skeleton)) == s.skeleton);
  EXPECT_TRUE(*FromProto(ToProto(s.hand)) == s.hand);
  EXPECT_TRUE(FromProto(ToProto(s.labels[1])) == s.labels[1]);
}

TEST(ProtoConvert, MissingUpVectorsDefaultToYUp) {
  ambulo::v1::SessionMetadata m;
  m.set_start_time("2026-12-01T08:00:00Z");
  auto meta = FromProto(m);
  ASSERT_TRUE(meta.ok());
  EXPECT_EQ(meta->camera_up, (std::array<double, 3>{0, 1, 0}));
  EXPECT_EQ(meta->hand_tracker_up, (std::array<double, 3>{0, 1, 0}));
  EXPECT_EQ(meta->start_time_unix_us, 1796112000000000);
}

TEST(ProtoConvert, RejectsBadShapesNamingTheField) {
  const auto s = ExampleSession(24);
  {
    auto b = ToProto(s.imus[0]);
    b.add_values(1.0f);
    ExpectInvalid(FromProto(b, "right_wrist", 100).status(), "ImuBlock.values");
    b = ToProto(s.imus[0]);
    b.set_has_mag(true);
    ExpectInvalid(FromProto(b, "right_wrist", 100).status(), "ImuBlock.values");
  }
  {
    auto b = ToProto(s.wifi);
    b.add_bssid("aa:bb:cc:dd:ee:ff");
    ExpectInvalid(FromProto(b).status(), "WifiBlock.bssid");
    b = ToProto(s.wifi);
    b.add_t(99);
    b.add_bssid("aa:bb:cc:dd:ee:ff");
    ExpectInvalid(FromProto(b).status(), "WifiBlock.rssi_dbm");
  }
  {
    auto b = ToProto(*s.audio);
    b.add_t(99);
    ExpectInvalid(FromProto(b).status(), "AudioBlock.values");
  }
  {
    auto b = ToProto(s.skeleton);
    b.mutable_position()->RemoveLast();
    ExpectInvalid(FromProto(b).status(), "SkeletonBlock.position");
    b = ToProto(s.skeleton);
    b.add_orientation(1);
    ExpectInvalid(FromProto(b).status(), "SkeletonBlock.orientation");
    b = ToProto(s.skeleton);
    b.mutable_joint()->RemoveLast();
    ExpectInvalid(FromProto(b).status(), "SkeletonBlock.joint");
    b = ToProto(s.skeleton);
    b.set_tracking(0, ambulo::v1::TRACKING_STATE_UNSPECIFIED);
    ExpectInvalid(FromProto(b).status(), "SkeletonBlock.tracking[0]");
    b = ToProto(s.skeleton);
    b.mutable_hand_state()->Set(1, static_cast<ambulo::v1::HandState>(42));
    ExpectInvalid(FromProto(b).status(), "SkeletonBlock.hand_state[1]");
  }
  {
    auto b = ToProto(s.hand);
    b.add_confidence(0.5f);
    ExpectInvalid(FromProto(b).status(), "HandBlock.confidence");
    b = ToProto(s.hand);
    b.add_position(0.5f);
    ExpectInvalid(FromProto(b).status(), "HandBlock.position");
  }
  {
    auto m = ToProto(s.meta);
    m.mutable_camera_up()->RemoveLast();
    ExpectInvalid(FromProto(m).status(), "SessionMetadata.camera_up");
    m = ToProto(s.meta);
    m.set_start_time("yesterday");
    ExpectInvalid(FromProto(m).status(), "SessionMetadata.start_time");
  }
  {
    auto p = ToProto(s);
    p.mutable_imus(1)->set_sensor_id("ghost");
    ExpectInvalid(FromProto(p).status(), "Session.imus[1].sensor_id");
    p = ToProto(s);
    p.mutable_imus(0)->add_t(1e9);
    ExpectInvalid(FromProto(p).status(), "Session.imus[0]: ImuBlock.values");
  }
}

}  // namespace
}  // namespace ambulo::storage::format

// Unit tests of the gateway's pure parts: metadata/chunk validation and the rate limiter.
#include <cmath>
#include <limits>
#include <string>

#include <gtest/gtest.h>

#include "gateway/rate_limiter.h"
#include "gateway/validation.h"
#include "storage/db/auth.h"

namespace ambulo::gateway {
namespace {

namespace v1 = ambulo::v1;

v1::SessionMetadata GoodMetadata() {
  v1::SessionMetadata m;
  m.set_format("ambulo-session/1");
  m.set_session_id("0f9a4c52-6a55-4c0e-9a8e-2b1d1d3c7e11");
  m.set_patient_id("P0001");
  m.set_start_time("2026-12-01T08:00:00Z");
  m.set_timezone("America/Los_Angeles");
  auto* s = m.add_sensors();
  s->set_id("right_wrist");
  s->set_location("right_wrist");
  s->set_rate_hz(100.0);
  s->set_file("imu/right_wrist.csv");
  return m;
}

v1::ChunkPayload ImuPayload(int frames) {
  v1::ChunkPayload p;
  auto* b = p.mutable_imu();
  b->set_sensor_id("right_wrist");
  for (int i = 0; i < frames; ++i) {
    b->add_t(i * 0.01);
    for (int c = 0; c < 6; ++c) b->add_values(static_cast<float>(c == 2 ? 9.81 : 0.01 * c));
  }
  return p;
}

TEST(ValidateMetadata, AcceptsTheFormatExample) { EXPECT_TRUE(ValidateMetadata(GoodMetadata()).ok()); }

TEST(ValidateMetadata, NamesTheBadField) {
  struct Case {
    void (*mutate)(v1::SessionMetadata&);
    const char* expected;
  };
  const Case cases[] = {
      {[](v1::SessionMetadata& m) { m.set_format("ambulo-session/2"); }, "metadata.format"},
      {[](v1::SessionMetadata& m) { m.set_session_id("not-a-uuid"); }, "metadata.session_id"},
      {[](v1::SessionMetadata& m) { m.set_start_time("yesterday"); }, "metadata.start_time"},
      {[](v1::SessionMetadata& m) { m.set_timezone(""); }, "metadata.timezone"},
      {[](v1::SessionMetadata& m) { m.clear_sensors(); }, "metadata.sensors"},
      {[](v1::SessionMetadata& m) { m.mutable_sensors(0)->set_location("elbow"); },
       "metadata.sensors[0].location: unknown location 'elbow'"},
      {[](v1::SessionMetadata& m) { m.mutable_sensors(0)->set_id("../x"); }, "metadata.sensors[0].id"},
      {[](v1::SessionMetadata& m) { *m.add_sensors() = m.sensors(0); }, "duplicate sensor id"},
      {[](v1::SessionMetadata& m) { m.add_camera_up(1.0); }, "metadata.camera_up"},
  };
  for (const auto& c : cases) {
    auto m = GoodMetadata();
    c.mutate(m);
    const auto s = ValidateMetadata(m);
    EXPECT_EQ(s.code(), motion::StatusCode::kInvalidArgument) << c.expected;
    EXPECT_NE(s.message().find(c.expected), std::string::npos) << s.message();
  }
}

TEST(IsUuid, ChecksTheCanonicalForm) {
  EXPECT_TRUE(IsUuid("0f9a4c52-6a55-4c0e-9a8e-2b1d1d3c7e11"));
  EXPECT_TRUE(IsUuid("0F9A4C52-6A55-4C0E-9A8E-2B1D1D3C7E11"));
  EXPECT_FALSE(IsUuid("0f9a4c52-6a55-4c0e-9a8e-2b1d1d3c7e1"));
  EXPECT_FALSE(IsUuid("0f9a4c52x6a55-4c0e-9a8e-2b1d1d3c7e11"));
  EXPECT_FALSE(IsUuid("0f9a4c52-6a55-4c0e-9a8e-2b1d1d3c7e1g"));
}

TEST(ValidateChunkPayload, SummarizesAValidImuChunk) {
  auto s = ValidateChunkPayload(ImuPayload(100), GoodMetadata(), 1000);
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_EQ(s->stream, "imu");
  EXPECT_EQ(s->sensor_id, "right_wrist");
  EXPECT_EQ(s->frames, 100u);
  EXPECT_TRUE(s->has_time);
  EXPECT_DOUBLE_EQ(s->t_first, 0.0);
  EXPECT_DOUBLE_EQ(s->t_last, 0.99);
}

TEST(ValidateChunkPayload, RejectsBadContentNamingStreamRowAndField) {
  const auto meta = GoodMetadata();
  {
    auto p = ImuPayload(20);
    p.mutable_imu()->set_values(12 * 6 + 5, std::numeric_limits<float>::quiet_NaN());
    auto s = ValidateChunkPayload(p, meta, 1000);
    ASSERT_FALSE(s.ok());
    EXPECT_NE(s.status().message().find("imu/right_wrist: frame 12: gz is not finite"),
              std::string::npos)
        << s.status().message();
  }
  {
    auto p = ImuPayload(20);
    p.mutable_imu()->set_t(7, 0.0);
    auto s = ValidateChunkPayload(p, meta, 1000);
    ASSERT_FALSE(s.ok());
    EXPECT_NE(s.status().message().find("backwards"), std::string::npos) << s.status().message();
  }
  {
    auto p = ImuPayload(20);
    p.mutable_imu()->add_values(1.0f);
    auto s = ValidateChunkPayload(p, meta, 1000);
    ASSERT_FALSE(s.ok());
    EXPECT_NE(s.status().message().find("unequal length"), std::string::npos);
  }
  {
    auto p = ImuPayload(20);
    p.mutable_imu()->set_sensor_id("left_wrist");
    auto s = ValidateChunkPayload(p, meta, 1000);
    ASSERT_FALSE(s.ok());
    EXPECT_NE(s.status().message().find("imu.sensor_id: unknown sensor 'left_wrist'"),
              std::string::npos);
  }
  {
    v1::ChunkPayload p;
    p.mutable_wifi()->add_t(1.0);
    p.mutable_wifi()->add_bssid("aa:bb:cc:dd:ee:ff");
    auto s = ValidateChunkPayload(p, meta, 1000);
    ASSERT_FALSE(s.ok());
    EXPECT_NE(s.status().message().find("wifi: columns of unequal length"), std::string::npos);
  }
  {
    v1::ChunkPayload p;
    auto s = ValidateChunkPayload(p, meta, 1000);
    EXPECT_EQ(s.status().code(), motion::StatusCode::kInvalidArgument);
  }
}

TEST(ValidateChunkPayload, EnforcesTheSampleLimit) {
  auto s = ValidateChunkPayload(ImuPayload(101), GoodMetadata(), 100);
  EXPECT_EQ(s.status().code(), motion::StatusCode::kResourceExhausted);
  EXPECT_NE(s.status().message().find("101 > limit 100"), std::string::npos);
}

TEST(VerifyChunkHash, DetectsAMismatch) {
  v1::Chunk c;
  c.set_payload(ImuPayload(3).SerializeAsString());
  c.set_content_sha256(storage::db::Sha256(c.payload()));
  EXPECT_TRUE(VerifyChunkHash(c).ok());
  c.mutable_payload()->back() ^= 1;
  EXPECT_NE(VerifyChunkHash(c).message().find("content_sha256: does not match"), std::string::npos);
  c.set_content_sha256("short");
  EXPECT_NE(VerifyChunkHash(c).message().find("expected 32 bytes"), std::string::npos);
}

TEST(RateLimiter, RefillsAtTheConfiguredRate) {
  RateLimiter limiter(2.0, 3.0);
  EXPECT_TRUE(limiter.Allow("d", 10.0));
  EXPECT_TRUE(limiter.Allow("d", 10.0));
  EXPECT_TRUE(limiter.Allow("d", 10.0));
  EXPECT_FALSE(limiter.Allow("d", 10.0));   // burst of 3 used up
  EXPECT_TRUE(limiter.Allow("other", 10.0));  // buckets are per key
  EXPECT_FALSE(limiter.Allow("d", 10.25));  // 0.5 tokens
  EXPECT_TRUE(limiter.Allow("d", 10.5));    // 1.0 token after 0.5 s at 2/s
  EXPECT_FALSE(limiter.Allow("d", 10.5));
}

TEST(RateLimiter, ZeroRateDisables) {
  RateLimiter limiter(0.0, 0.0);
  for (int i = 0; i < 1000; ++i) ASSERT_TRUE(limiter.Allow("d", 0.0));
}

}  // namespace
}  // namespace ambulo::gateway

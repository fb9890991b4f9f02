// clients/chunking: the upload plan is deterministic, ordered per stream, and lossless.
#include "clients/chunking.h"

#include <gtest/gtest.h>

#include <map>

#include "ambulo/v1/ingest.pb.h"
#include "clients/upload.h"
#include "motion/sim/simulator.h"
#include "storage/format/proto_convert.h"

namespace ambulo::cli {
namespace {

motion::Session TestSession(int sensors = 3, double minutes = 1.0) {
  motion::sim::SimParams p;
  p.seed = 5;
  p.patient = 2;
  p.num_sensors = sensors;
  p.session_minutes = minutes;
  p.sessions_per_day = 1;
  auto r = motion::sim::SimulatePatientDay(p);
  EXPECT_TRUE(r.ok()) << r.status().ToString();
  return r->front();
}

ambulo::v1::ChunkPayload Decode(const PlannedChunk& c) {
  ambulo::v1::ChunkPayload p;
  EXPECT_TRUE(p.ParseFromString(c.payload));
  return p;
}

TEST(Sha256, KnownVectors) {
  EXPECT_EQ(Hex(Sha256("abc")), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(Hex(Sha256("")), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
}

TEST(PlanChunks, SameSessionSamePlan) {
  const motion::Session s = TestSession();
  const ChunkPlan a = PlanChunks(s, 1000);
  const ChunkPlan b = PlanChunks(TestSession(), 1000);  // regenerated from the seed
  ASSERT_EQ(a.chunks.size(), b.chunks.size());
  for (std::size_t i = 0; i < a.chunks.size(); ++i) {
    EXPECT_EQ(a.chunks[i].seq, i);
    EXPECT_EQ(a.chunks[i].stream, b.chunks[i].stream);
    EXPECT_EQ(a.chunks[i].payload, b.chunks[i].payload);
    EXPECT_EQ(a.chunks[i].sha256, b.chunks[i].sha256);
    EXPECT_EQ(a.chunks[i].sha256, Sha256(a.chunks[i].payload));
    EXPECT_EQ(a.chunks[i].sha256.size(), 32u);
  }
  EXPECT_EQ(a.payload_bytes, b.payload_bytes);
}

TEST(PlanChunks, CountsAndStreamOrder) {
  const motion::Session s = TestSession(3, 1.0);
  const std::size_t n = 1500;
  const ChunkPlan plan = PlanChunks(s, n);
  std::vector<std::string> expected;
  std::uint64_t frames = 0;
  for (const auto& imu : s.imus) {
    frames += imu.num_frames();
    for (std::size_t k = 0; k < (imu.num_frames() + n - 1) / n; ++k) expected.push_back("imu/" + imu.sensor_id);
  }
  if (!s.wifi.empty()) expected.push_back("wifi");
  expected.push_back("audio");
  expected.push_back("labels");
  std::vector<std::string> got;
  for (const auto& c : plan.chunks) {
    got.push_back(c.stream);
    EXPECT_LE(c.rows, n);
    EXPECT_GT(c.rows, 0u);
  }
  EXPECT_EQ(got, expected);
  EXPECT_EQ(plan.imu_frames, frames);
}

TEST(PlanChunks, TimeNeverGoesBackWithinAStream) {
  const ChunkPlan plan = PlanChunks(TestSession(2, 2.0), 700);
  std::map<std::string, double> last_t;
  for (const auto& c : plan.chunks) {
    const auto p = Decode(c);
    if (!p.has_imu()) continue;
    ASSERT_GT(p.imu().t_size(), 0);
    auto it = last_t.find(c.stream);
    if (it != last_t.end()) {
      EXPECT_LE(it->second, p.imu().t(0)) << "seq " << c.seq;
    }
    last_t[c.stream] = p.imu().t(p.imu().t_size() - 1);
  }
  EXPECT_EQ(last_t.size(), 2u);
}

TEST(PlanChunks, ChunksReassembleTheSession) {
  const motion::Session s = TestSession(4, 1.0);
  const ChunkPlan plan = PlanChunks(s, 999);
  std::map<std::string, motion::ImuStream> imus;
  std::vector<motion::WifiObservation> wifi;
  std::vector<motion::Label> labels;
  motion::AudioFeatures audio;
  for (const auto& c : plan.chunks) {
    const auto p = Decode(c);
    if (p.has_imu()) {
      const auto* info = &s.meta.sensors[0];
      for (const auto& si : s.meta.sensors) {
        if (si.id == p.imu().sensor_id()) info = &si;
      }
      auto part = storage::format::FromProto(p.imu(), info->location, info->rate_hz);
      ASSERT_TRUE(part.ok()) << part.status().ToString();
      auto& imu = imus[info->id];
      if (imu.sensor_id.empty()) {
        imu = *part;
      } else {
        imu.t.insert(imu.t.end(), part->t.begin(), part->t.end());
        imu.data.insert(imu.data.end(), part->data.begin(), part->data.end());
      }
    } else if (p.has_wifi()) {
      auto w = storage::format::FromProto(p.wifi());
      ASSERT_TRUE(w.ok());
      wifi.insert(wifi.end(), w->begin(), w->end());
    } else if (p.has_audio()) {
      auto a = storage::format::FromProto(p.audio());
      ASSERT_TRUE(a.ok());
      audio.names = a->names;
      audio.t.insert(audio.t.end(), a->t.begin(), a->t.end());
      audio.values.insert(audio.values.end(), a->values.begin(), a->values.end());
    } else if (p.has_labels()) {
      for (const auto& l : p.labels().labels()) labels.push_back(storage::format::FromProto(l));
    }
  }
  ASSERT_EQ(imus.size(), s.imus.size());
  for (const auto& imu : s.imus) EXPECT_EQ(imus[imu.sensor_id], imu) << imu.sensor_id;
  EXPECT_EQ(wifi, s.wifi);
  EXPECT_EQ(audio, *s.audio);
  EXPECT_EQ(labels, s.labels);
}

TEST(PlanChunks, OneChangedSampleChangesOneChunk) {
  motion::Session s = TestSession(2, 1.0);
  const ChunkPlan before = PlanChunks(s, 1000);
  s.imus[1].frame(2500)[4] += 0.5f;  // sensor 1, frame 2500 -> its third chunk
  const ChunkPlan after = PlanChunks(s, 1000);
  ASSERT_EQ(before.chunks.size(), after.chunks.size());
  std::vector<std::uint64_t> changed;
  for (std::size_t i = 0; i < before.chunks.size(); ++i) {
    if (before.chunks[i].sha256 != after.chunks[i].sha256) changed.push_back(i);
  }
  const std::uint64_t sensor0_chunks = (s.imus[0].num_frames() + 999) / 1000;
  EXPECT_EQ(changed, (std::vector<std::uint64_t>{sensor0_chunks + 2}));
}

TEST(PlanChunks, ChunkSizeOfOneAndEmptyStreams) {
  motion::Session s = TestSession(1, 0.3);
  s.wifi.clear();
  s.audio.reset();
  s.labels.resize(1);
  s.imus[0].t.resize(3);
  s.imus[0].data.resize(18);
  const ChunkPlan plan = PlanChunks(s, 1);
  ASSERT_EQ(plan.chunks.size(), 4u);  // three frames, one label
  EXPECT_EQ(plan.chunks[3].stream, "labels");
  EXPECT_EQ(plan.imu_frames, 3u);
}

TEST(Backoff, GrowsExponentiallyWithBoundedJitter) {
  UploadOptions o;
  o.initial_backoff = std::chrono::milliseconds(100);
  o.max_backoff = std::chrono::milliseconds(1000);
  EXPECT_NEAR(BackoffDelay(o, 2, 1).count(), 100, 20);
  EXPECT_NEAR(BackoffDelay(o, 3, 1).count(), 200, 40);
  EXPECT_NEAR(BackoffDelay(o, 4, 1).count(), 400, 80);
  EXPECT_NEAR(BackoffDelay(o, 20, 1).count(), 1000, 200);
  EXPECT_EQ(BackoffDelay(o, 3, 7), BackoffDelay(o, 3, 7));  // deterministic
}

}  // namespace
}  // namespace ambulo::cli

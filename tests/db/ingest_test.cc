#include "storage/db/ingest.h"

#include <gtest/gtest.h>

#include <atomic>
#include <random>
#include <thread>

#include "storage/db/auth.h"
#include "storage/db/jobs.h"
#include "tests/db/db_env.h"

namespace ambulo::storage::db {
namespace {

using testing::DbTest;
using testing::MustConnect;

constexpr const char* kSession = "0f9a4c52-6a55-4c0e-9a8e-2b1d1d3c7e11";
constexpr const char* kMeta = R"({"format": "ambulo-session/1", "patient_id": "P0001",
  "sensors": [{"id": "right_wrist", "rate_hz": 100.0}]})";

ChunkRow MakeChunk(std::uint64_t seq, std::mt19937& rng, std::size_t bytes = 1200) {
  ChunkRow c;
  c.seq = seq;
  c.stream = "imu";
  c.sensor_id = "right_wrist";
  c.t_start = static_cast<double>(seq);
  c.t_end = static_cast<double>(seq) + 0.99;
  c.n_frames = 100;
  c.data.resize(bytes);
  for (char& ch : c.data) ch = static_cast<char>(rng());
  c.content_sha256 = Sha256(c.data);
  return c;
}

class IngestTest : public DbTest {
 protected:
  void SetUp() override {
    DbTest::SetUp();
    if (HasFatalFailure()) return;
    ASSERT_TRUE(CreateDevice(*conn_, {.patient_id = "P0001", .device_id = "D0001"}).ok());
    ASSERT_TRUE(CreateDevice(*conn_, {.patient_id = "P0002", .device_id = "D0002"}).ok());
  }
  void Begin() {
    motion::Status s =
        BeginSession(*conn_, {kSession, "P0001", "D0001", "2026-12-01T08:00:00Z", kMeta});
    ASSERT_TRUE(s.ok()) << s.ToString();
  }
  std::mt19937 rng_{42};
};

TEST_F(IngestTest, BeginSessionIsIdempotentForItsDeviceOnly) {
  Begin();
  Begin();  // same device, same metadata: fine
  // Key order and whitespace do not matter (jsonb comparison).
  const char* reordered =
      R"({"sensors":[{"rate_hz":100.0,"id":"right_wrist"}],"patient_id":"P0001",)"
      R"("format":"ambulo-session/1"})";
  EXPECT_TRUE(
      BeginSession(*conn_, {kSession, "P0001", "D0001", "2026-12-01T08:00:00Z", reordered}).ok());
  EXPECT_EQ(
      BeginSession(*conn_, {kSession, "P0002", "D0002", "2026-12-01T08:00:00Z", kMeta}).code(),
      motion::StatusCode::kAlreadyExists);
  EXPECT_EQ(BeginSession(*conn_, {kSession, "P0001", "D0001", "2026-12-01T08:00:00Z",
                                  R"({"format": "other"})"})
                .code(),
            motion::StatusCode::kFailedPrecondition);
  EXPECT_EQ(
      BeginSession(*conn_, {kSession, "P0001", "D0001", "2026-12-01T09:00:00Z", kMeta}).code(),
      motion::StatusCode::kFailedPrecondition);
  EXPECT_EQ(
      BeginSession(*conn_, {"not-a-uuid", "P0001", "D0001", "2026-12-01T08:00:00Z", kMeta}).code(),
      motion::StatusCode::kInvalidArgument);
  EXPECT_EQ(BeginSession(*conn_, {"1f9a4c52-6a55-4c0e-9a8e-2b1d1d3c7e11", "P0001", "D0001",
                                  "2026-12-01T08:00:00Z", "{broken"})
                .code(),
            motion::StatusCode::kInvalidArgument);
  EXPECT_EQ(BeginSession(*conn_, {"2f9a4c52-6a55-4c0e-9a8e-2b1d1d3c7e11", "P9999", "D0001",
                                  "2026-12-01T08:00:00Z", kMeta})
                .code(),
            motion::StatusCode::kFailedPrecondition);  // unknown patient
}

TEST_F(IngestTest, StoreChunksClassifiesStoredDuplicateAndConflict) {
  Begin();
  std::vector<ChunkRow> batch = {MakeChunk(0, rng_), MakeChunk(1, rng_), MakeChunk(2, rng_)};
  auto first = StoreChunks(*conn_, kSession, batch);
  ASSERT_TRUE(first.ok()) << first.status().ToString();
  EXPECT_EQ(first->outcomes, std::vector<ChunkOutcome>(3, ChunkOutcome::kStored));
  EXPECT_EQ(first->frames_stored, 300);
  EXPECT_EQ(first->bytes_stored, 3600);

  ChunkRow changed = batch[1];
  changed.data[0] = static_cast<char>(changed.data[0] + 1);
  changed.content_sha256 = Sha256(changed.data);
  std::vector<ChunkRow> second_batch = {batch[0], changed, MakeChunk(3, rng_), batch[0]};
  auto second = StoreChunks(*conn_, kSession, second_batch);
  ASSERT_TRUE(second.ok()) << second.status().ToString();
  EXPECT_EQ(second->outcomes,
            (std::vector<ChunkOutcome>{ChunkOutcome::kDuplicate, ChunkOutcome::kConflict,
                                       ChunkOutcome::kStored, ChunkOutcome::kDuplicate}));
  EXPECT_EQ(second->frames_stored, 100);

  // Repeats inside one new batch: first stored, same-hash repeat duplicate, other hash conflict.
  ChunkRow c4 = MakeChunk(4, rng_);
  ChunkRow c4b = MakeChunk(4, rng_);
  auto third = StoreChunks(*conn_, kSession, std::vector<ChunkRow>{c4, c4, c4b});
  ASSERT_TRUE(third.ok());
  EXPECT_EQ(third->outcomes,
            (std::vector<ChunkOutcome>{ChunkOutcome::kStored, ChunkOutcome::kDuplicate,
                                       ChunkOutcome::kConflict}));

  auto held = HeldSeqs(*conn_, kSession);
  ASSERT_TRUE(held.ok());
  EXPECT_EQ(*held, (std::vector<std::uint64_t>{0, 1, 2, 3, 4}));
  // The stored bytes are the first version, bit for bit.
  auto chunks = ReadChunks(*conn_, kSession);
  ASSERT_TRUE(chunks.ok());
  ASSERT_EQ(chunks->size(), 5u);
  EXPECT_EQ((*chunks)[1].data, batch[1].data);
  EXPECT_EQ((*chunks)[1].content_sha256, batch[1].content_sha256);
  EXPECT_EQ((*chunks)[4].data, c4.data);
  EXPECT_EQ((*chunks)[2].t_end, 2.99);
  EXPECT_EQ((*chunks)[2].sensor_id, "right_wrist");
  EXPECT_EQ(ChunkOutcomeName(ChunkOutcome::kDuplicate), "duplicate");
}

TEST_F(IngestTest, StoreChunksRejectsUnknownSessionAndBadRows) {
  std::vector<ChunkRow> batch = {MakeChunk(0, rng_)};
  EXPECT_EQ(StoreChunks(*conn_, kSession, batch).status().code(), motion::StatusCode::kNotFound);
  Begin();
  batch[0].stream = "video";  // not a stream of session-format.md
  EXPECT_EQ(StoreChunks(*conn_, kSession, batch).status().code(),
            motion::StatusCode::kFailedPrecondition);
  auto held = HeldSeqs(*conn_, kSession);
  ASSERT_TRUE(held.ok());
  EXPECT_TRUE(held->empty());
}

TEST_F(IngestTest, FinishEnqueuesExactlyOneJobOnlyWhenComplete) {
  Begin();
  std::vector<ChunkRow> batch;
  for (std::uint64_t s : {0, 1, 3}) batch.push_back(MakeChunk(s, rng_));
  ASSERT_TRUE(StoreChunks(*conn_, kSession, batch).ok());

  auto partial = FinishSession(*conn_, kSession, 4);
  ASSERT_TRUE(partial.ok()) << partial.status().ToString();
  EXPECT_FALSE(partial->complete);
  EXPECT_EQ(partial->missing, 1u);
  EXPECT_EQ(partial->job_id, 0);
  EXPECT_EQ(FinishSession(*conn_, kSession, 3).status().code(),
            motion::StatusCode::kFailedPrecondition);  // seq 3 held beyond a total of 3

  auto status = GetSessionStatus(*conn_, kSession);
  ASSERT_TRUE(status.ok()) << status.status().ToString();
  EXPECT_EQ(status->state, "receiving");
  EXPECT_EQ(status->total_chunks, 4u);
  EXPECT_EQ(status->frames, 300u);
  EXPECT_EQ(status->held_seqs, (std::vector<std::uint64_t>{0, 1, 3}));
  EXPECT_EQ(status->job_state, "");

  ASSERT_TRUE(StoreChunks(*conn_, kSession, std::vector<ChunkRow>{MakeChunk(2, rng_)}).ok());
  auto done = FinishSession(*conn_, kSession, 4);
  ASSERT_TRUE(done.ok());
  EXPECT_TRUE(done->complete);
  EXPECT_TRUE(done->newly_completed);
  EXPECT_GT(done->job_id, 0);
  auto again = FinishSession(*conn_, kSession, 4);
  ASSERT_TRUE(again.ok());
  EXPECT_TRUE(again->complete);
  EXPECT_FALSE(again->newly_completed);
  EXPECT_EQ(again->job_id, done->job_id);
  EXPECT_EQ(FinishSession(*conn_, kSession, 5).status().code(),
            motion::StatusCode::kFailedPrecondition);

  auto jobs = conn_->Query("SELECT count(*), min(kind), min(patient_id) FROM jobs");
  ASSERT_TRUE(jobs.ok());
  EXPECT_EQ(jobs->GetInt64(0, 0), 1);
  EXPECT_EQ(jobs->GetString(0, 1), "process_session");
  EXPECT_EQ(jobs->GetString(0, 2), "P0001");

  status = GetSessionStatus(*conn_, kSession);
  ASSERT_TRUE(status.ok());
  EXPECT_EQ(status->state, "complete");
  EXPECT_EQ(status->frames, 400u);
  EXPECT_EQ(status->bytes_stored, 4800u);
  EXPECT_EQ(status->job_state, "queued");
  EXPECT_EQ(status->job_id, done->job_id);
  EXPECT_EQ(status->start_time, "2026-12-01T08:00:00Z");
  EXPECT_NE(status->metadata_json.find("right_wrist"), std::string::npos);

  // A complete session still acknowledges duplicates but takes nothing new.
  std::vector<ChunkRow> dup = {batch[0]};
  auto d = StoreChunks(*conn_, kSession, dup);
  ASSERT_TRUE(d.ok());
  EXPECT_EQ(d->outcomes[0], ChunkOutcome::kDuplicate);
  EXPECT_EQ(
      StoreChunks(*conn_, kSession, std::vector<ChunkRow>{MakeChunk(9, rng_)}).status().code(),
      motion::StatusCode::kFailedPrecondition);
  EXPECT_EQ(GetSessionStatus(*conn_, "5f9a4c52-6a55-4c0e-9a8e-2b1d1d3c7e11").status().code(),
            motion::StatusCode::kNotFound);
}

TEST_F(IngestTest, ConcurrentUploadersOfTheSameChunksStoreEachOnce) {
  Begin();
  constexpr int kThreads = 8;
  constexpr int kChunks = 64;
  std::vector<ChunkRow> all;
  for (int s = 0; s < kChunks; ++s)
    all.push_back(MakeChunk(static_cast<std::uint64_t>(s), rng_, 200));
  std::atomic<int> stored{0}, duplicate{0}, errors{0};
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t) {
    threads.emplace_back([&, t] {
      auto conn = MustConnect(conninfo_);
      if (!conn) return;
      std::mt19937 local(static_cast<unsigned>(t));
      std::vector<ChunkRow> mine = all;
      std::shuffle(mine.begin(), mine.end(), local);
      for (int start = 0; start < kChunks; start += 8) {
        std::vector<ChunkRow> batch(mine.begin() + start, mine.begin() + start + 8);
        auto r = StoreChunks(*conn, kSession, batch);
        if (!r.ok()) {
          // ABORTED (a racing insert of the same seq) is retryable by contract.
          if (r.status().code() != motion::StatusCode::kAborted) ++errors;
          start -= 8;
          continue;
        }
        for (ChunkOutcome o : r->outcomes) {
          if (o == ChunkOutcome::kStored)
            ++stored;
          else if (o == ChunkOutcome::kDuplicate)
            ++duplicate;
          else
            ++errors;
        }
      }
    });
  }
  for (auto& th : threads) th.join();
  EXPECT_EQ(errors.load(), 0);
  EXPECT_EQ(stored.load(), kChunks);
  EXPECT_EQ(duplicate.load(), kChunks * (kThreads - 1));
  auto held = HeldSeqs(*conn_, kSession);
  ASSERT_TRUE(held.ok());
  EXPECT_EQ(held->size(), static_cast<std::size_t>(kChunks));
}

TEST_F(IngestTest, ConcurrentFinishCompletesOnce) {
  Begin();
  std::vector<ChunkRow> batch;
  for (std::uint64_t s = 0; s < 4; ++s) batch.push_back(MakeChunk(s, rng_));
  ASSERT_TRUE(StoreChunks(*conn_, kSession, batch).ok());
  std::atomic<int> newly{0}, complete{0};
  std::vector<std::int64_t> job_ids(6);
  std::vector<std::thread> threads;
  for (int t = 0; t < 6; ++t) {
    threads.emplace_back([&, t] {
      auto conn = MustConnect(conninfo_);
      if (!conn) return;
      auto r = FinishSession(*conn, kSession, 4);
      if (!r.ok()) return;
      complete += r->complete ? 1 : 0;
      newly += r->newly_completed ? 1 : 0;
      job_ids[static_cast<std::size_t>(t)] = r->job_id;
    });
  }
  for (auto& th : threads) th.join();
  EXPECT_EQ(complete.load(), 6);
  EXPECT_EQ(newly.load(), 1);
  for (std::int64_t id : job_ids) EXPECT_EQ(id, job_ids[0]);
  auto depth = QueueDepth(*conn_, "process_session");
  ASSERT_TRUE(depth.ok());
  EXPECT_EQ(*depth, 1);
}

TEST_F(IngestTest, ForEachChunkPagesInSeqOrder) {
  Begin();
  std::vector<ChunkRow> batch;
  for (std::uint64_t s : {5, 0, 3, 1, 4, 2, 6}) batch.push_back(MakeChunk(s, rng_, 64));
  ASSERT_TRUE(StoreChunks(*conn_, kSession, batch).ok());
  std::vector<std::uint64_t> seen;
  ASSERT_TRUE(ForEachChunk(
                  *conn_, kSession,
                  [&](const StoredChunk& c) {
                    seen.push_back(c.seq);
                    EXPECT_EQ(c.content_sha256, Sha256(c.data));
                    return motion::Status::Ok();
                  },
                  /*batch=*/2)
                  .ok());
  EXPECT_EQ(seen, (std::vector<std::uint64_t>{0, 1, 2, 3, 4, 5, 6}));
  // The callback's error stops the iteration and is returned.
  int calls = 0;
  motion::Status s = ForEachChunk(*conn_, kSession, [&](const StoredChunk&) {
    return ++calls == 3 ? motion::DataLoss("stop") : motion::Status::Ok();
  });
  EXPECT_EQ(s.code(), motion::StatusCode::kDataLoss);
  EXPECT_EQ(calls, 3);
}

TEST_F(IngestTest, CallerTransactionControlsDurability) {
  Begin();
  {
    auto tx = Transaction::Begin(*conn_);
    ASSERT_TRUE(tx.ok());
    ASSERT_TRUE(StoreChunks(*conn_, kSession, std::vector<ChunkRow>{MakeChunk(0, rng_)}).ok());
    // Rolled back: the chunk must not count as held.
  }
  auto held = HeldSeqs(*conn_, kSession);
  ASSERT_TRUE(held.ok());
  EXPECT_TRUE(held->empty());
}

}  // namespace
}  // namespace ambulo::storage::db

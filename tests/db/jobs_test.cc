#include "storage/db/jobs.h"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <mutex>
#include <set>
#include <thread>

#include "tests/db/db_env.h"

namespace ambulo::storage::db {
namespace {

using testing::DbTest;
using testing::MustConnect;
using JobsTest = DbTest;

void SleepS(double s) { std::this_thread::sleep_for(std::chrono::duration<double>(s)); }

TEST_F(JobsTest, ClaimCompleteLifecycleAndKindFilter) {
  auto a = Enqueue(*conn_, {.kind = "alpha", .payload_json = R"({"x": 1})"});
  auto b = Enqueue(*conn_, {.kind = "beta"});
  ASSERT_TRUE(a.ok() && b.ok()) << a.status().ToString();
  auto depth = QueueDepth(*conn_);
  ASSERT_TRUE(depth.ok());
  EXPECT_EQ(*depth, 2);

  auto claimed = Claim(*conn_, "w1", {"beta"}, 30);
  ASSERT_TRUE(claimed.ok()) << claimed.status().ToString();
  ASSERT_TRUE(claimed->has_value());
  EXPECT_EQ((*claimed)->job_id, *b);
  EXPECT_EQ((*claimed)->state, "running");
  EXPECT_EQ((*claimed)->attempts, 1);
  EXPECT_EQ((*claimed)->lease_owner, "w1");
  auto none = Claim(*conn_, "w1", {"beta", "gamma"}, 30);
  ASSERT_TRUE(none.ok());
  EXPECT_FALSE(none->has_value());

  EXPECT_TRUE(Heartbeat(*conn_, *b, "w1", 30).ok());
  EXPECT_EQ(Heartbeat(*conn_, *b, "w2", 30).code(), motion::StatusCode::kFailedPrecondition);
  EXPECT_EQ(Complete(*conn_, 999999, "w1").code(), motion::StatusCode::kNotFound);
  ASSERT_TRUE(Complete(*conn_, *b, "w1").ok());
  EXPECT_EQ(Complete(*conn_, *b, "w1").code(), motion::StatusCode::kFailedPrecondition);
  auto job = GetJob(*conn_, *b);
  ASSERT_TRUE(job.ok());
  EXPECT_EQ(job->state, "done");

  auto any = Claim(*conn_, "w1", {}, 30);
  ASSERT_TRUE(any.ok());
  ASSERT_TRUE(any->has_value());
  EXPECT_EQ((*any)->job_id, *a);
  EXPECT_EQ((*any)->payload_json, R"({"x": 1})");
  depth = QueueDepth(*conn_);
  ASSERT_TRUE(depth.ok());
  EXPECT_EQ(*depth, 0);
}

TEST_F(JobsTest, EightConcurrentWorkersNeverClaimAJobTwice) {
  constexpr int kJobs = 240;
  constexpr int kWorkers = 8;
  for (int i = 0; i < kJobs; ++i) ASSERT_TRUE(Enqueue(*conn_, {.kind = "work"}).ok());
  std::mutex mu;
  std::multiset<std::int64_t> claimed;
  std::atomic<int> errors{0};
  std::vector<std::thread> threads;
  for (int w = 0; w < kWorkers; ++w) {
    threads.emplace_back([&, w] {
      auto conn = MustConnect(conninfo_);
      if (!conn) return;
      const std::string me = "worker-" + std::to_string(w);
      while (true) {
        auto job = Claim(*conn, me, {"work"}, 60);
        if (!job.ok()) {
          ++errors;
          return;
        }
        if (!job->has_value()) return;
        {
          std::lock_guard<std::mutex> lock(mu);
          claimed.insert((*job)->job_id);
        }
        if (!Complete(*conn, (*job)->job_id, me).ok()) ++errors;
      }
    });
  }
  for (auto& t : threads) t.join();
  EXPECT_EQ(errors.load(), 0);
  EXPECT_EQ(claimed.size(), static_cast<std::size_t>(kJobs));
  EXPECT_EQ(std::set<std::int64_t>(claimed.begin(), claimed.end()).size(),
            static_cast<std::size_t>(kJobs));
  auto done = conn_->Query("SELECT count(*) FROM jobs WHERE state = 'done' AND attempts = 1");
  ASSERT_TRUE(done.ok());
  EXPECT_EQ(done->GetInt64(0, 0), kJobs);
}

TEST_F(JobsTest, ExpiredLeaseIsReclaimedAndTheOldOwnerLosesIt) {
  auto id = Enqueue(*conn_, {.kind = "work"});
  ASSERT_TRUE(id.ok());
  auto first = Claim(*conn_, "dying", {}, 0.2);
  ASSERT_TRUE(first.ok() && first->has_value());
  auto early = Claim(*conn_, "other", {}, 30);
  ASSERT_TRUE(early.ok());
  EXPECT_FALSE(early->has_value());  // lease still valid
  SleepS(0.35);
  auto second = Claim(*conn_, "other", {}, 30);
  ASSERT_TRUE(second.ok());
  ASSERT_TRUE(second->has_value());
  EXPECT_EQ((*second)->job_id, *id);
  EXPECT_EQ((*second)->attempts, 2);
  EXPECT_EQ(Complete(*conn_, *id, "dying").code(), motion::StatusCode::kFailedPrecondition);
  EXPECT_TRUE(Complete(*conn_, *id, "other").ok());
}

TEST_F(JobsTest, FailuresBackOffExponentiallyAndEndFailed) {
  auto id = Enqueue(*conn_, {.kind = "flaky", .max_attempts = 3});
  ASSERT_TRUE(id.ok());
  const RetryPolicy policy{.base_s = 0.1, .max_backoff_s = 0.3};
  std::vector<double> delays;
  for (int attempt = 1; attempt <= 3; ++attempt) {
    std::optional<Job> job;
    for (int wait = 0; wait < 100 && !job; ++wait) {
      auto c = Claim(*conn_, "w", {"flaky"}, 30);
      ASSERT_TRUE(c.ok());
      job = *c;
      if (!job) SleepS(0.02);
    }
    ASSERT_TRUE(job.has_value()) << "attempt " << attempt;
    EXPECT_EQ(job->attempts, attempt);
    auto state = Fail(*conn_, *id, "w", "boom " + std::to_string(attempt), policy);
    ASSERT_TRUE(state.ok()) << state.status().ToString();
    EXPECT_EQ(*state, attempt < 3 ? "queued" : "failed");
    if (attempt < 3) {
      // Not eligible again before its backoff passed.
      auto immediately = Claim(*conn_, "w", {"flaky"}, 30);
      ASSERT_TRUE(immediately.ok());
      EXPECT_FALSE(immediately->has_value());
      auto r = conn_->Query(
          "SELECT EXTRACT(EPOCH FROM run_after - updated_at)::float8 FROM jobs "
          "WHERE job_id = $1",
          Params().Int8(*id));
      ASSERT_TRUE(r.ok());
      delays.push_back(r->GetDouble(0, 0));
    }
  }
  ASSERT_EQ(delays.size(), 2u);
  EXPECT_NEAR(delays[0], 0.2, 1e-6);  // base * 2^1
  EXPECT_NEAR(delays[1], 0.3, 1e-6);  // base * 2^2 = 0.4, capped at 0.3
  auto job = GetJob(*conn_, *id);
  ASSERT_TRUE(job.ok());
  EXPECT_EQ(job->state, "failed");
  EXPECT_EQ(job->last_error, "boom 3");
  auto more = Claim(*conn_, "w", {"flaky"}, 30);
  ASSERT_TRUE(more.ok());
  EXPECT_FALSE(more->has_value());
}

TEST_F(JobsTest, LeaseExpiringOnTheLastAttemptFailsTheJob) {
  auto id = Enqueue(*conn_, {.kind = "work", .max_attempts = 1});
  ASSERT_TRUE(id.ok());
  auto c = Claim(*conn_, "dying", {}, 0.1);
  ASSERT_TRUE(c.ok() && c->has_value());
  SleepS(0.25);
  auto again = Claim(*conn_, "other", {}, 30);
  ASSERT_TRUE(again.ok());
  EXPECT_FALSE(again->has_value());
  auto job = GetJob(*conn_, *id);
  ASSERT_TRUE(job.ok());
  EXPECT_EQ(job->state, "failed");
  EXPECT_NE(job->last_error.find("lease expired"), std::string::npos) << job->last_error;
}

TEST_F(JobsTest, OldestQueuedAgeCountsOnlyEligibleJobs) {
  auto empty = OldestQueuedAgeSeconds(*conn_);
  ASSERT_TRUE(empty.ok());
  EXPECT_EQ(*empty, 0.0);
  ASSERT_TRUE(Enqueue(*conn_, {.kind = "later", .delay_s = 3600}).ok());
  auto later = OldestQueuedAgeSeconds(*conn_);
  ASSERT_TRUE(later.ok());
  EXPECT_EQ(*later, 0.0);
  ASSERT_TRUE(Enqueue(*conn_, {.kind = "now"}).ok());
  SleepS(0.15);
  auto age = OldestQueuedAgeSeconds(*conn_, "now");
  ASSERT_TRUE(age.ok());
  EXPECT_GE(*age, 0.1);
  EXPECT_LT(*age, 30.0);
  auto depth = QueueDepth(*conn_, "later");
  ASSERT_TRUE(depth.ok());
  EXPECT_EQ(*depth, 1);
}

TEST_F(JobsTest, ClaimQueryCanUseTheLiveJobsIndex) {
  // Seq scans off: the plan shows whether the partial index of migration 0002 is applicable to
  // Claim's predicate (the planner must prove it implies state IN ('queued', 'running')).
  ASSERT_TRUE(conn_->Exec("SET enable_seqscan = off").ok());
  auto r = conn_->Query(
      "EXPLAIN SELECT job_id FROM jobs WHERE ((state = 'queued' AND run_after <= now()) "
      "OR (state = 'running' AND lease_expires_at < now() AND attempts < max_attempts)) "
      "ORDER BY run_after, job_id LIMIT 1 FOR UPDATE SKIP LOCKED");
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  std::string plan;
  for (int i = 0; i < r->rows(); ++i) plan += r->GetString(i, 0) + "\n";
  EXPECT_NE(plan.find("jobs_eligible_idx"), std::string::npos) << plan;
}

}  // namespace
}  // namespace ambulo::storage::db

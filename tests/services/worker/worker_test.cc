// The pipeline worker against a real throwaway PostgreSQL: sessions stored as the gateway stores
// them, processed by in-process Workers and by the real ambulo-worker binary.
//  - no services configured: the job ends done, every step records why it was skipped, the
//    data-quality rows are written;
//  - a service that is down: the job retries with backoff and ends 'failed' with the reason;
//  - two workers (x2 threads) on many jobs: every job is processed exactly once;
//  - SIGKILL of a worker binary mid-job: a second worker finishes the job, nothing duplicated;
//  - reprocess: the job is re-run and its results replaced, not duplicated.
#include <gtest/gtest.h>
#include <signal.h>

#include <filesystem>
#include <thread>

#include <nlohmann/json.hpp>
#include <prometheus/registry.h>

#include "services/worker/worker.h"
#include "storage/db/results.h"
#include "tests/cli/subprocess.h"
#include "tests/services/worker/pipeline_testing.h"

namespace ambulo::services::worker {
namespace {

namespace fs = std::filesystem;
namespace db = ambulo::storage::db;
namespace pt = ambulo::pipeline_testing;
using json = nlohmann::json;
using namespace std::chrono_literals;

const fs::path kBinDir = AMBULO_BIN_DIR;

class WorkerTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { pg_ = new db::ThrowawayPostgres(); }
  static void TearDownTestSuite() {
    delete pg_;
    pg_ = nullptr;
  }
  void SetUp() override {
    ASSERT_TRUE(pg_->ok()) << pg_->status().ToString();
    static int n = 0;
    std::string err;
    url_ = pt::MigratedDatabase(*pg_, "worker_" + std::to_string(++n), &err);
    ASSERT_FALSE(url_.empty()) << err;
    conn_ = std::move(db::Connection::Open(url_)).value();
  }
  WorkerOptions Options(const std::string& id) {
    WorkerOptions o;
    o.database_url = url_;
    o.worker_id = id;
    o.lease_s = 5;
    o.poll_s = 0.05;
    o.retry.base_s = 0.02;
    o.retry.max_backoff_s = 0.2;
    return o;
  }
  std::int64_t Store(int patient, int index, double minutes = 0.5, int sensors = 1) {
    auto job = pt::StoreSession(*conn_, pt::SimulatedSession(patient, index, minutes, sensors));
    EXPECT_TRUE(job.ok()) << job.status().ToString();
    return job.ok() ? *job : 0;
  }
  static db::ThrowawayPostgres* pg_;
  std::string url_;
  std::unique_ptr<db::Connection> conn_;
};
db::ThrowawayPostgres* WorkerTest::pg_ = nullptr;

TEST_F(WorkerTest, WithoutServicesRecordsSkippedStepsAndQuality) {
  const std::int64_t job = Store(1, 0, 0.5, 2);
  prometheus::Registry reg;
  Worker w(Options("w1"), reg);
  auto ran = w.RunOne();
  ASSERT_TRUE(ran.ok()) << ran.status().ToString();
  ASSERT_TRUE(*ran);
  const db::Job j = *db::GetJob(*conn_, job);
  EXPECT_EQ(j.state, "done") << j.last_error;
  const json result = json::parse(*db::GetJobResult(*conn_, job));
  std::map<std::string, std::string> status;
  for (const auto& s : result["steps"]) status[s["step"]] = s["status"];
  EXPECT_EQ(status["context"], "skipped");
  EXPECT_EQ(status["activity"], "skipped");
  EXPECT_EQ(status["clinical"], "ok");
  EXPECT_NE(result.dump().find("no context service configured"), std::string::npos);
  // Two IMUs + wifi + audio of the simulated session.
  const auto counts = *db::CountSessionResults(*conn_, j.session_id);
  EXPECT_GE(counts.at("session_quality"), 2);
  auto q = conn_->Query(
      "SELECT frames, nominal_rate_hz, effective_rate_hz FROM session_quality "
      "WHERE session_id = $1::uuid AND stream LIKE 'imu/%' ORDER BY stream LIMIT 1",
      db::Params().Text(j.session_id));
  ASSERT_TRUE(q.ok() && q->rows() == 1);
  EXPECT_GT(q->GetInt64(0, 0), 2000);  // 30 s at 100 Hz minus dropouts
  EXPECT_NEAR(std::stod(q->GetString(0, 1)), 100.0, 1e-9);
  EXPECT_NEAR(std::stod(q->GetString(0, 2)), 100.0, 2.0);
  // Nothing more to do.
  EXPECT_FALSE(*w.RunOne());
}

TEST_F(WorkerTest, MissingModelIsAStepStatusNotAFailure) {
  const std::int64_t job = Store(2, 0);
  prometheus::Registry reg;
  WorkerOptions o = Options("w1");
  o.context_addr = "127.0.0.1:1";  // never called: there is no context model
  o.activity_addr = "127.0.0.1:1";
  Worker w(o, reg);
  ASSERT_TRUE(*w.RunOne());
  EXPECT_EQ(db::GetJob(*conn_, job)->state, "done");
  const std::string result = *db::GetJobResult(*conn_, job);
  EXPECT_NE(result.find("no active context model"), std::string::npos) << result;
  EXPECT_NE(result.find("no active activity model"), std::string::npos) << result;
}

TEST_F(WorkerTest, FailingServiceRetriesThenFailsWithReason) {
  const std::int64_t job = Store(3, 0);
  db::NewModel m;
  m.kind = kContextModelKind;
  m.version = "test-context";
  m.payload = "x";
  const std::int64_t id = *db::StoreModel(*conn_, m);
  ASSERT_TRUE(db::ActivateModel(*conn_, id).ok());
  prometheus::Registry reg;
  WorkerOptions o = Options("w1");
  o.context_addr = "127.0.0.1:" + std::to_string(db::PickFreePort());  // nobody listens
  o.pipeline.rpc_timeout_s = 2;
  Worker w(o, reg);
  w.Start();
  const db::Job j = pt::WaitJob(*conn_, job, "failed", 60s);
  w.Stop();
  EXPECT_EQ(j.state, "failed");
  EXPECT_EQ(j.attempts, j.max_attempts);
  EXPECT_NE(j.last_error.find("context service"), std::string::npos) << j.last_error;
  EXPECT_NE(j.last_error.find("UNAVAILABLE"), std::string::npos) << j.last_error;
  // Nothing was written for the session.
  EXPECT_EQ(pt::Count(*conn_, "SELECT count(*) FROM session_quality WHERE session_id = $1::uuid",
                      j.session_id),
            0);
}

TEST_F(WorkerTest, TwoWorkersNeverProcessOneJob) {
  std::vector<std::int64_t> jobs;
  for (int i = 0; i < 8; ++i) jobs.push_back(Store(10 + i % 3, i));
  prometheus::Registry reg1, reg2;
  WorkerOptions o1 = Options("wa"), o2 = Options("wb");
  o1.concurrency = o2.concurrency = 2;
  Worker a(o1, reg1), b(o2, reg2);
  a.Start();
  b.Start();
  for (std::int64_t id : jobs) {
    EXPECT_EQ(pt::WaitJob(*conn_, id, "done", 60s).state, "done");
  }
  a.Stop();
  b.Stop();
  std::map<std::string, int> by_worker;
  for (std::int64_t id : jobs) {
    const db::Job j = *db::GetJob(*conn_, id);
    EXPECT_EQ(j.attempts, 1) << "job " << id << " was claimed more than once";
    by_worker[json::parse(*db::GetJobResult(*conn_, id))["worker_id"].get<std::string>()]++;
  }
  int total = 0;
  for (const auto& [w, n] : by_worker) total += n;
  EXPECT_EQ(total, 8);
}

TEST_F(WorkerTest, KilledWorkerBinaryMidJobIsFinishedByAnotherWithoutDuplicates) {
  const std::int64_t job = Store(4, 0, 0.5, 2);
  const fs::path dir = fs::temp_directory_path() / ("ambulo_worker_kill_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  cli::testing::Child victim({(kBinDir / "ambulo-worker").string(), "--database-url", url_,
                              "--worker-id", "victim", "--lease-s", "1", "--poll-s", "0.05",
                              "--pause-before-commit-s", "60", "--metrics-port", "0", "--port",
                              "0", "--log-level", "warn"},
                             dir, "victim");
  const db::Job running = pt::WaitJob(*conn_, job, "running", 30s);
  ASSERT_EQ(running.state, "running") << victim.Stderr();
  ASSERT_EQ(running.lease_owner, "victim");
  std::this_thread::sleep_for(300ms);  // let it reach the pause (results computed, not written)
  victim.Kill(SIGKILL);
  victim.Wait();
  prometheus::Registry reg;
  Worker rescuer(Options("rescuer"), reg);
  rescuer.Start();
  const db::Job done = pt::WaitJob(*conn_, job, "done", 30s);
  rescuer.Stop();
  EXPECT_EQ(done.state, "done") << done.last_error;
  EXPECT_EQ(done.attempts, 2);
  EXPECT_EQ(json::parse(*db::GetJobResult(*conn_, job))["worker_id"], "rescuer");
  const auto counts = *db::CountSessionResults(*conn_, done.session_id);
  // One row per stream, exactly once.
  EXPECT_EQ(counts.at("session_quality"),
            pt::Count(*conn_,
                      "SELECT count(DISTINCT stream) FROM session_quality WHERE session_id = $1::uuid",
                      done.session_id));
  EXPECT_GE(counts.at("session_quality"), 2);
  fs::remove_all(dir);
}

TEST_F(WorkerTest, ReprocessReplacesResults) {
  const std::int64_t job = Store(5, 0);
  prometheus::Registry reg;
  Worker w(Options("w1"), reg);
  ASSERT_TRUE(*w.RunOne());
  const std::string sid = db::GetJob(*conn_, job)->session_id;
  const auto before = *db::CountSessionResults(*conn_, sid);
  db::ReprocessFilter f;
  f.patient_id = motion::sim::PatientId(5);
  EXPECT_EQ(*db::RequeueSessions(*conn_, f), 1);
  EXPECT_EQ(db::GetJob(*conn_, job)->state, "queued");
  ASSERT_TRUE(*w.RunOne());
  const db::Job j = *db::GetJob(*conn_, job);
  EXPECT_EQ(j.state, "done");
  EXPECT_EQ(j.attempts, 1);  // requeue resets the attempts
  EXPECT_EQ(*db::CountSessionResults(*conn_, sid), before);
  // Filters: another patient's sessions are not touched; a study needs enrolled patients.
  f.patient_id = "P9999";
  EXPECT_EQ(*db::RequeueSessions(*conn_, f), 0);
  EXPECT_FALSE(db::RequeueSessions(*conn_, db::ReprocessFilter{}).ok());
}

TEST_F(WorkerTest, CorruptStoredSessionFailsAtOnce) {
  const std::int64_t job = Store(6, 0);
  const std::string sid = db::GetJob(*conn_, job)->session_id;
  ASSERT_TRUE(conn_->Query("UPDATE raw_chunks SET data = '\\x00ff'::bytea WHERE session_id = $1::uuid "
                           "AND seq = 0",
                           db::Params().Text(sid))
                  .ok());
  prometheus::Registry reg;
  Worker w(Options("w1"), reg);
  ASSERT_TRUE(*w.RunOne());
  const db::Job j = *db::GetJob(*conn_, job);
  EXPECT_EQ(j.state, "failed");
  EXPECT_EQ(j.attempts, 1);
  EXPECT_NE(j.last_error.find("chunk 0"), std::string::npos) << j.last_error;
}

TEST(ImmobilityAlerts, RunsSpanSessionsAndAlertOnceWhereTheThresholdIsCrossed) {
  motion::clinical::ImmobilityParams p;
  p.max_still_s = 120;
  p.contexts = {"patient_room"};
  const std::vector<db::ActivityBoutRow> prior = {{-100, -10, "lying_down", "patient_room", 0.9, "{}"}};
  const std::vector<db::ActivityBoutRow> current = {{0, 50, "sleeping", "patient_room", 0.9, "{}"}};
  const auto a = ImmobilityAlerts(prior, current, p);
  ASSERT_EQ(a.size(), 1u);
  EXPECT_EQ(a[0].kind, "immobility");
  EXPECT_DOUBLE_EQ(a[0].at_s, 20);
  EXPECT_DOUBLE_EQ(a[0].evidence_start_s, -100);
  EXPECT_DOUBLE_EQ(a[0].evidence_end_s, 50);
  EXPECT_NE(a[0].detail_json.find("\"message\""), std::string::npos);
  // Crossed already in the earlier session: that session's alert, not this one's.
  const std::vector<db::ActivityBoutRow> long_prior = {{-500, -10, "lying_down", "patient_room", 1, "{}"}};
  EXPECT_TRUE(ImmobilityAlerts(long_prior, current, p).empty());
  // Without the earlier bouts this session alone is too short.
  EXPECT_TRUE(ImmobilityAlerts({}, current, p).empty());
}

}  // namespace
}  // namespace ambulo::services::worker

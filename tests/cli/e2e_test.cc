// End-to-end: the real `ambulo` CLI against the real `ambulo-gateway` over a throwaway PostgreSQL
// (issue 2, point 8): device add, upload, status, export equal to the input; and the kill test:
// SIGKILL the gateway in the middle of an upload, restart it, resume, and check that the export
// equals the input and that no chunk was stored twice.
//
// The binaries come from AMBULO_BIN_DIR (the build's bin/ directory, a compile definition). A
// missing gateway binary is a test failure, not a skip.
#include <gtest/gtest.h>
#include <libpq-fe.h>

#include <chrono>
#include <filesystem>
#include <thread>

#include <nlohmann/json.hpp>

#include "clients/chunking.h"
#include "motion/sim/simulator.h"
#include "services/common/health_client.h"
#include "storage/db/pg_cluster.h"
#include "storage/format/session_dir.h"
#include "tests/cli/subprocess.h"

namespace ambulo::cli {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;
using testing::Child;
using testing::RunResult;

const fs::path kBinDir = AMBULO_BIN_DIR;

fs::path Bin(const std::string& name) { return kBinDir / name; }

// A session of `patient` with `sensors` IMUs, `minutes` long.
motion::Session SimulatedSession(int patient, int sensors, double minutes) {
  motion::sim::SimParams p;
  p.seed = 2026;
  p.patient = patient;
  p.num_sensors = sensors;
  p.session_minutes = minutes;
  p.sessions_per_day = 1;
  auto r = motion::sim::SimulatePatientDay(p);
  EXPECT_TRUE(r.ok()) << r.status().ToString();
  return r->front();
}

class GatewayProcess {
 public:
  GatewayProcess(const fs::path& dir, std::string database_url)
      : dir_(dir), database_url_(std::move(database_url)) {}

  // Starts the gateway (on `port`, 0 = any) and waits until it is healthy.
  void Start(int port = 0) {
    const fs::path port_file = dir_ / "gateway.ports.json";
    fs::remove(port_file);
    child_ = std::make_unique<Child>(
        std::vector<std::string>{Bin("ambulo-gateway").string(), "--host", "127.0.0.1", "--port",
                                 std::to_string(port), "--http-port", "0", "--metrics-port", "0",
                                 "--database-url", database_url_, "--admin-token-file",
                                 (dir_ / "admin.token").string(), "--port-file",
                                 port_file.string(), "--log-level", "warn"},
        dir_, "gateway");
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
    while (!fs::exists(port_file) && std::chrono::steady_clock::now() < deadline) {
      ASSERT_TRUE(child_->Running()) << "gateway exited: " << child_->Stderr();
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    ASSERT_TRUE(fs::exists(port_file)) << "no port file; gateway stderr: " << child_->Stderr();
    port_ = json::parse(testing::Slurp(port_file))["grpc"].get<int>();
    const motion::Status health =
        services::WaitHealthy(address(), "", std::chrono::seconds(10));
    ASSERT_TRUE(health.ok()) << health.ToString();
  }
  void Kill() {
    child_->Kill(SIGKILL);
    child_->Wait();
  }
  std::string address() const { return "127.0.0.1:" + std::to_string(port_); }
  int port() const { return port_; }
  std::string admin_token() const {
    std::string t = testing::Slurp(dir_ / "admin.token");
    while (!t.empty() && (t.back() == '\n' || t.back() == ' ')) t.pop_back();
    return t;
  }

 private:
  fs::path dir_;
  std::string database_url_;
  std::unique_ptr<Child> child_;
  int port_ = 0;
};

class CliEndToEnd : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(fs::exists(Bin("ambulo"))) << "missing " << Bin("ambulo");
    ASSERT_TRUE(fs::exists(Bin("ambulo-gateway")))
        << "missing " << Bin("ambulo-gateway") << ": build the ambulo-gateway target";
    ASSERT_TRUE(pg_.ok()) << pg_.status().ToString();
    ASSERT_TRUE(pg_.cluster().EnsureDatabase("ambulo").ok());
    dir_ = fs::temp_directory_path() /
           ("ambulo-cli-e2e-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    gateway_ = std::make_unique<GatewayProcess>(dir_, pg_.ConnInfo("ambulo"));
    gateway_->Start();
  }
  void TearDown() override {
    gateway_.reset();
    if (!HasFailure()) fs::remove_all(dir_);
  }

  RunResult Ambulo(std::vector<std::string> args) {
    args.insert(args.begin(), Bin("ambulo").string());
    return testing::Run(args, dir_, "ambulo");
  }

  // `ambulo device add` for `patient`; returns the device token.
  std::string AddDevice(const std::string& patient) {
    const RunResult r = Ambulo({"device", "add", "--patient", patient, "--gateway",
                                gateway_->address(), "--admin-token", gateway_->admin_token(),
                                "--json"});
    EXPECT_EQ(r.exit_code, 0) << r.err;
    const json j = json::parse(r.out, nullptr, false);
    EXPECT_TRUE(j.is_object()) << r.out;
    if (!j.is_object()) return "";
    EXPECT_EQ(j["patient_id"], patient);
    EXPECT_FALSE(j["device_id"].get<std::string>().empty());
    return j["token"].get<std::string>();
  }

  // Row count and distinct seqs of the session in raw_chunks.
  std::pair<long, long> StoredChunks(const std::string& session_id) {
    PGconn* conn = PQconnectdb(pg_.ConnInfo("ambulo").c_str());
    EXPECT_EQ(PQstatus(conn), CONNECTION_OK) << PQerrorMessage(conn);
    const char* params[1] = {session_id.c_str()};
    PGresult* r = PQexecParams(conn,
                               "SELECT count(*), count(DISTINCT seq) FROM raw_chunks "
                               "WHERE session_id = $1::uuid",
                               1, nullptr, params, nullptr, nullptr, 0);
    std::pair<long, long> out{-1, -1};
    if (PQresultStatus(r) == PGRES_TUPLES_OK && PQntuples(r) == 1) {
      out = {std::atol(PQgetvalue(r, 0, 0)), std::atol(PQgetvalue(r, 0, 1))};
    } else {
      ADD_FAILURE() << PQerrorMessage(conn);
    }
    PQclear(r);
    PQfinish(conn);
    return out;
  }

  // Exports `session_id` with the CLI and compares it with the session in `input_dir`.
  void ExpectExportEquals(const std::string& session_id, const fs::path& input_dir) {
    const fs::path out = dir_ / ("export-" + session_id);
    const RunResult r = Ambulo({"export", session_id, out.string(), "--gateway",
                                gateway_->address(), "--token", gateway_->admin_token()});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    auto got = storage::format::ReadSessionDir(out);
    ASSERT_TRUE(got.ok()) << got.status().ToString();
    auto want = storage::format::ReadSessionDir(input_dir);
    ASSERT_TRUE(want.ok()) << want.status().ToString();
    EXPECT_EQ(got->meta.session_id, want->meta.session_id);
    EXPECT_EQ(got->meta.patient_id, want->meta.patient_id);
    EXPECT_EQ(got->meta.start_time_unix_us, want->meta.start_time_unix_us);
    EXPECT_EQ(got->meta.sensors, want->meta.sensors);
    ASSERT_EQ(got->imus.size(), want->imus.size());
    for (std::size_t i = 0; i < want->imus.size(); ++i) {
      const auto& a = got->imus[i];
      const auto& b = want->imus[i];
      EXPECT_EQ(a.sensor_id, b.sensor_id);
      ASSERT_EQ(a.t.size(), b.t.size()) << b.sensor_id;
      EXPECT_EQ(a.t, b.t) << b.sensor_id;
      // The input values are float32 already, so "equal after float32 rounding" is bit equality.
      ASSERT_EQ(a.data.size(), b.data.size());
      std::size_t differing = 0;
      for (std::size_t k = 0; k < a.data.size(); ++k) differing += a.data[k] != static_cast<float>(b.data[k]);
      EXPECT_EQ(differing, 0u) << b.sensor_id;
    }
    EXPECT_EQ(got->wifi, want->wifi);
    EXPECT_EQ(got->audio, want->audio);
    EXPECT_EQ(got->labels, want->labels);
  }

  storage::db::ThrowawayPostgres pg_;
  fs::path dir_;
  std::unique_ptr<GatewayProcess> gateway_;
};

TEST_F(CliEndToEnd, DeviceUploadStatusExport) {
  const std::string token = AddDevice("P0002");
  ASSERT_FALSE(token.empty());
  const motion::Session session = SimulatedSession(2, 3, 1.0);
  const fs::path in = dir_ / "in";
  ASSERT_TRUE(storage::format::WriteSessionDir(session, in).ok());
  const ChunkPlan plan = PlanChunks(session, 1000);

  RunResult r = Ambulo({"upload", in.string(), "--gateway", gateway_->address(), "--token", token,
                        "--chunk-frames", "1000", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  json j = json::parse(r.out);
  EXPECT_EQ(j.size(), 5u) << r.out;  // exactly the documented keys
  EXPECT_EQ(j["session_id"], session.meta.session_id);
  EXPECT_EQ(j["frames"].get<std::uint64_t>(), plan.imu_frames);
  EXPECT_EQ(j["bytes"].get<std::uint64_t>(), plan.payload_bytes);
  EXPECT_EQ(j["chunks_sent"].get<std::size_t>(), plan.chunks.size());
  EXPECT_EQ(j["chunks_skipped"].get<std::size_t>(), 0u);

  // Uploading again sends nothing: the server holds every chunk.
  r = Ambulo({"upload", in.string(), "--gateway", gateway_->address(), "--token", token,
              "--chunk-frames", "1000", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  j = json::parse(r.out);
  EXPECT_EQ(j["chunks_sent"].get<std::size_t>(), 0u);
  EXPECT_EQ(j["chunks_skipped"].get<std::size_t>(), plan.chunks.size());
  EXPECT_EQ(j["bytes"].get<std::uint64_t>(), 0u);

  r = Ambulo({"status", session.meta.session_id, "--gateway", gateway_->address(), "--token",
              token, "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  j = json::parse(r.out);
  EXPECT_EQ(j["state"], "complete");
  EXPECT_EQ(j["held_chunks"].get<std::size_t>(), plan.chunks.size());
  EXPECT_EQ(j["frames"].get<std::uint64_t>(), plan.imu_frames);
  EXPECT_EQ(StoredChunks(session.meta.session_id),
            std::make_pair(static_cast<long>(plan.chunks.size()), static_cast<long>(plan.chunks.size())));

  ExpectExportEquals(session.meta.session_id, in);
}

TEST_F(CliEndToEnd, ServerErrorsAreReported) {
  const std::string token = AddDevice("P0001");
  // A session of another patient: the device may not write it.
  const motion::Session other = SimulatedSession(3, 1, 0.3);
  const fs::path in = dir_ / "other";
  ASSERT_TRUE(storage::format::WriteSessionDir(other, in).ok());
  RunResult r = Ambulo({"upload", in.string(), "--gateway", gateway_->address(), "--token", token});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("ambulo upload: error:"), std::string::npos) << r.err;
  // An unknown token.
  r = Ambulo({"upload", in.string(), "--gateway", gateway_->address(), "--token", "nope"});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("UNAUTHENTICATED"), std::string::npos) << r.err;
  // Nobody listening: UNAVAILABLE after the retries.
  r = Ambulo({"upload", in.string(), "--gateway", "127.0.0.1:1", "--token", token,
              "--max-attempts", "2"});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("UNAVAILABLE"), std::string::npos) << r.err;
}

TEST_F(CliEndToEnd, KillGatewayMidUploadThenResume) {
  const std::string token = AddDevice("P0004");
  const motion::Session session = SimulatedSession(4, 4, 6.0);  // 4 IMUs × 6 min × 100 Hz
  const fs::path in = dir_ / "big";
  ASSERT_TRUE(storage::format::WriteSessionDir(session, in).ok());
  const ChunkPlan plan = PlanChunks(session, 1000);
  ASSERT_GT(plan.chunks.size(), 130u);
  const std::string& sid = session.meta.session_id;
  // Throttled so that the kill lands in the middle: ~4 s for the whole upload.
  const std::string rate = std::to_string(plan.payload_bytes / 4.0);
  auto upload_args = [&](const std::string& attempts) {
    return std::vector<std::string>{Bin("ambulo").string(), "upload", in.string(), "--gateway",
                                    gateway_->address(), "--token", token, "--chunk-frames", "1000",
                                    "--max-bytes-per-second", rate, "--max-attempts", attempts,
                                    "--json"};
  };
  auto wait_for_rows = [&](long rows, Child& uploader) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    while (StoredChunks(sid).first < rows && std::chrono::steady_clock::now() < deadline) {
      if (!uploader.Running()) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return StoredChunks(sid).first;
  };
  const int port = gateway_->port();

  // 1. The first upload gets SIGKILLed gateway under it and gives up (one attempt only).
  Child first(upload_args("1"), dir_, "upload1");
  const long before_kill = wait_for_rows(40, first);
  ASSERT_GE(before_kill, 40) << first.Stderr();
  gateway_->Kill();
  RunResult r1 = first.Wait();
  EXPECT_NE(r1.exit_code, 0) << r1.out;
  EXPECT_NE(r1.err.find("UNAVAILABLE"), std::string::npos) << r1.err;
  const long held_after_first = StoredChunks(sid).first;
  ASSERT_LT(held_after_first, static_cast<long>(plan.chunks.size())) << "the kill came too late";

  // 2. Restart on the same port and resume with `ambulo upload`; kill the gateway once more under
  //    it and restart after a pause: the retry loop must carry it to completion on its own.
  gateway_->Start(port);
  Child second(upload_args("30"), dir_, "upload2");
  wait_for_rows(held_after_first + 40, second);
  if (second.Running()) {
    gateway_->Kill();
    std::this_thread::sleep_for(std::chrono::milliseconds(700));
    gateway_->Start(port);
  }
  RunResult r2 = second.Wait();
  ASSERT_EQ(r2.exit_code, 0) << r2.err;
  const json j = json::parse(r2.out);
  EXPECT_EQ(j["session_id"], sid);
  EXPECT_EQ(j["frames"].get<std::uint64_t>(), plan.imu_frames);
  EXPECT_GE(j["chunks_skipped"].get<long>(), held_after_first);
  EXPECT_EQ(j["chunks_sent"].get<std::size_t>() + j["chunks_skipped"].get<std::size_t>(),
            plan.chunks.size());
  EXPECT_NE(r2.err.find("retrying"), std::string::npos) << "the second kill was not noticed";

  // Complete, every chunk stored exactly once, and the export equals the input.
  RunResult st = Ambulo({"status", sid, "--gateway", gateway_->address(), "--token", token, "--json"});
  ASSERT_EQ(st.exit_code, 0) << st.err;
  EXPECT_EQ(json::parse(st.out)["state"], "complete");
  const auto [rows, distinct] = StoredChunks(sid);
  EXPECT_EQ(rows, static_cast<long>(plan.chunks.size()));
  EXPECT_EQ(rows, distinct);
  ExpectExportEquals(sid, in);
}

}  // namespace
}  // namespace ambulo::cli

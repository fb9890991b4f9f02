// ingest_bench: IMU frames/s through the gateway into a durable PostgreSQL, with 1 and with 16
// concurrent uploaders, and stored bytes per frame, beside a naive baseline measured in the same
// run: one row per frame (t + 6 float4 channels) written by binary COPY, one transaction per
// 10k-frame batch like the gateway's chunks.
//
// Not a test: run `build/bin/ingest_bench` (see docs/benchmarks.md). Everything runs on this
// machine: a durable project-managed cluster (fsync on) in a temp dir, the gateway in-process on
// loopback gRPC, uploader threads with one channel each. Sessions come from the simulator
// (motion/sim: 4 sensors at 100 Hz, 16-bit quantized, noise, bias, activities), and are cut into
// chunks, serialized and hashed before the clock starts, so the figure measures the gateway
// (parse, hash check, validation, codec) and the database.
#include <grpcpp/grpcpp.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>

#include "ambulo/v1/ingest.grpc.pb.h"
#include "gateway/gateway.h"
#include "motion/sim/simulator.h"
#include "services/common/log.h"
#include "storage/db/auth.h"
#include "storage/db/connection.h"
#include "storage/db/copy.h"
#include "storage/db/pg_cluster.h"
#include "storage/format/proto_convert.h"

namespace {

namespace v1 = ambulo::v1;
namespace db = ambulo::storage::db;
namespace sim = ambulo::motion::sim;
using Clock = std::chrono::steady_clock;

struct PreparedSession {
  ambulo::motion::Session session;       // the simulated data
  v1::SessionMetadata metadata;
  std::vector<v1::Chunk> chunks;         // session id filled per upload
  std::uint64_t frames = 0;              // IMU frames
  std::string token;                     // the patient's device token
};

std::vector<v1::Chunk> CutChunks(const ambulo::motion::Session& s, int chunk_frames,
                                 std::uint64_t* frames) {
  std::vector<v1::Chunk> chunks;
  for (const auto& imu : s.imus) {
    const int nc = imu.layout.num_channels();
    for (std::size_t first = 0; first < imu.num_frames(); first += chunk_frames) {
      const std::size_t n = std::min<std::size_t>(chunk_frames, imu.num_frames() - first);
      v1::ChunkPayload p;
      auto* b = p.mutable_imu();
      b->set_sensor_id(imu.sensor_id);
      b->set_has_mag(imu.layout.has_mag);
      b->set_has_quat(imu.layout.has_quat);
      b->mutable_t()->Add(imu.t.begin() + static_cast<long>(first),
                          imu.t.begin() + static_cast<long>(first + n));
      b->mutable_values()->Add(imu.data.begin() + static_cast<long>(first * nc),
                               imu.data.begin() + static_cast<long>((first + n) * nc));
      v1::Chunk c;
      c.set_seq(chunks.size());
      c.set_payload(p.SerializeAsString());
      c.set_content_sha256(db::Sha256(c.payload()));
      chunks.push_back(std::move(c));
      *frames += n;
    }
  }
  return chunks;
}

struct RunResult {
  std::uint64_t frames = 0;
  std::uint64_t bytes = 0;
  double seconds = 0;
  int failures = 0;
};

// Each uploader uploads its own sessions (one gRPC stream each) under fresh session ids.
RunResult UploadAll(const std::string& addr, std::vector<PreparedSession>& sessions, int uploaders,
                    int per_uploader, std::uint64_t id_salt) {
  std::atomic<std::uint64_t> frames{0}, bytes{0};
  std::atomic<int> failures{0};
  const auto t0 = Clock::now();
  std::vector<std::thread> threads;
  for (int u = 0; u < uploaders; ++u) {
    threads.emplace_back([&, u] {
      grpc::ChannelArguments args;
      args.SetMaxSendMessageSize(64 << 20);
      args.SetInt("grpc.use_local_subchannel_pool", 1);
      auto stub = v1::IngestService::NewStub(
          grpc::CreateCustomChannel(addr, grpc::InsecureChannelCredentials(), args));
      for (int k = 0; k < per_uploader; ++k) {
        PreparedSession& ps = sessions[static_cast<std::size_t>(u * per_uploader + k)];
        const std::string id = sim::DerivedUuid(id_salt, static_cast<std::uint64_t>(u * 1000 + k));
        grpc::ClientContext ctx;
        ctx.AddMetadata("authorization", "Bearer " + ps.token);
        v1::UploadResponse resp;
        auto w = stub->Upload(&ctx, &resp);
        v1::UploadRequest req;
        *req.mutable_begin()->mutable_metadata() = ps.metadata;
        req.mutable_begin()->mutable_metadata()->set_session_id(id);
        w->Write(req);
        for (const auto& c : ps.chunks) {
          req.Clear();
          *req.mutable_chunk() = c;
          req.mutable_chunk()->set_session_id(id);
          if (!w->Write(req)) break;
        }
        req.Clear();
        req.mutable_finish()->set_session_id(id);
        req.mutable_finish()->set_total_chunks(ps.chunks.size());
        w->Write(req);
        w->WritesDone();
        const grpc::Status st = w->Finish();
        if (!st.ok() || !resp.complete()) {
          ++failures;
          std::fprintf(stderr, "upload failed: %s\n", st.error_message().c_str());
          continue;
        }
        frames += resp.frames_stored();
        bytes += resp.bytes_stored();
      }
    });
  }
  for (auto& t : threads) t.join();
  return {frames.load(), bytes.load(),
          std::chrono::duration<double>(Clock::now() - t0).count(), failures.load()};
}

// The naive baseline: one row per frame by binary COPY, a transaction per `batch` frames.
RunResult NaiveCopy(const std::string& conninfo, const std::vector<PreparedSession>& sessions,
                    int writers, int per_writer, int batch) {
  std::atomic<std::uint64_t> frames{0};
  std::atomic<int> failures{0};
  const auto t0 = Clock::now();
  std::vector<std::thread> threads;
  for (int u = 0; u < writers; ++u) {
    threads.emplace_back([&, u] {
      auto conn = db::Connection::Open(conninfo);
      if (!conn.ok()) {
        ++failures;
        return;
      }
      for (int k = 0; k < per_writer; ++k) {
        const PreparedSession& ps = sessions[static_cast<std::size_t>(u * per_writer + k)];
        for (const auto& imu : ps.session.imus) {
          const int nc = imu.layout.num_channels();
          for (std::size_t first = 0; first < imu.num_frames(); first += batch) {
            const std::size_t n = std::min<std::size_t>(batch, imu.num_frames() - first);
            auto tx = db::Transaction::Begin(**conn);
            auto copy = db::CopyWriter::Start(
                **conn,
                "COPY naive_imu (patient_id, sensor_id, t, ax, ay, az, gx, gy, gz) FROM STDIN "
                "(FORMAT binary)");
            if (!tx.ok() || !copy.ok()) {
              ++failures;
              return;
            }
            for (std::size_t i = first; i < first + n; ++i) {
              const float* f = imu.frame(i);
              copy->BeginRow(9).Text(ps.session.meta.patient_id).Text(imu.sensor_id).Float8(imu.t[i]);
              for (int c = 0; c < 6 && c < nc; ++c) copy->Float4(f[c]);
            }
            if (!copy->Finish().ok() || !tx->Commit().ok()) {
              ++failures;
              return;
            }
            frames += n;
          }
        }
      }
    });
  }
  for (auto& t : threads) t.join();
  return {frames.load(), 0, std::chrono::duration<double>(Clock::now() - t0).count(),
          failures.load()};
}

double RelationBytes(db::Connection& conn, const char* table) {
  auto r = conn.Query(std::string("SELECT pg_total_relation_size('") + table + "')");
  return r.ok() ? static_cast<double>(r->GetInt64(0, 0)) : 0.0;
}

}  // namespace

int main(int argc, char** argv) {
  int max_uploaders = 16;
  double session_minutes = 10.0;
  int chunk_frames = 10000;
  int sessions_single = 4;  // sessions the single uploader sends
  CLI::App app{"ingest benchmark: gateway into durable PostgreSQL vs one row per frame"};
  app.add_option("--uploaders", max_uploaders, "concurrent uploaders of the second run")->capture_default_str();
  app.add_option("--session-minutes", session_minutes, "length of each simulated session")->capture_default_str();
  app.add_option("--chunk-frames", chunk_frames, "IMU frames per chunk")->capture_default_str();
  app.add_option("--single-sessions", sessions_single, "sessions uploaded by the single uploader")->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  ambulo::services::SetLogLevel(ambulo::services::LogLevel::kWarn);

  const auto root = std::filesystem::temp_directory_path() / ("ambulo-ingest-bench-" + std::to_string(::getpid()));
  db::PgCluster cluster({.root = root, .port = 0, .durable = true});
  if (auto s = cluster.Init(); !s.ok()) return std::fprintf(stderr, "%s\n", s.ToString().c_str()), 1;
  if (auto s = cluster.Start(); !s.ok()) return std::fprintf(stderr, "%s\n", s.ToString().c_str()), 1;
  int rc = 0;
  {
    ambulo::gateway::GatewayOptions o;
    o.grpc_port = o.http_port = o.metrics_port = 0;
    o.database_url = cluster.ConnInfo();
    o.admin_token_file = (root / "admin.token").string();
    o.pool_size = 8;
    auto g = ambulo::gateway::Gateway::Start(o);
    if (!g.ok()) {
      std::fprintf(stderr, "%s\n", g.status().ToString().c_str());
      (void)cluster.Stop(true);
      return 1;
    }
    auto& gateway = **g;
    auto conn = db::Connection::Open(cluster.ConnInfo());
    if (!conn.ok()) return 1;

    // Simulated patients, one session each per run.
    const int n_sessions = std::max(max_uploaders, sessions_single);
    std::vector<PreparedSession> sessions;
    std::uint64_t total_frames = 0;
    int channels = 6;
    for (int p = 1; p <= n_sessions; ++p) {
      sim::SimParams sp;
      sp.seed = 2026;
      sp.patient = p;
      sp.sessions_per_day = 1;
      sp.session_minutes = session_minutes;
      sp.num_sensors = 4;
      auto day = sim::SimulatePatientDay(sp);
      if (!day.ok() || day->empty()) {
        std::fprintf(stderr, "simulate: %s\n", day.ok() ? "no session" : day.status().ToString().c_str());
        return 1;
      }
      PreparedSession ps;
      ps.session = std::move(day->front());
      ps.metadata = ambulo::storage::format::ToProto(ps.session.meta);
      ps.chunks = CutChunks(ps.session, chunk_frames, &ps.frames);
      channels = ps.session.imus.front().layout.num_channels();
      auto dev = db::CreateDevice(**conn, {.patient_id = ps.session.meta.patient_id});
      if (!dev.ok()) return std::fprintf(stderr, "%s\n", dev.status().ToString().c_str()), 1;
      ps.token = dev->token;
      total_frames += ps.frames;
      sessions.push_back(std::move(ps));
    }
    std::fprintf(stderr, "prepared %d sessions, %llu frames\n", n_sessions,
                 static_cast<unsigned long long>(total_frames));
    const std::string addr = "127.0.0.1:" + std::to_string(gateway.grpc_port());

    const RunResult one = UploadAll(addr, sessions, 1, sessions_single, 1);
    const RunResult many = UploadAll(addr, sessions, max_uploaders, 1, 2);
    auto stored = (*conn)->Query("SELECT sum(octet_length(data))::int8, sum(n_frames)::int8 FROM raw_chunks");
    const double data_bytes = stored.ok() ? static_cast<double>(stored->GetInt64(0, 0)) : 0;
    const double stored_frames = stored.ok() ? static_cast<double>(stored->GetInt64(0, 1)) : 1;
    const double raw_chunks_total = RelationBytes(**conn, "raw_chunks");

    (void)(*conn)->Exec(
        "CREATE TABLE naive_imu (patient_id text NOT NULL, sensor_id text NOT NULL, t float8 NOT "
        "NULL, ax real, ay real, az real, gx real, gy real, gz real)");
    const RunResult naive_one = NaiveCopy(cluster.ConnInfo(), sessions, 1, sessions_single, chunk_frames);
    const RunResult naive_many = NaiveCopy(cluster.ConnInfo(), sessions, max_uploaders, 1, chunk_frames);
    const double naive_total = RelationBytes(**conn, "naive_imu");
    const double naive_frames = static_cast<double>(naive_one.frames + naive_many.frames);

    const double raw_bytes = 4.0 * (1 + channels);
    auto rate = [](const RunResult& r) { return static_cast<double>(r.frames) / r.seconds; };
    std::printf("channels per frame: %d (raw float32 frame = %.0f bytes)\n", channels, raw_bytes);
    std::printf("%-34s %12s %14s %8s\n", "run", "frames", "frames/s", "seconds");
    std::printf("%-34s %12llu %14.0f %8.2f\n", "gateway, 1 uploader", static_cast<unsigned long long>(one.frames), rate(one), one.seconds);
    std::printf("%-34s %12llu %14.0f %8.2f\n", ("gateway, " + std::to_string(max_uploaders) + " uploaders").c_str(), static_cast<unsigned long long>(many.frames), rate(many), many.seconds);
    std::printf("%-34s %12llu %14.0f %8.2f\n", "naive COPY row/frame, 1 writer", static_cast<unsigned long long>(naive_one.frames), rate(naive_one), naive_one.seconds);
    std::printf("%-34s %12llu %14.0f %8.2f\n", ("naive COPY row/frame, " + std::to_string(max_uploaders) + " writers").c_str(), static_cast<unsigned long long>(naive_many.frames), rate(naive_many), naive_many.seconds);
    std::printf("ratio gateway/naive: 1 -> %.2fx, %d -> %.2fx\n", rate(one) / rate(naive_one), max_uploaders, rate(many) / rate(naive_many));
    std::printf("stored bytes/frame: chunk data %.2f (%.0f%% of raw float32), raw_chunks table %.2f; naive table %.2f\n",
                data_bytes / stored_frames, 100.0 * data_bytes / stored_frames / raw_bytes,
                raw_chunks_total / stored_frames, naive_total / naive_frames);
    std::printf(
        "{\"gateway_1_fps\":%.0f,\"gateway_%d_fps\":%.0f,\"naive_1_fps\":%.0f,\"naive_%d_fps\":%.0f,"
        "\"ratio_1\":%.3f,\"ratio_%d\":%.3f,\"chunk_bytes_per_frame\":%.3f,\"raw_float32_bytes_per_frame\":%.0f,"
        "\"raw_chunks_table_bytes_per_frame\":%.3f,\"naive_table_bytes_per_frame\":%.3f}\n",
        rate(one), max_uploaders, rate(many), rate(naive_one), max_uploaders, rate(naive_many),
        rate(one) / rate(naive_one), max_uploaders, rate(many) / rate(naive_many), data_bytes / stored_frames,
        raw_bytes, raw_chunks_total / stored_frames, naive_total / naive_frames);
    rc = (one.failures + many.failures + naive_one.failures + naive_many.failures) == 0 ? 0 : 1;
    gateway.Shutdown();
  }
  (void)cluster.Stop(true);
  std::filesystem::remove_all(root);
  return rc;
}

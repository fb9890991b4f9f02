// gateway_load: ingest throughput of the in-process gateway into a durable PostgreSQL cluster.
// Not a test (not registered with ctest): run it by hand,
//   build-gateway/bin/gateway_load --uploaders 16 --sessions 2 --chunks 20 --frames 10000
// It starts a project-managed cluster with default durability (fsync on) in a temp dir, the
// gateway on free ports, then N client threads that each upload sessions of realistic 100 Hz
// 6-channel IMU chunks over gRPC (one stream per session, begin + chunks + finish), and prints
// one JSON line: {"uploaders":N,"frames":F,"seconds":S,"frames_per_s":R,"bytes_per_frame":B}.
// Payloads are generated before the clock starts, so the figure measures the gateway + database.
#include <grpcpp/grpcpp.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>

#include "ambulo/v1/ingest.grpc.pb.h"
#include "gateway/gateway.h"
#include "services/common/log.h"
#include "storage/db/auth.h"
#include "storage/db/pg_cluster.h"

namespace {

namespace v1 = ambulo::v1;
namespace db = ambulo::storage::db;

std::string Uuid(std::mt19937_64& rng) {
  static constexpr char kHex[] = "0123456789abcdef";
  std::string s;
  for (int i = 0; i < 32; ++i) {
    if (i == 8 || i == 12 || i == 16 || i == 20) s.push_back('-');
    s.push_back(kHex[rng() & 15]);
  }
  return s;
}

// A realistic wrist IMU at 100 Hz: gravity, slow motion, sensor noise quantized like a 16-bit
// MEMS part (accelerometer LSB 0.0006 m/s², gyroscope LSB 0.00013 rad/s).
v1::ChunkPayload Chunk(int first, int n, std::mt19937& rng) {
  std::normal_distribution<float> noise(0.0f, 1.0f);
  v1::ChunkPayload p;
  auto* b = p.mutable_imu();
  b->set_sensor_id("right_wrist");
  auto q = [](float v, float lsb) { return std::round(v / lsb) * lsb; };
  for (int i = first; i < first + n; ++i) {
    b->add_t(i * 0.01);
    const float ph = static_cast<float>(i) * 0.02f;
    b->add_values(q(0.8f * std::sin(ph) + 0.02f * noise(rng), 0.0006f));
    b->add_values(q(0.3f * std::cos(0.7f * ph) + 0.02f * noise(rng), 0.0006f));
    b->add_values(q(9.7f + 0.02f * noise(rng), 0.0006f));
    b->add_values(q(0.4f * std::cos(ph) + 0.005f * noise(rng), 0.00013f));
    b->add_values(q(0.1f * std::sin(1.3f * ph) + 0.005f * noise(rng), 0.00013f));
    b->add_values(q(0.005f * noise(rng), 0.00013f));
  }
  return p;
}

}  // namespace

int main(int argc, char** argv) {
  int uploaders = 16, sessions = 2, chunks = 20, frames = 10000, pool = 8;
  bool durable = true;
  CLI::App app{"gateway ingest load generator"};
  app.add_option("--uploaders", uploaders);
  app.add_option("--sessions", sessions, "sessions per uploader");
  app.add_option("--chunks", chunks, "chunks per session");
  app.add_option("--frames", frames, "frames per chunk");
  app.add_option("--pool-size", pool);
  app.add_flag("!--no-durable", durable, "fsync off (default: durable)");
  CLI11_PARSE(app, argc, argv);
  ambulo::services::SetLogLevel(ambulo::services::LogLevel::kWarn);

  const auto root = std::filesystem::temp_directory_path() /
                    ("ambulo-load-" + std::to_string(::getpid()));
  db::PgCluster cluster({.root = root, .port = 0, .durable = durable});
  if (auto s = cluster.Init(); !s.ok()) return std::fprintf(stderr, "%s\n", s.ToString().c_str()), 1;
  if (auto s = cluster.Start(); !s.ok()) return std::fprintf(stderr, "%s\n", s.ToString().c_str()), 1;
  int rc = 0;
  {
    ambulo::gateway::GatewayOptions o;
    o.grpc_port = o.http_port = o.metrics_port = 0;
    o.database_url = cluster.ConnInfo();
    o.admin_token_file = (root / "admin.token").string();
    o.pool_size = static_cast<std::size_t>(pool);
    auto g = ambulo::gateway::Gateway::Start(o);
    if (!g.ok()) {
      std::fprintf(stderr, "%s\n", g.status().ToString().c_str());
      (void)cluster.Stop(true);
      return 1;
    }
    auto& gateway = **g;
    auto conn = db::Connection::Open(cluster.ConnInfo());
    auto dev = db::CreateDevice(**conn, {.patient_id = "P-load"});
    const std::string token = dev->token;

    std::mt19937 rng(7);
    std::vector<v1::Chunk> base;  // one session's chunks (session id filled per upload)
    for (int k = 0; k < chunks; ++k) {
      v1::Chunk c;
      c.set_seq(static_cast<std::uint64_t>(k));
      c.set_payload(Chunk(k * frames, frames, rng).SerializeAsString());
      c.set_content_sha256(db::Sha256(c.payload()));
      base.push_back(std::move(c));
    }
    std::mt19937_64 ids(11);
    std::vector<std::string> session_ids;
    for (int i = 0; i < uploaders * sessions; ++i) session_ids.push_back(Uuid(ids));

    std::atomic<std::uint64_t> frames_done{0}, bytes_done{0};
    std::atomic<int> failures{0};
    const std::string addr = "127.0.0.1:" + std::to_string(gateway.grpc_port());
    const auto t0 = std::chrono::steady_clock::now();
    std::vector<std::thread> threads;
    for (int u = 0; u < uploaders; ++u) {
      threads.emplace_back([&, u] {
        grpc::ChannelArguments args;
        args.SetMaxSendMessageSize(64 << 20);
        args.SetInt("grpc.use_local_subchannel_pool", 1);
        auto stub = v1::IngestService::NewStub(
            grpc::CreateCustomChannel(addr, grpc::InsecureChannelCredentials(), args));
        for (int s = 0; s < sessions; ++s) {
          const std::string& id = session_ids[static_cast<std::size_t>(u * sessions + s)];
          grpc::ClientContext ctx;
          ctx.AddMetadata("authorization", "Bearer " + token);
          v1::UploadResponse resp;
          auto w = stub->Upload(&ctx, &resp);
          v1::UploadRequest req;
          auto* m = req.mutable_begin()->mutable_metadata();
          m->set_format("ambulo-session/1");
          m->set_session_id(id);
          m->set_patient_id("P-load");
          m->set_start_time("2026-12-01T08:00:00Z");
          m->set_timezone("UTC");
          auto* sensor = m->add_sensors();
          sensor->set_id("right_wrist");
          sensor->set_location("right_wrist");
          sensor->set_rate_hz(100);
          w->Write(req);
          for (const auto& c : base) {
            req.Clear();
            *req.mutable_chunk() = c;
            req.mutable_chunk()->set_session_id(id);
            if (!w->Write(req)) break;
          }
          req.Clear();
          req.mutable_finish()->set_session_id(id);
          req.mutable_finish()->set_total_chunks(base.size());
          w->Write(req);
          w->WritesDone();
          grpc::Status st = w->Finish();
          if (!st.ok() || !resp.complete()) {
            ++failures;
            std::fprintf(stderr, "upload failed: %s\n", st.error_message().c_str());
            continue;
          }
          frames_done += resp.frames_stored();
          bytes_done += resp.bytes_stored();
        }
      });
    }
    for (auto& t : threads) t.join();
    const double secs =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::printf(
        "{\"uploaders\":%d,\"durable\":%s,\"frames\":%llu,\"seconds\":%.3f,\"frames_per_s\":%.0f,"
        "\"bytes_per_frame\":%.2f,\"raw_float32_bytes_per_frame\":%d,\"failures\":%d}\n",
        uploaders, durable ? "true" : "false", static_cast<unsigned long long>(frames_done.load()),
        secs, static_cast<double>(frames_done.load()) / secs,
        static_cast<double>(bytes_done.load()) / static_cast<double>(std::max<std::uint64_t>(1, frames_done.load())),
        6 * 4 + 8, failures.load());
    rc = failures.load() == 0 ? 0 : 1;
    gateway.Shutdown();
  }
  (void)cluster.Stop(true);
  std::filesystem::remove_all(root);
  return rc;
}

// The local stack of `ambulo up` / `ambulo down`: a durable project-managed PostgreSQL cluster,
// the gateway, the four services and one pipeline worker (ambulo-worker, pointed at the
// database and the four services), all in one data directory:
//
//   DIR/pg/            PostgreSQL cluster (storage::db::PgCluster), database "ambulo"
//   DIR/logs/<name>.log  stdout+stderr of each process (JSON lines)
//   DIR/run/<name>.json  port file each process writes once it listens
//   DIR/admin.token    the gateway's admin bearer token (created by the gateway)
//   DIR/stack.json     pids and ports of the running stack
//
// Up is idempotent: processes recorded in stack.json that are alive (same binary) and healthy
// are kept, missing or dead ones are (re)started; if PostgreSQL had to be (re)started the
// gateway is restarted too, since its --database-url names the port. If any part fails to come
// up, the processes started by this call are stopped again and the error says which one and
// why. Down stops every process (SIGTERM, then SIGKILL after a grace period) and PostgreSQL;
// it is idempotent too. Up and Down serialise on DIR/stack.lock.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "motion/core/status.h"

namespace ambulo::cli {

struct StackProcess {
  std::string name;    // "gateway", "context", "activity", "calibration", "trajectory", "worker"
  std::string binary;  // file name, e.g. "ambulo-gateway"
  pid_t pid = 0;
  int grpc_port = 0;
  int http_port = 0;   // gateway only
  int metrics_port = 0;
  std::string log;     // absolute path
};

struct StackState {
  std::filesystem::path data_dir;
  int postgres_port = 0;
  std::string database_url;  // libpq conninfo of database "ambulo"
  std::vector<StackProcess> processes;

  const StackProcess* Find(const std::string& name) const;
  // "127.0.0.1:<gateway grpc port>", or "" if there is no gateway.
  std::string GatewayAddress() const;
};

std::string StackJson(const StackState& state);
motion::StatusOr<StackState> ParseStackJson(const std::string& text);

// $AMBULO_DATA_DIR if set, else ./.ambulo (absolute).
std::filesystem::path DefaultDataDir();
std::filesystem::path StackFile(const std::filesystem::path& data_dir);
std::filesystem::path AdminTokenFile(const std::filesystem::path& data_dir);

// NOT_FOUND if DIR/stack.json does not exist.
motion::StatusOr<StackState> ReadStack(const std::filesystem::path& data_dir);

// The processes of the stack in start order, with their binaries and default ports.
struct StackComponent {
  std::string name;
  std::string binary;
  int default_grpc_port;
  int default_metrics_port;
  int default_http_port;  // 0 = none
};
const std::vector<StackComponent>& StackComponents();

struct UpOptions {
  std::filesystem::path data_dir;
  int gateway_port = 50051;           // 0 = pick a free one
  std::filesystem::path bin_dir;      // where ambulo-gateway etc. are
  std::chrono::milliseconds start_timeout{std::chrono::seconds(60)};  // per process
  std::string log_level = "info";
  // Human-readable progress ("starting gateway ..."), e.g. to stderr.
  std::function<void(const std::string&)> note;
};

motion::StatusOr<StackState> Up(const UpOptions& options);

struct DownOptions {
  std::filesystem::path data_dir;
  std::chrono::milliseconds grace{std::chrono::seconds(10)};  // SIGTERM -> SIGKILL
  std::function<void(const std::string&)> note;
};

motion::Status Down(const DownOptions& options);

}  // namespace ambulo::cli

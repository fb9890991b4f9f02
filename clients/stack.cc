#include "clients/stack.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "clients/process.h"
#include "services/common/health_client.h"
#include "storage/db/migrate.h"
#include "storage/db/pg_cluster.h"

namespace ambulo::cli {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::ordered_json;
using Clock = std::chrono::steady_clock;

constexpr const char* kDatabase = "ambulo";

std::string ReadFile(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

motion::Status WriteFileAtomic(const fs::path& p, const std::string& text) {
  const fs::path tmp = p.string() + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out << text;
    if (!out) return motion::Internal("cannot write " + tmp.string());
  }
  std::error_code ec;
  fs::rename(tmp, p, ec);
  if (ec) return motion::Internal("cannot rename " + tmp.string() + ": " + ec.message());
  return motion::Status::Ok();
}

std::string Tail(const fs::path& file, std::size_t max_bytes = 1500) {
  std::string s = ReadFile(file);
  if (s.size() > max_bytes) s = "..." + s.substr(s.size() - max_bytes);
  return s;
}

// An exclusive flock on DIR/stack.lock for the lifetime of the object.
class StackLock {
 public:
  explicit StackLock(const fs::path& dir) {
    fd_ = ::open((dir / "stack.lock").c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd_ >= 0) ::flock(fd_, LOCK_EX);
  }
  ~StackLock() {
    if (fd_ >= 0) ::close(fd_);
  }
  StackLock(const StackLock&) = delete;
  StackLock& operator=(const StackLock&) = delete;

 private:
  int fd_ = -1;
};

void Note(const std::function<void(const std::string&)>& note, const std::string& msg) {
  if (note) note(msg);
}

// Waits for `port_file` to appear (the process listens) and parses it.
motion::StatusOr<json> WaitPortFile(const fs::path& port_file, pid_t pid, const std::string& binary,
                                    const fs::path& log, Clock::time_point deadline) {
  while (Clock::now() < deadline) {
    std::error_code ec;
    if (fs::exists(port_file, ec)) {
      const std::string text = ReadFile(port_file);
      auto j = json::parse(text, nullptr, /*allow_exceptions=*/false);
      if (!j.is_discarded() && j.is_object() && j.contains("grpc")) return j;
    }
    // The child is ours: waitpid tells whether it exited. (Its /proc cmdline is still ours until
    // it has called exec, so a name check here would race with the exec.)
    if (ReapIfExited(pid) || !IsAlive(pid, "")) {
      return motion::FailedPrecondition(binary + " exited during start-up; end of " + log.string() +
                                        ":\n" + Tail(log));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return motion::Status(motion::StatusCode::kDeadlineExceeded,
                        binary + " did not write its port file " + port_file.string() +
                            " in time; end of " + log.string() + ":\n" + Tail(log));
}

int PortOr(const json& j, const char* key) {
  return j.contains(key) && j[key].is_number_integer() ? j[key].get<int>() : 0;
}

int DefaultOrFree(int port) { return port > 0 && PortIsFree(port) ? port : 0; }

}  // namespace

const StackProcess* StackState::Find(const std::string& name) const {
  for (const auto& p : processes) {
    if (p.name == name) return &p;
  }
  return nullptr;
}

std::string StackState::GatewayAddress() const {
  const StackProcess* g = Find("gateway");
  return g && g->grpc_port > 0 ? "127.0.0.1:" + std::to_string(g->grpc_port) : "";
}

std::string StackJson(const StackState& s) {
  json j;
  j["data_dir"] = s.data_dir.string();
  j["gateway"] = s.GatewayAddress();
  j["postgres"] = {{"port", s.postgres_port}, {"database_url", s.database_url}};
  j["admin_token_file"] = AdminTokenFile(s.data_dir).string();
  json procs = json::object();
  for (const auto& p : s.processes) {
    json e = {{"binary", p.binary}, {"pid", p.pid}, {"grpc", p.grpc_port}};
    if (p.http_port > 0) e["http"] = p.http_port;
    e["metrics"] = p.metrics_port;
    e["log"] = p.log;
    procs[p.name] = std::move(e);
  }
  j["processes"] = std::move(procs);
  return j.dump(2) + "\n";
}

motion::StatusOr<StackState> ParseStackJson(const std::string& text) {
  auto j = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded() || !j.is_object()) return motion::InvalidArgument("stack.json: not a JSON object");
  StackState s;
  try {
    s.data_dir = j.value("data_dir", "");
    if (j.contains("postgres")) {
      s.postgres_port = j["postgres"].value("port", 0);
      s.database_url = j["postgres"].value("database_url", "");
    }
    if (j.contains("processes")) {
      for (const auto& [name, e] : j["processes"].items()) {
        StackProcess p;
        p.name = name;
        p.binary = e.value("binary", "");
        p.pid = e.value("pid", 0);
        p.grpc_port = e.value("grpc", 0);
        p.http_port = e.value("http", 0);
        p.metrics_port = e.value("metrics", 0);
        p.log = e.value("log", "");
        s.processes.push_back(std::move(p));
      }
    }
  } catch (const json::exception& e) {
    return motion::InvalidArgument(std::string("stack.json: ") + e.what());
  }
  return s;
}

fs::path DefaultDataDir() {
  const char* env = std::getenv("AMBULO_DATA_DIR");
  const fs::path dir = env && *env ? fs::path(env) : fs::path(".ambulo");
  return fs::absolute(dir);
}

fs::path StackFile(const fs::path& data_dir) { return data_dir / "stack.json"; }
fs::path AdminTokenFile(const fs::path& data_dir) { return data_dir / "admin.token"; }

motion::StatusOr<StackState> ReadStack(const fs::path& data_dir) {
  const fs::path file = StackFile(data_dir);
  std::error_code ec;
  if (!fs::exists(file, ec)) {
    return motion::NotFound("no local stack in " + data_dir.string() + " (run `ambulo up` first)");
  }
  return ParseStackJson(ReadFile(file));
}

const std::vector<StackComponent>& StackComponents() {
  static const std::vector<StackComponent> kComponents = {
      {"gateway", "ambulo-gateway", 50051, 9460, 8080},
      {"context", "ambulo-context", 50061, 9461, 0},
      {"activity", "ambulo-activity", 50062, 9462, 0},
      {"calibration", "ambulo-calibration", 50063, 9463, 0},
      {"trajectory", "ambulo-trajectory", 50064, 9464, 0},
      {"worker", "ambulo-worker", 50065, 9465, 0},  // gRPC port: health only
  };
  return kComponents;
}

motion::StatusOr<StackState> Up(const UpOptions& options) {
  const fs::path dir = fs::absolute(options.data_dir);
  // Refuse to start a partial stack: every binary must exist first.
  std::string missing;
  for (const auto& c : StackComponents()) {
    const fs::path bin = options.bin_dir / c.binary;
    if (::access(bin.c_str(), X_OK) != 0) missing += (missing.empty() ? "" : ", ") + bin.string();
  }
  if (!missing.empty()) {
    return motion::FailedPrecondition("not built: " + missing +
                                      " (build them, e.g. `cmake --build build --target " +
                                      "ambulo-gateway ambulo-context ambulo-activity " +
                                      "ambulo-calibration ambulo-trajectory ambulo-worker`)");
  }
  std::error_code ec;
  for (const char* sub : {"logs", "run"}) {
    fs::create_directories(dir / sub, ec);
    if (ec) return motion::Internal("cannot create " + (dir / sub).string() + ": " + ec.message());
  }
  StackLock lock(dir);

  // PostgreSQL.
  storage::db::PgCluster pg({.root = dir / "pg", .port = 0, .durable = true});
  const bool pg_was_running = pg.IsRunning();
  Note(options.note, pg_was_running ? "postgres: already running" : "postgres: starting in " + (dir / "pg").string());
  if (motion::Status st = pg.Init(); !st.ok()) {
    return motion::Status(st.code(), st.message() + " (PostgreSQL runs as user postgres: every " +
                                         "parent directory of " + dir.string() +
                                         " must be searchable by it)");
  }
  AMBULO_RETURN_IF_ERROR(pg.Start());
  AMBULO_RETURN_IF_ERROR(pg.EnsureDatabase(kDatabase));
  StackState state;
  state.data_dir = dir;
  state.postgres_port = pg.port();
  state.database_url = pg.ConnInfo(kDatabase);
  if (motion::Status st = storage::db::Migrate(state.database_url); !st.ok()) {
    return motion::Status(st.code(), "migrations failed: " + st.message());
  }

  StackState previous;
  if (auto prev = ReadStack(dir); prev.ok()) previous = std::move(prev).value();

  std::vector<pid_t> started;
  auto fail = [&](const motion::Status& st) {
    for (pid_t pid : started) static_cast<void>(Terminate(pid, "", std::chrono::seconds(5)));
    return st;
  };
  for (const auto& c : StackComponents()) {
    const StackProcess* old = previous.Find(c.name);
    const bool is_gateway = c.name == "gateway";
    const bool is_worker = c.name == "worker";
    if (old && old->pid > 0 && IsAlive(old->pid, c.binary)) {
      const std::string addr = "127.0.0.1:" + std::to_string(old->grpc_port);
      // The worker also holds the services' ports: restart it when any of them was restarted.
      bool services_moved = false;
      if (is_worker) {
        for (const char* s : {"context", "activity", "calibration", "trajectory"}) {
          const StackProcess* now = state.Find(s);
          const StackProcess* before = previous.Find(s);
          if (!now || !before || now->pid != before->pid) services_moved = true;
        }
      }
      const bool stale_db = (is_gateway || is_worker) && !pg_was_running;
      if (!stale_db && !services_moved &&
          services::CheckHealth(addr, "", std::chrono::seconds(2)).ok()) {
        if (is_gateway && options.gateway_port > 0 && old->grpc_port != options.gateway_port) {
          Note(options.note, "gateway: already running on port " + std::to_string(old->grpc_port) +
                                 " (not " + std::to_string(options.gateway_port) +
                                 "); run `ambulo down` first to change it");
        }
        Note(options.note, c.name + ": already running (pid " + std::to_string(old->pid) + ")");
        state.processes.push_back(*old);
        continue;
      }
      Note(options.note, c.name + ": restarting pid " + std::to_string(old->pid) +
                             (stale_db          ? " (PostgreSQL was restarted)"
                              : services_moved ? " (a service was restarted)"
                                               : " (not healthy)"));
      static_cast<void>(Terminate(old->pid, c.binary, std::chrono::seconds(10)));
    }

    StackProcess p;
    p.name = c.name;
    p.binary = c.binary;
    p.log = (dir / "logs" / (c.name + ".log")).string();
    const fs::path port_file = dir / "run" / (c.name + ".json");
    fs::remove(port_file, ec);
    const int grpc_port = is_gateway ? options.gateway_port : DefaultOrFree(c.default_grpc_port);
    if (is_gateway && grpc_port > 0 && !PortIsFree(grpc_port)) {
      return fail(motion::FailedPrecondition("gateway port " + std::to_string(grpc_port) +
                                             " is in use by another program (choose --port)"));
    }
    std::vector<std::string> argv = {(options.bin_dir / c.binary).string(),
                                     "--host", "127.0.0.1",
                                     "--port", std::to_string(grpc_port),
                                     "--metrics-port", std::to_string(DefaultOrFree(c.default_metrics_port)),
                                     "--port-file", port_file.string(),
                                     "--log-level", options.log_level};
    if (is_gateway) {
      argv.insert(argv.end(), {"--http-port", std::to_string(DefaultOrFree(c.default_http_port)),
                               "--database-url", state.database_url,
                               "--admin-token-file", AdminTokenFile(dir).string()});
    }
    if (is_worker) {
      argv.insert(argv.end(), {"--database-url", state.database_url});
      for (const char* s : {"context", "activity", "calibration", "trajectory"}) {
        if (const StackProcess* sp = state.Find(s)) {
          argv.push_back(std::string("--") + s + "-addr");
          argv.push_back("127.0.0.1:" + std::to_string(sp->grpc_port));
        }
      }
    }
    Note(options.note, c.name + ": starting " + c.binary);
    auto pid = SpawnDetached(argv, p.log);
    if (!pid.ok()) return fail(pid.status());
    started.push_back(*pid);
    p.pid = *pid;
    const auto deadline = Clock::now() + options.start_timeout;
    auto ports = WaitPortFile(port_file, p.pid, c.binary, p.log, deadline);
    if (!ports.ok()) return fail(ports.status());
    p.grpc_port = PortOr(*ports, "grpc");
    p.http_port = PortOr(*ports, "http");
    p.metrics_port = PortOr(*ports, "metrics");
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
    const std::string addr = "127.0.0.1:" + std::to_string(p.grpc_port);
    if (motion::Status st = services::WaitHealthy(addr, "", std::max(left, std::chrono::milliseconds(1000)));
        !st.ok()) {
      return fail(motion::Status(st.code(), c.binary + " at " + addr + " is not healthy: " +
                                                st.message() + "; see " + p.log));
    }
    state.processes.push_back(std::move(p));
  }
  if (motion::Status st = WriteFileAtomic(StackFile(dir), StackJson(state)); !st.ok()) return fail(st);
  return state;
}

motion::Status Down(const DownOptions& options) {
  const fs::path dir = fs::absolute(options.data_dir);
  std::error_code ec;
  if (!fs::exists(dir, ec)) {
    Note(options.note, "nothing to stop: " + dir.string() + " does not exist");
    return motion::Status::Ok();
  }
  StackLock lock(dir);
  motion::Status result;
  if (auto state = ReadStack(dir); state.ok()) {
    for (auto it = state->processes.rbegin(); it != state->processes.rend(); ++it) {
      if (!IsAlive(it->pid, it->binary)) continue;
      Note(options.note, it->name + ": stopping pid " + std::to_string(it->pid));
      if (motion::Status st = Terminate(it->pid, it->binary, options.grace); !st.ok()) result = st;
    }
  }
  storage::db::PgCluster pg({.root = dir / "pg", .port = 0, .durable = true});
  if (fs::exists(dir / "pg" / "data" / "PG_VERSION", ec) && pg.IsRunning()) {
    Note(options.note, "postgres: stopping");
    if (motion::Status st = pg.Stop(); !st.ok()) result = st;
  }
  if (result.ok()) fs::remove(StackFile(dir), ec);
  return result;
}

}  // namespace ambulo::cli

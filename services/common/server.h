// gRPC server bootstrap shared by every binary: health (grpc.health.v1) and reflection, metrics
// interceptor, message size limit, SIGINT/SIGTERM handling and the --port-file.
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <grpcpp/grpcpp.h>

#include "motion/core/status.h"
#include "services/common/metrics.h"

namespace ambulo::services {

struct ServerOptions {
  std::string name;              // logger name and health service name, e.g. "ambulo.v1.ContextService"
  std::string host = "127.0.0.1";
  int port = 0;                  // 0 = pick a free one
  int max_message_bytes = 64 << 20;
  std::string port_file;         // if set: {"grpc": P, "metrics": P, ...extra_ports}
};

class GrpcServer {
 public:
  GrpcServer(ServerOptions options, Metrics* metrics);
  ~GrpcServer();

  // Services must outlive the server. `health_name` is the fully qualified service name that the
  // health service reports SERVING for (the overall "" status is always reported).
  void AddService(grpc::Service* service, const std::string& health_name);

  // Builds and starts the server; returns the bound port.
  motion::StatusOr<int> Start();
  int port() const { return port_; }

  // Adds entries to the port file (e.g. {"http", 8080}); call before Start().
  void AddPortFileEntry(const std::string& key, int port) { extra_ports_[key] = port; }

  // Blocks until SIGINT/SIGTERM (or Shutdown()), then shuts down gracefully (deadline 5 s).
  void WaitForShutdownSignal();
  void Shutdown();
  grpc::Server* server() { return server_.get(); }

 private:
  ServerOptions options_;
  Metrics* metrics_;
  std::vector<std::pair<grpc::Service*, std::string>> services_;
  std::map<std::string, int> extra_ports_;
  std::unique_ptr<grpc::Server> server_;
  int port_ = 0;
};

// Writes `{"k": v, ...}` atomically (temp file + rename).
motion::Status WritePortFile(const std::string& path, const std::map<std::string, int>& ports);

// Installs SIGINT/SIGTERM handlers once; WaitForSignal() blocks until one arrives.
void InstallSignalHandlers();
void WaitForSignal();
bool ShutdownRequested();
void RequestShutdown();

}  // namespace ambulo::services

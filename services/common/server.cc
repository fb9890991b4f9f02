#include "services/common/server.h"

#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <fstream>
#include <mutex>
#include <thread>

#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/health_check_service_interface.h>

#include "services/common/log.h"

namespace ambulo::services {
namespace {

std::atomic<bool> g_shutdown{false};
std::mutex g_mu;
std::condition_variable g_cv;

void OnSignal(int) { g_shutdown.store(true); }

}  // namespace

void InstallSignalHandlers() {
  static std::once_flag once;
  std::call_once(once, [] {
    struct sigaction sa {};
    sa.sa_handler = OnSignal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, nullptr);
    sigaction(SIGTERM, &sa, nullptr);
    signal(SIGPIPE, SIG_IGN);
  });
}

bool ShutdownRequested() { return g_shutdown.load(); }

void RequestShutdown() {
  g_shutdown.store(true);
  g_cv.notify_all();
}

void WaitForSignal() {
  // Signal handlers may only touch the atomic, so poll it.
  std::unique_lock lock(g_mu);
  while (!g_shutdown.load()) g_cv.wait_for(lock, std::chrono::milliseconds(100));
}

motion::Status WritePortFile(const std::string& path, const std::map<std::string, int>& ports) {
  const std::string tmp = path + ".tmp." + std::to_string(getpid());
  {
    std::ofstream out(tmp, std::ios::trunc);
    if (!out) return motion::Internal("cannot write port file " + tmp);
    out << "{";
    bool first = true;
    for (const auto& [k, v] : ports) {
      out << (first ? "" : ", ") << "\"" << JsonEscape(k) << "\": " << v;
      first = false;
    }
    out << "}\n";
    if (!out) return motion::Internal("cannot write port file " + tmp);
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    return motion::Internal("cannot rename port file to " + path);
  }
  return motion::Status::Ok();
}

GrpcServer::GrpcServer(ServerOptions options, Metrics* metrics)
    : options_(std::move(options)), metrics_(metrics) {}

GrpcServer::~GrpcServer() { Shutdown(); }

void GrpcServer::AddService(grpc::Service* service, const std::string& health_name) {
  services_.emplace_back(service, health_name);
}

motion::StatusOr<int> GrpcServer::Start() {
  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  builder.AddListeningPort(options_.host + ":" + std::to_string(options_.port),
                           grpc::InsecureServerCredentials(), &port_);
  builder.SetMaxReceiveMessageSize(options_.max_message_bytes);
  builder.SetMaxSendMessageSize(options_.max_message_bytes);
  for (auto& [service, name] : services_) builder.RegisterService(service);
  if (metrics_ != nullptr) {
    std::vector<std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>> creators;
    creators.push_back(metrics_->MakeGrpcInterceptorFactory());
    builder.experimental().SetInterceptorCreators(std::move(creators));
  }
  server_ = builder.BuildAndStart();
  if (!server_ || port_ == 0) {
    return motion::Status(motion::StatusCode::kUnavailable,
                          "cannot listen on " + options_.host + ":" + std::to_string(options_.port));
  }
  if (auto* health = server_->GetHealthCheckService()) {
    health->SetServingStatus(true);
    for (auto& [service, name] : services_) {
      if (!name.empty()) health->SetServingStatus(name, true);
    }
  }
  if (!options_.port_file.empty()) {
    std::map<std::string, int> ports = extra_ports_;
    ports["grpc"] = port_;
    if (metrics_ != nullptr) ports["metrics"] = metrics_->port();
    AMBULO_RETURN_IF_ERROR(WritePortFile(options_.port_file, ports));
  }
  LogInfo("listening", {{"service", options_.name},
                        {"grpc_port", static_cast<std::int64_t>(port_)},
                        {"metrics_port", static_cast<std::int64_t>(metrics_ ? metrics_->port() : 0)}});
  return port_;
}

void GrpcServer::WaitForShutdownSignal() {
  InstallSignalHandlers();
  WaitForSignal();
  LogInfo("shutting down", {{"service", options_.name}});
  Shutdown();
}

void GrpcServer::Shutdown() {
  if (!server_) return;
  if (auto* health = server_->GetHealthCheckService()) health->SetServingStatus(false);
  server_->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(5));
  server_->Wait();
  server_.reset();
}

}  // namespace ambulo::services

#include "services/common/service_main.h"

#include <CLI/CLI.hpp>

#include "services/common/config.h"
#include "services/common/log.h"
#include "services/common/metrics.h"
#include "services/common/server.h"

namespace ambulo::services {

int RunServiceMain(int argc, char** argv, const ServiceMainSpec& spec) {
  CLI::App app{spec.binary + ": Ambulo " + spec.health_name};
  ServerOptions options;
  options.name = spec.health_name;
  options.port = spec.default_port;
  int metrics_port = spec.default_metrics_port;
  std::string log_level = "info";
  app.add_option("--host", options.host, "Address to listen on")->capture_default_str();
  app.add_option("--port", options.port, "gRPC port (0 = pick a free one)")->capture_default_str();
  app.add_option("--metrics-port", metrics_port, "Prometheus /metrics port (0 = free one)")
      ->capture_default_str();
  app.add_option("--port-file", options.port_file, "Write the bound ports here as JSON");
  app.add_option("--max-message-bytes", options.max_message_bytes, "Largest gRPC message")
      ->capture_default_str();
  app.add_option("--log-level", log_level, "debug|info|warn|error")->capture_default_str();
  BindEnvironment(app);
  CLI11_PARSE(app, argc, argv);

  SetLogName(spec.binary);
  if (!SetLogLevel(log_level)) {
    LogError("unknown log level", {{"log_level", log_level}});
    return 2;
  }
  InstallSignalHandlers();
  try {
    Metrics metrics(options.host, metrics_port);
    std::unique_ptr<grpc::Service> service = spec.make_service();
    GrpcServer server(options, &metrics);
    server.AddService(service.get(), spec.health_name);
    auto port = server.Start();
    if (!port.ok()) {
      LogError("cannot start", {{"error", port.status().ToString()}});
      return 1;
    }
    server.WaitForShutdownSignal();
  } catch (const std::exception& e) {
    LogError("fatal", {{"error", std::string(e.what())}});
    return 1;
  }
  return 0;
}

}  // namespace ambulo::services

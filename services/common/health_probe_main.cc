// ambulo-health-probe: exits 0 when a gRPC server reports SERVING on grpc.health.v1, else 1.
// Used as the container HEALTHCHECK (Kubernetes uses its native gRPC probe instead).
//
//   ambulo-health-probe [--addr 127.0.0.1:50061] [--service ambulo.v1.ContextService]
//                       [--timeout-ms 1000]
#include <chrono>
#include <iostream>
#include <string>

#include <CLI/CLI.hpp>

#include "services/common/health_client.h"

int main(int argc, char** argv) {
  CLI::App app{"ambulo-health-probe: check a gRPC server's health service"};
  std::string address = "127.0.0.1:50051";
  std::string service;
  int timeout_ms = 1000;
  app.add_option("--addr", address, "host:port of the gRPC server");
  app.add_option("--service", service, "service name to check (empty: the whole server)");
  app.add_option("--timeout-ms", timeout_ms, "deadline of the check")->check(CLI::PositiveNumber);
  CLI11_PARSE(app, argc, argv);
  const ambulo::motion::Status status = ambulo::services::CheckHealth(
      address, service, std::chrono::milliseconds(timeout_ms));
  if (!status.ok()) {
    std::cerr << "ambulo-health-probe: " << status.message() << "\n";
    return 1;
  }
  std::cout << "SERVING\n";
  return 0;
}

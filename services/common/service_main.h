// The main() of a stateless compute service: flags/env, JSON logs, metrics, gRPC server with
// health and reflection, graceful shutdown on SIGTERM.
#pragma once

#include <functional>
#include <memory>
#include <string>

#include <grpcpp/grpcpp.h>
#include <grpcpp/impl/codegen/service_type.h>

namespace ambulo::services {

struct ServiceMainSpec {
  std::string binary;        // "ambulo-context"
  std::string health_name;   // "ambulo.v1.ContextService"
  int default_port = 0;
  int default_metrics_port = 0;
  // Builds the service once flags are parsed.
  std::function<std::unique_ptr<grpc::Service>()> make_service;
};

int RunServiceMain(int argc, char** argv, const ServiceMainSpec& spec);

}  // namespace ambulo::services

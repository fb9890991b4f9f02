// Prometheus metrics for every binary: a registry served on /metrics, plus standard gRPC server
// metrics (ambulo_grpc_requests_total{method,code}, ambulo_grpc_request_duration_seconds{method})
// recorded by an interceptor.
#pragma once

#include <memory>
#include <string>

#include <grpcpp/support/server_interceptor.h>
#include <prometheus/counter.h>
#include <prometheus/family.h>
#include <prometheus/gauge.h>
#include <prometheus/histogram.h>
#include <prometheus/registry.h>

namespace prometheus {
class Exposer;
}

namespace ambulo::services {

class Metrics {
 public:
  // Starts serving /metrics on host:port (port 0 = pick a free one).
  Metrics(const std::string& host, int port);
  ~Metrics();
  Metrics(const Metrics&) = delete;
  Metrics& operator=(const Metrics&) = delete;

  prometheus::Registry& registry() { return *registry_; }
  std::shared_ptr<prometheus::Registry> shared_registry() { return registry_; }
  int port() const { return port_; }

  // Interceptor factory for grpc::ServerBuilder::experimental().SetInterceptorCreators().
  std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface> MakeGrpcInterceptorFactory();

  prometheus::Family<prometheus::Counter>& grpc_requests() { return *grpc_requests_; }
  prometheus::Family<prometheus::Histogram>& grpc_latency() { return *grpc_latency_; }
  // Errors by kind: ambulo_errors_total{kind}.
  prometheus::Counter& Error(const std::string& kind);

  // Default latency buckets in seconds (0.5 ms .. 10 s).
  static prometheus::Histogram::BucketBoundaries LatencyBuckets();

 private:
  std::shared_ptr<prometheus::Registry> registry_;
  std::unique_ptr<prometheus::Exposer> exposer_;
  int port_ = 0;
  prometheus::Family<prometheus::Counter>* grpc_requests_ = nullptr;
  prometheus::Family<prometheus::Histogram>* grpc_latency_ = nullptr;
  prometheus::Family<prometheus::Counter>* errors_ = nullptr;
};

}  // namespace ambulo::services

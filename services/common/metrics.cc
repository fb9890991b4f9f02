#include "services/common/metrics.h"

#include <chrono>

#include <grpcpp/support/interceptor.h>
#include <prometheus/exposer.h>

namespace ambulo::services {
namespace {

// One per RPC: times it and counts its final status code.
class MetricsInterceptor final : public grpc::experimental::Interceptor {
 public:
  MetricsInterceptor(Metrics* metrics, std::string method)
      : metrics_(metrics), method_(std::move(method)), start_(std::chrono::steady_clock::now()) {}

  void Intercept(grpc::experimental::InterceptorBatchMethods* methods) override {
    using grpc::experimental::InterceptionHookPoints;
    if (methods->QueryInterceptionHookPoint(InterceptionHookPoints::PRE_SEND_STATUS)) {
      const grpc::Status status = methods->GetSendStatus();
      const double seconds =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
      metrics_->grpc_requests()
          .Add({{"method", method_}, {"code", CodeName(status.error_code())}})
          .Increment();
      metrics_->grpc_latency().Add({{"method", method_}}, Metrics::LatencyBuckets()).Observe(seconds);
    }
    methods->Proceed();
  }

 private:
  static std::string CodeName(grpc::StatusCode code) {
    static const char* const kNames[] = {
        "OK", "CANCELLED", "UNKNOWN", "INVALID_ARGUMENT", "DEADLINE_EXCEEDED", "NOT_FOUND",
        "ALREADY_EXISTS", "PERMISSION_DENIED", "RESOURCE_EXHAUSTED", "FAILED_PRECONDITION",
        "ABORTED", "OUT_OF_RANGE", "UNIMPLEMENTED", "INTERNAL", "UNAVAILABLE", "DATA_LOSS",
        "UNAUTHENTICATED"};
    const int i = static_cast<int>(code);
    return (i >= 0 && i <= 16) ? kNames[i] : "UNKNOWN";
  }

  Metrics* metrics_;
  std::string method_;
  std::chrono::steady_clock::time_point start_;
};

class MetricsInterceptorFactory final
    : public grpc::experimental::ServerInterceptorFactoryInterface {
 public:
  explicit MetricsInterceptorFactory(Metrics* metrics) : metrics_(metrics) {}
  grpc::experimental::Interceptor* CreateServerInterceptor(
      grpc::experimental::ServerRpcInfo* info) override {
    return new MetricsInterceptor(metrics_, info->method() ? info->method() : "unknown");
  }

 private:
  Metrics* metrics_;
};

}  // namespace

Metrics::Metrics(const std::string& host, int port) : registry_(std::make_shared<prometheus::Registry>()) {
  exposer_ = std::make_unique<prometheus::Exposer>(host + ":" + std::to_string(port));
  exposer_->RegisterCollectable(registry_);
  const auto ports = exposer_->GetListeningPorts();
  port_ = ports.empty() ? port : ports.front();
  grpc_requests_ = &prometheus::BuildCounter()
                        .Name("ambulo_grpc_requests_total")
                        .Help("gRPC requests handled, by method and status code")
                        .Register(*registry_);
  grpc_latency_ = &prometheus::BuildHistogram()
                       .Name("ambulo_grpc_request_duration_seconds")
                       .Help("gRPC request latency in seconds, by method")
                       .Register(*registry_);
  errors_ = &prometheus::BuildCounter()
                 .Name("ambulo_errors_total")
                 .Help("Errors by kind")
                 .Register(*registry_);
}

Metrics::~Metrics() = default;

std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>
Metrics::MakeGrpcInterceptorFactory() {
  return std::make_unique<MetricsInterceptorFactory>(this);
}

prometheus::Counter& Metrics::Error(const std::string& kind) { return errors_->Add({{"kind", kind}}); }

prometheus::Histogram::BucketBoundaries Metrics::LatencyBuckets() {
  return {0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10};
}

}  // namespace ambulo::services

#include "gateway/gateway_metrics.h"

namespace ambulo::gateway {

GatewayMetrics::GatewayMetrics(services::Metrics* metrics) : metrics_(metrics) {
  auto& reg = metrics->registry();
  frames_ = &prometheus::BuildCounter()
                 .Name("ambulo_ingest_frames_total")
                 .Help("IMU frames committed")
                 .Register(reg)
                 .Add({});
  bytes_ = &prometheus::BuildCounter()
                .Name("ambulo_ingest_bytes_total")
                .Help("Encoded chunk bytes committed")
                .Register(reg)
                .Add({});
  auto& chunks = prometheus::BuildCounter()
                     .Name("ambulo_ingest_chunks_total")
                     .Help("Upload chunks by outcome")
                     .Register(reg);
  chunks_stored_ = &chunks.Add({{"outcome", "stored"}});
  chunks_duplicate_ = &chunks.Add({{"outcome", "duplicate"}});
  chunks_rejected_ = &chunks.Add({{"outcome", "rejected"}});
  sessions_completed_ = &prometheus::BuildCounter()
                             .Name("ambulo_ingest_sessions_completed_total")
                             .Help("Sessions closed with a processing job enqueued")
                             .Register(reg)
                             .Add({});
  queue_depth_ = &prometheus::BuildGauge()
                      .Name("ambulo_job_queue_depth")
                      .Help("Jobs waiting in the queue")
                      .Register(reg)
                      .Add({});
  http_requests_ = &prometheus::BuildCounter()
                        .Name("ambulo_http_requests_total")
                        .Help("HTTP requests by route and status code")
                        .Register(reg);
  http_latency_ = &prometheus::BuildHistogram()
                       .Name("ambulo_http_request_duration_seconds")
                       .Help("HTTP request latency by route")
                       .Register(reg);
}

void GatewayMetrics::ObserveHttp(const std::string& route, int code, double seconds) {
  http_requests_->Add({{"route", route}, {"code", std::to_string(code)}}).Increment();
  http_latency_->Add({{"route", route}}, services::Metrics::LatencyBuckets()).Observe(seconds);
}

}  // namespace ambulo::gateway

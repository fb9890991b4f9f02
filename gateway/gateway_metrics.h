// The gateway's Prometheus metrics, registered on the process's services::Metrics registry.
//
//   ambulo_ingest_frames_total                  IMU frames committed
//   ambulo_ingest_bytes_total                   encoded chunk bytes committed
//   ambulo_ingest_chunks_total{outcome}         chunks by outcome: stored | duplicate | rejected
//   ambulo_ingest_sessions_completed_total      sessions closed (job enqueued)
//   ambulo_errors_total{kind}                   (services::Metrics) errors by kind
//   ambulo_job_queue_depth                      queued jobs, refreshed periodically
//   ambulo_http_requests_total{route,code}      HTTP requests
//   ambulo_http_request_duration_seconds{route} HTTP latency
//
// Thread-safety: prometheus-cpp metrics are thread-safe.
#pragma once

#include <string>

#include <prometheus/counter.h>
#include <prometheus/family.h>
#include <prometheus/gauge.h>
#include <prometheus/histogram.h>

#include "services/common/metrics.h"

namespace ambulo::gateway {

class GatewayMetrics {
 public:
  explicit GatewayMetrics(services::Metrics* metrics);

  prometheus::Counter& frames() { return *frames_; }
  prometheus::Counter& bytes() { return *bytes_; }
  prometheus::Counter& chunks_stored() { return *chunks_stored_; }
  prometheus::Counter& chunks_duplicate() { return *chunks_duplicate_; }
  prometheus::Counter& chunks_rejected() { return *chunks_rejected_; }
  prometheus::Counter& sessions_completed() { return *sessions_completed_; }
  prometheus::Gauge& queue_depth() { return *queue_depth_; }
  prometheus::Counter& Error(const std::string& kind) { return metrics_->Error(kind); }
  void ObserveHttp(const std::string& route, int code, double seconds);

 private:
  services::Metrics* metrics_;
  prometheus::Counter* frames_;
  prometheus::Counter* bytes_;
  prometheus::Counter* chunks_stored_;
  prometheus::Counter* chunks_duplicate_;
  prometheus::Counter* chunks_rejected_;
  prometheus::Counter* sessions_completed_;
  prometheus::Gauge* queue_depth_;
  prometheus::Family<prometheus::Counter>* http_requests_;
  prometheus::Family<prometheus::Histogram>* http_latency_;
};

}  // namespace ambulo::gateway

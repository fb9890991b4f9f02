# Alert rules for Ambulo (loaded by prometheus.yml here and by deploy/k8s/prometheus.yaml).
# Metric names: gateway/gateway_metrics.cc, services/common/metrics.cc, services/worker/worker.cc.
groups:
  - name: ambulo-availability
    rules:
      - alert: AmbuloTargetDown
        expr: up{job=~"gateway|worker|context|activity|calibration|trajectory"} == 0
        for: 1m
        labels:
          severity: critical
        annotations:
          summary: "{{ $labels.job }} at {{ $labels.instance }} is down"
          description: >-
            Prometheus could not scrape {{ $labels.job }} ({{ $labels.instance }}) for 1 minute.
            A stopped service makes the workers retry its jobs with backoff until it is back.
      - alert: AmbuloServiceMissing
        expr: absent(up{job="gateway"} == 1) or absent(up{job="worker"} == 1)
        for: 2m
        labels:
          severity: critical
        annotations:
          summary: "no gateway or no worker is being scraped"
          description: "Every gateway or every worker instance is down or gone from discovery."

  - name: ambulo-ingest
    rules:
      - record: ambulo:ingest_chunks_rejected:ratio_rate5m
        expr: >-
          sum(rate(ambulo_ingest_chunks_total{outcome="rejected"}[5m]))
          / clamp_min(sum(rate(ambulo_ingest_chunks_total[5m])), 1e-9)
      - alert: AmbuloIngestRejecting
        expr: ambulo:ingest_chunks_rejected:ratio_rate5m > 0.05
        for: 5m
        labels:
          severity: warning
        annotations:
          summary: "{{ $value | humanizePercentage }} of uploaded chunks are rejected"
          description: "Devices send chunks the gateway refuses (validation, auth, limits)."
      - alert: AmbuloIngestErrors
        expr: >-
          sum by (instance) (rate(ambulo_grpc_requests_total{job="gateway",
            method=~".*IngestService.*", code=~"INTERNAL|UNAVAILABLE|UNKNOWN|DATA_LOSS|DEADLINE_EXCEEDED"}[5m]))
          > 0.1
        for: 5m
        labels:
          severity: critical
        annotations:
          summary: "gateway {{ $labels.instance }} fails uploads ({{ $value }} errors/s)"
          description: "Server-side ingest errors: the database may be down or saturated."

  - name: ambulo-pipeline
    rules:
      - alert: AmbuloOldestQueuedJob
        expr: max(ambulo_worker_oldest_queued_age_seconds) > 900
        for: 5m
        labels:
          severity: warning
        annotations:
          summary: "the oldest queued job has waited {{ $value | humanizeDuration }}"
          description: "Workers do not keep up (or all are down): add workers or look at their logs."
      - alert: AmbuloJobsFailing
        expr: sum(rate(ambulo_worker_jobs_total{outcome="failed"}[15m])) > 0
        for: 15m
        labels:
          severity: warning
        annotations:
          summary: "process_session jobs end failed"
          description: "jobs.last_error says why; `ambulo status <session>` shows it per session."

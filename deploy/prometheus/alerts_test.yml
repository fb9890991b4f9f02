# Unit tests of alerts.yml: `promtool test rules alerts_test.yml` (run by tests/deploy).
rule_files:
  - alerts.yml
evaluation_interval: 15s
tests:
  - name: a service that stops answering fires AmbuloTargetDown after 1 minute
    interval: 15s
    input_series:
      - series: 'up{job="activity", instance="127.0.0.1:9462"}'
        values: '1 1 0 0 0 0 0 0'
      - series: 'up{job="gateway", instance="127.0.0.1:9460"}'
        values: '1 1 1 1 1 1 1 1'
    alert_rule_test:
      - eval_time: 45s
        alertname: AmbuloTargetDown
        exp_alerts: []
      - eval_time: 105s
        alertname: AmbuloTargetDown
        exp_alerts:
          - exp_labels: {severity: critical, job: activity, instance: "127.0.0.1:9462"}
            exp_annotations:
              summary: "activity at 127.0.0.1:9462 is down"
              description: >-
                Prometheus could not scrape activity (127.0.0.1:9462) for 1 minute.
                A stopped service makes the workers retry its jobs with backoff until it is back.
  - name: a queue that does not drain fires AmbuloOldestQueuedJob
    interval: 1m
    input_series:
      - series: 'ambulo_worker_oldest_queued_age_seconds{job="worker", instance="w1"}'
        values: '0 60 600 960 1020 1080 1140 1200 1260 1320'
    alert_rule_test:
      - eval_time: 4m
        alertname: AmbuloOldestQueuedJob
        exp_alerts: []
      - eval_time: 9m
        alertname: AmbuloOldestQueuedJob
        exp_alerts:
          - exp_labels: {severity: warning}
            exp_annotations:
              summary: "the oldest queued job has waited 22m 0s"
              description: "Workers do not keep up (or all are down): add workers or look at their logs."
  - name: rejected chunks above 5 % fire AmbuloIngestRejecting, below do not
    interval: 1m
    input_series:
      - series: 'ambulo_ingest_chunks_total{job="gateway", outcome="stored"}'
        values: '0+90x20'
      - series: 'ambulo_ingest_chunks_total{job="gateway", outcome="rejected"}'
        values: '0+10x20'
      - series: 'ambulo_ingest_chunks_total{job="gateway", outcome="duplicate"}'
        values: '0x20'
    alert_rule_test:
      - eval_time: 15m
        alertname: AmbuloIngestRejecting
        exp_alerts:
          - exp_labels: {severity: warning}
            exp_annotations:
              summary: "10% of uploaded chunks are rejected"
              description: "Devices send chunks the gateway refuses (validation, auth, limits)."
  - name: a healthy ingest fires nothing
    interval: 1m
    input_series:
      - series: 'ambulo_ingest_chunks_total{job="gateway", outcome="stored"}'
        values: '0+100x20'
      - series: 'ambulo_ingest_chunks_total{job="gateway", outcome="rejected"}'
        values: '0+1x20'
    alert_rule_test:
      - eval_time: 15m
        alertname: AmbuloIngestRejecting
        exp_alerts: []

# Prometheus for the Kubernetes deployment: finds every Ambulo pod through the DNS records of
# the headless Services (Debian's Prometheus build has no kubernetes_sd, and DNS needs no RBAC)
# and evaluates the same alert rules as the compose stack. alerts.yml below is a verbatim copy
# of deploy/prometheus/alerts.yml (tests/deploy checks that they are equal). With the Prometheus
# Operator, keep only the rules (as a PrometheusRule) and scrape the prometheus.io annotations.
apiVersion: v1
kind: ConfigMap
metadata:
  name: ambulo-prometheus
  namespace: ambulo
  labels:
    app.kubernetes.io/part-of: ambulo
data:
  prometheus.yml: |
    global:
      scrape_interval: 15s
      evaluation_interval: 15s
    rule_files:
      - /etc/ambulo-prometheus/alerts.yml
    scrape_configs:
      # One job per binary, named as in compose (gateway, worker, context, ...): the A records
      # of a headless Service are the addresses of its ready pods.
      - job_name: gateway
        dns_sd_configs:
          - names: [ambulo-gateway-pods.ambulo.svc.cluster.local]
            type: A
            port: 9460
      - job_name: worker
        dns_sd_configs:
          - names: [ambulo-worker.ambulo.svc.cluster.local]
            type: A
            port: 9465
      - job_name: context
        dns_sd_configs:
          - names: [ambulo-context.ambulo.svc.cluster.local]
            type: A
            port: 9461
      - job_name: activity
        dns_sd_configs:
          - names: [ambulo-activity.ambulo.svc.cluster.local]
            type: A
            port: 9462
      - job_name: calibration
        dns_sd_configs:
          - names: [ambulo-calibration.ambulo.svc.cluster.local]
            type: A
            port: 9463
      - job_name: trajectory
        dns_sd_configs:
          - names: [ambulo-trajectory.ambulo.svc.cluster.local]
            type: A
            port: 9464
  alerts.yml: |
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
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: ambulo-prometheus
  namespace: ambulo
  labels: &labels
    app.kubernetes.io/name: ambulo-prometheus
    app.kubernetes.io/part-of: ambulo
spec:
  replicas: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: ambulo-prometheus
  strategy: {type: Recreate}
  template:
    metadata:
      labels: *labels
    spec:
      automountServiceAccountToken: false
      securityContext:
        runAsNonRoot: true
        # the prometheus user of the Debian package in localhost/ambulo/prometheus
        runAsUser: 998
        runAsGroup: 998
        fsGroup: 998
        seccompProfile: {type: RuntimeDefault}
      containers:
        - name: prometheus
          image: localhost/ambulo/prometheus:dev
          imagePullPolicy: IfNotPresent
          env:
            - {name: AMBULO_PROMETHEUS_PORT, value: "9090"}
            # listen on the pod network, not only on loopback as in compose
            - {name: AMBULO_PROMETHEUS_LISTEN, value: "0.0.0.0"}
          ports:
            - {name: http, containerPort: 9090}
          readinessProbe:
            httpGet: {path: /-/ready, port: http}
            periodSeconds: 5
          livenessProbe:
            httpGet: {path: /-/healthy, port: http}
            initialDelaySeconds: 10
            periodSeconds: 10
          resources:
            requests: {cpu: 250m, memory: 512Mi}
            limits: {cpu: "1", memory: 2Gi}
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities: {drop: [ALL]}
          volumeMounts:
            - {name: config, mountPath: /etc/ambulo-prometheus, readOnly: true}
            - {name: data, mountPath: /var/lib/ambulo-prometheus}
      volumes:
        - name: config
          configMap: {name: ambulo-prometheus}
        - name: data
          emptyDir: {sizeLimit: 10Gi}
---
apiVersion: v1
kind: Service
metadata:
  name: ambulo-prometheus
  namespace: ambulo
  labels:
    app.kubernetes.io/name: ambulo-prometheus
    app.kubernetes.io/part-of: ambulo
spec:
  selector:
    app.kubernetes.io/name: ambulo-prometheus
  ports:
    - {name: http, port: 9090, targetPort: http}

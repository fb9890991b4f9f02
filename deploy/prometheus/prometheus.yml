# Prometheus for the compose stack (deploy/compose.yaml): every container uses host networking
# on loopback, so each binary is scraped at 127.0.0.1:<its metrics port> (defaults from
# docs/development.md). deploy/containers.sh renders a copy with other ports when the stack runs
# on non-default ones (the containerized test does). Kubernetes uses pod discovery instead
# (deploy/k8s/prometheus.yaml).
global:
  scrape_interval: 5s
  evaluation_interval: 5s
  external_labels:
    stack: ambulo

rule_files:
  - alerts.yml

scrape_configs:
  - job_name: prometheus
    static_configs:
      - targets: ['127.0.0.1:9090']
  - job_name: gateway
    static_configs:
      - targets: ['127.0.0.1:9460']
  - job_name: worker
    static_configs:
      - targets: ['127.0.0.1:9465']
  - job_name: context
    static_configs:
      - targets: ['127.0.0.1:9461']
        labels: {service: ambulo.v1.ContextService}
  - job_name: activity
    static_configs:
      - targets: ['127.0.0.1:9462']
        labels: {service: ambulo.v1.ActivityService}
  - job_name: calibration
    static_configs:
      - targets: ['127.0.0.1:9463']
        labels: {service: ambulo.v1.CalibrationService}
  - job_name: trajectory
    static_configs:
      - targets: ['127.0.0.1:9464']
        labels: {service: ambulo.v1.TrajectoryService}

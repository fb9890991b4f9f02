# Non-secret configuration shared by the Ambulo pods, as AMBULO_* environment variables
# (every flag of every binary is also an AMBULO_* variable, docs/development.md).
apiVersion: v1
kind: ConfigMap
metadata:
  name: ambulo-config
  namespace: ambulo
  labels:
    app.kubernetes.io/part-of: ambulo
data:
  AMBULO_LOG_LEVEL: info
  # Pods listen on every interface of their pod network (compose uses 127.0.0.1 on the host).
  AMBULO_HOST: 0.0.0.0
  # The four services are headless Services: the DNS name resolves to every ready pod.
  AMBULO_CONTEXT_ADDR: dns:///ambulo-context.ambulo.svc.cluster.local:50061
  AMBULO_ACTIVITY_ADDR: dns:///ambulo-activity.ambulo.svc.cluster.local:50062
  AMBULO_CALIBRATION_ADDR: dns:///ambulo-calibration.ambulo.svc.cluster.local:50063
  AMBULO_TRAJECTORY_ADDR: dns:///ambulo-trajectory.ambulo.svc.cluster.local:50064
  AMBULO_CONCURRENCY: "2"
  AMBULO_POOL_SIZE: "8"

# ambulo-worker: pipeline workers. Each claims process_session jobs from the PostgreSQL queue
# with a lease, calls the four services and writes the results in one transaction; a pod killed
# mid-job loses nothing (the lease expires and another worker re-runs the job). So workers scale
# freely: CPU-based autoscaling here; with prometheus-adapter, scale on
# ambulo_worker_oldest_queued_age_seconds instead (docs/deploy.md).
apiVersion: apps/v1
kind: Deployment
metadata:
  name: ambulo-worker
  namespace: ambulo
  labels: &labels
    app.kubernetes.io/name: ambulo-worker
    app.kubernetes.io/part-of: ambulo
spec:
  replicas: 2
  selector:
    matchLabels:
      app.kubernetes.io/name: ambulo-worker
  template:
    metadata:
      labels: *labels
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "9465"
    spec:
      automountServiceAccountToken: false
      # A job in flight is committed or abandoned (lease) — a long grace lets it commit.
      terminationGracePeriodSeconds: 60
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        seccompProfile: {type: RuntimeDefault}
      containers:
        - name: worker
          image: localhost/ambulo/worker:dev
          imagePullPolicy: IfNotPresent
          envFrom:
            - configMapRef: {name: ambulo-config}
          env:
            - {name: AMBULO_PORT, value: "50065"}
            - {name: AMBULO_METRICS_PORT, value: "9465"}
            - name: AMBULO_WORKER_ID
              valueFrom:
                fieldRef: {fieldPath: metadata.name}
            - name: AMBULO_DATABASE_URL
              valueFrom:
                secretKeyRef: {name: ambulo-database, key: AMBULO_DATABASE_URL}
          ports:
            - {name: grpc-health, containerPort: 50065}
            - {name: metrics, containerPort: 9465}
          readinessProbe:
            grpc: {port: 50065}
            periodSeconds: 5
            failureThreshold: 2
          livenessProbe:
            grpc: {port: 50065}
            initialDelaySeconds: 10
            periodSeconds: 10
            failureThreshold: 3
          resources:
            requests: {cpu: 250m, memory: 256Mi}
            limits: {cpu: "1", memory: 1Gi}
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities: {drop: [ALL]}
---
apiVersion: v1
kind: Service
metadata:
  name: ambulo-worker
  namespace: ambulo
  labels:
    app.kubernetes.io/name: ambulo-worker
    app.kubernetes.io/part-of: ambulo
spec:
  clusterIP: None  # only for metrics scraping and health; workers take no requests
  selector:
    app.kubernetes.io/name: ambulo-worker
  ports:
    - {name: metrics, port: 9465, targetPort: metrics}
---
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: ambulo-worker
  namespace: ambulo
  labels:
    app.kubernetes.io/part-of: ambulo
spec:
  scaleTargetRef:
    apiVersion: apps/v1
    kind: Deployment
    name: ambulo-worker
  minReplicas: 2
  maxReplicas: 20
  metrics:
    - type: Resource
      resource:
        name: cpu
        target: {type: Utilization, averageUtilization: 60}
  behavior:
    scaleDown:
      stabilizationWindowSeconds: 600
---
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: ambulo-worker
  namespace: ambulo
  labels:
    app.kubernetes.io/part-of: ambulo
spec:
  maxUnavailable: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: ambulo-worker

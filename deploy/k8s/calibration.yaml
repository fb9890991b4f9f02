# ambulo-calibration: the stateless CalibrationService (no database; models arrive in each request).
# Scales horizontally: a headless Service publishes every ready pod, the workers spread calls
# over them, and the HorizontalPodAutoscaler adds pods on CPU.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: ambulo-calibration
  namespace: ambulo
  labels: &labels
    app.kubernetes.io/name: ambulo-calibration
    app.kubernetes.io/part-of: ambulo
spec:
  replicas: 2
  selector:
    matchLabels:
      app.kubernetes.io/name: ambulo-calibration
  strategy:
    type: RollingUpdate
    rollingUpdate: {maxUnavailable: 0, maxSurge: 1}
  template:
    metadata:
      labels: *labels
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "9463"
    spec:
      automountServiceAccountToken: false
      terminationGracePeriodSeconds: 20
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        seccompProfile: {type: RuntimeDefault}
      containers:
        - name: calibration
          image: localhost/ambulo/calibration:dev
          imagePullPolicy: IfNotPresent
          envFrom:
            - configMapRef: {name: ambulo-config}
          env:
            - {name: AMBULO_PORT, value: "50063"}
            - {name: AMBULO_METRICS_PORT, value: "9463"}
          ports:
            - {name: grpc, containerPort: 50063}
            - {name: metrics, containerPort: 9463}
          readinessProbe:
            grpc: {port: 50063, service: ambulo.v1.CalibrationService}
            periodSeconds: 5
            failureThreshold: 2
          livenessProbe:
            grpc: {port: 50063}
            initialDelaySeconds: 5
            periodSeconds: 10
            failureThreshold: 3
          resources:
            requests: {cpu: 250m, memory: 256Mi}
            limits: {cpu: 1, memory: 1Gi}
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities: {drop: [ALL]}
---
apiVersion: v1
kind: Service
metadata:
  name: ambulo-calibration
  namespace: ambulo
  labels:
    app.kubernetes.io/name: ambulo-calibration
    app.kubernetes.io/part-of: ambulo
spec:
  clusterIP: None  # headless: gRPC clients resolve every pod instead of pinning one connection
  selector:
    app.kubernetes.io/name: ambulo-calibration
  ports:
    - {name: grpc, port: 50063, targetPort: grpc}
    - {name: metrics, port: 9463, targetPort: metrics}
---
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: ambulo-calibration
  namespace: ambulo
  labels:
    app.kubernetes.io/part-of: ambulo
spec:
  scaleTargetRef:
    apiVersion: apps/v1
    kind: Deployment
    name: ambulo-calibration
  minReplicas: 2
  maxReplicas: 10
  metrics:
    - type: Resource
      resource:
        name: cpu
        target: {type: Utilization, averageUtilization: 70}
  behavior:
    scaleDown:
      stabilizationWindowSeconds: 300
---
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: ambulo-calibration
  namespace: ambulo
  labels:
    app.kubernetes.io/part-of: ambulo
spec:
  minAvailable: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: ambulo-calibration

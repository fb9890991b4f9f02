# ambulo-activity: the stateless ActivityService (no database; models arrive in each request).
# Scales horizontally: a headless Service publishes every ready pod, the workers spread calls
# over them, and the HorizontalPodAutoscaler adds pods on CPU.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: ambulo-activity
  namespace: ambulo
  labels: &labels
    app.kubernetes.io/name: ambulo-activity
    app.kubernetes.io/part-of: ambulo
spec:
  replicas: 2
  selector:
    matchLabels:
      app.kubernetes.io/name: ambulo-activity
  strategy:
    type: RollingUpdate
    rollingUpdate: {maxUnavailable: 0, maxSurge: 1}
  template:
    metadata:
      labels: *labels
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "9462"
    spec:
      automountServiceAccountToken: false
      terminationGracePeriodSeconds: 20
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        seccompProfile: {type: RuntimeDefault}
      containers:
        - name: activity
          image: localhost/ambulo/activity:dev
          imagePullPolicy: IfNotPresent
          envFrom:
            - configMapRef: {name: ambulo-config}
          env:
            - {name: AMBULO_PORT, value: "50062"}
            - {name: AMBULO_METRICS_PORT, value: "9462"}
          ports:
            - {name: grpc, containerPort: 50062}
            - {name: metrics, containerPort: 9462}
          readinessProbe:
            grpc: {port: 50062, service: ambulo.v1.ActivityService}
            periodSeconds: 5
            failureThreshold: 2
          livenessProbe:
            grpc: {port: 50062}
            initialDelaySeconds: 5
            periodSeconds: 10
            failureThreshold: 3
          resources:
            requests: {cpu: 500m, memory: 256Mi}
            limits: {cpu: 2, memory: 1Gi}
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities: {drop: [ALL]}
---
apiVersion: v1
kind: Service
metadata:
  name: ambulo-activity
  namespace: ambulo
  labels:
    app.kubernetes.io/name: ambulo-activity
    app.kubernetes.io/part-of: ambulo
spec:
  clusterIP: None  # headless: gRPC clients resolve every pod instead of pinning one connection
  selector:
    app.kubernetes.io/name: ambulo-activity
  ports:
    - {name: grpc, port: 50062, targetPort: grpc}
    - {name: metrics, port: 9462, targetPort: metrics}
---
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: ambulo-activity
  namespace: ambulo
  labels:
    app.kubernetes.io/part-of: ambulo
spec:
  scaleTargetRef:
    apiVersion: apps/v1
    kind: Deployment
    name: ambulo-activity
  minReplicas: 2
  maxReplicas: 20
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
  name: ambulo-activity
  namespace: ambulo
  labels:
    app.kubernetes.io/part-of: ambulo
spec:
  minAvailable: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: ambulo-activity

# ambulo-gateway: the front door (ingest over gRPC and HTTP, auth, admin, query API). Stateless
# apart from PostgreSQL, so any number of replicas can run behind the Service; put an ingress
# (TLS, HTTP/2 for gRPC) in front of it.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: ambulo-gateway
  namespace: ambulo
  labels: &labels
    app.kubernetes.io/name: ambulo-gateway
    app.kubernetes.io/part-of: ambulo
spec:
  replicas: 2
  selector:
    matchLabels:
      app.kubernetes.io/name: ambulo-gateway
  strategy:
    type: RollingUpdate
    rollingUpdate: {maxUnavailable: 0, maxSurge: 1}
  template:
    metadata:
      labels: *labels
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "9460"
    spec:
      automountServiceAccountToken: false
      terminationGracePeriodSeconds: 30
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile: {type: RuntimeDefault}
      containers:
        - name: gateway
          image: localhost/ambulo/gateway:dev
          imagePullPolicy: IfNotPresent
          envFrom:
            - configMapRef: {name: ambulo-config}
          env:
            - {name: AMBULO_PORT, value: "50051"}
            - {name: AMBULO_HTTP_PORT, value: "8080"}
            - {name: AMBULO_METRICS_PORT, value: "9460"}
            - name: AMBULO_DATABASE_URL
              valueFrom:
                secretKeyRef: {name: ambulo-database, key: AMBULO_DATABASE_URL}
          ports:
            - {name: grpc, containerPort: 50051}
            - {name: http, containerPort: 8080}
            - {name: metrics, containerPort: 9460}
          readinessProbe:
            grpc: {port: 50051}
            periodSeconds: 5
            failureThreshold: 2
          livenessProbe:
            grpc: {port: 50051}
            initialDelaySeconds: 10
            periodSeconds: 10
            failureThreshold: 3
          resources:
            requests: {cpu: 500m, memory: 256Mi}
            limits: {cpu: "2", memory: 1Gi}
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities: {drop: [ALL]}
---
apiVersion: v1
kind: Service
metadata:
  name: ambulo-gateway
  namespace: ambulo
  labels:
    app.kubernetes.io/name: ambulo-gateway
    app.kubernetes.io/part-of: ambulo
spec:
  selector:
    app.kubernetes.io/name: ambulo-gateway
  ports:
    - {name: grpc, port: 50051, targetPort: grpc}
    - {name: http, port: 8080, targetPort: http}
    - {name: metrics, port: 9460, targetPort: metrics}
---
# Headless twin of the Service above: its DNS A records list every ready gateway pod, which is
# how Prometheus finds them (deploy/k8s/prometheus.yaml).
apiVersion: v1
kind: Service
metadata:
  name: ambulo-gateway-pods
  namespace: ambulo
  labels:
    app.kubernetes.io/name: ambulo-gateway
    app.kubernetes.io/part-of: ambulo
spec:
  clusterIP: None
  selector:
    app.kubernetes.io/name: ambulo-gateway
  ports:
    - {name: metrics, port: 9460, targetPort: metrics}
---
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: ambulo-gateway
  namespace: ambulo
  labels:
    app.kubernetes.io/part-of: ambulo
spec:
  scaleTargetRef:
    apiVersion: apps/v1
    kind: Deployment
    name: ambulo-gateway
  minReplicas: 2
  maxReplicas: 10
  metrics:
    - type: Resource
      resource:
        name: cpu
        target: {type: Utilization, averageUtilization: 70}
---
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: ambulo-gateway
  namespace: ambulo
  labels:
    app.kubernetes.io/part-of: ambulo
spec:
  minAvailable: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: ambulo-gateway

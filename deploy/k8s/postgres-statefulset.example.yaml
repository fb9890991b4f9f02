# EXAMPLE: PostgreSQL is an external dependency of Ambulo (a managed PostgreSQL 15, or an operator
# such as CloudNativePG with streaming replicas and backups). This single-instance StatefulSet,
# from the same localhost/ambulo/postgres image as the compose stack, is for trying the
# manifests out; it has no replication, no backups and no failover.
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: ambulo-postgres
  namespace: ambulo
  labels: &labels
    app.kubernetes.io/name: ambulo-postgres
    app.kubernetes.io/part-of: ambulo
spec:
  serviceName: ambulo-postgres
  replicas: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: ambulo-postgres
  template:
    metadata:
      labels: *labels
    spec:
      automountServiceAccountToken: false
      terminationGracePeriodSeconds: 60
      securityContext:
        runAsNonRoot: true
        # The postgres user of the image (uid 999, fixed in deploy/docker/postgres.Dockerfile).
        runAsUser: 999
        fsGroup: 999
        seccompProfile: {type: RuntimeDefault}
      containers:
        - name: postgres
          image: localhost/ambulo/postgres:dev
          imagePullPolicy: IfNotPresent
          env:
            - {name: AMBULO_PG_LISTEN, value: "*"}
            - {name: PGPORT, value: "5432"}
            - name: AMBULO_PG_PASSWORD
              valueFrom:
                secretKeyRef: {name: ambulo-database, key: AMBULO_PG_PASSWORD}
          ports:
            - {name: postgres, containerPort: 5432}
          readinessProbe:
            exec: {command: [pg_isready, -h, 127.0.0.1, -p, "5432", -q]}
            periodSeconds: 5
          livenessProbe:
            exec: {command: [pg_isready, -h, 127.0.0.1, -p, "5432", -q]}
            initialDelaySeconds: 30
            periodSeconds: 10
          resources:
            requests: {cpu: "1", memory: 2Gi}
            limits: {cpu: "4", memory: 8Gi}
          securityContext:
            allowPrivilegeEscalation: false
            capabilities: {drop: [ALL]}
          volumeMounts:
            - {name: data, mountPath: /var/lib/ambulo-pg}
  volumeClaimTemplates:
    - metadata:
        name: data
      spec:
        accessModes: [ReadWriteOnce]
        resources:
          requests: {storage: 100Gi}
---
apiVersion: v1
kind: Service
metadata:
  name: ambulo-postgres
  namespace: ambulo
  labels:
    app.kubernetes.io/name: ambulo-postgres
    app.kubernetes.io/part-of: ambulo
spec:
  clusterIP: None
  selector:
    app.kubernetes.io/name: ambulo-postgres
  ports:
    - {name: postgres, port: 5432, targetPort: postgres}

# One-shot schema migration (`ambulo migrate`; migrations are embedded in the binary). Run it
# before rolling out a new version: migrations only add, so old pods keep working meanwhile.
apiVersion: batch/v1
kind: Job
metadata:
  name: ambulo-migrate
  namespace: ambulo
  labels:
    app.kubernetes.io/name: ambulo-migrate
    app.kubernetes.io/part-of: ambulo
spec:
  backoffLimit: 5
  ttlSecondsAfterFinished: 3600
  template:
    metadata:
      labels:
        app.kubernetes.io/name: ambulo-migrate
        app.kubernetes.io/part-of: ambulo
    spec:
      restartPolicy: OnFailure
      automountServiceAccountToken: false
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        seccompProfile: {type: RuntimeDefault}
      containers:
        - name: migrate
          image: localhost/ambulo/cli:dev
          imagePullPolicy: IfNotPresent
          args: ["migrate", "--json"]
          env:
            - name: AMBULO_DATABASE_URL
              valueFrom:
                secretKeyRef: {name: ambulo-database, key: AMBULO_DATABASE_URL}
          resources:
            requests: {cpu: 100m, memory: 64Mi}
            limits: {cpu: 500m, memory: 256Mi}
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities: {drop: [ALL]}

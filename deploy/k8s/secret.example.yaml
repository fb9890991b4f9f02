# EXAMPLE ONLY — not a real credential. Create your own, e.g.
#   kubectl -n ambulo create secret generic ambulo-database \
#     --from-literal=AMBULO_DATABASE_URL='host=pg.example.internal port=5432 dbname=ambulo user=ambulo password=... sslmode=verify-full'
# PostgreSQL is an external dependency (a managed service or your own cluster); postgres-statefulset.example.yaml
# shows a single-instance StatefulSet for trying things out, which reads AMBULO_PG_PASSWORD from here.
apiVersion: v1
kind: Secret
metadata:
  name: ambulo-database
  namespace: ambulo
  labels:
    app.kubernetes.io/part-of: ambulo
type: Opaque
stringData:
  AMBULO_DATABASE_URL: "host=ambulo-postgres.ambulo.svc.cluster.local port=5432 dbname=ambulo user=ambulo password=change-me-example-only"
  AMBULO_PG_PASSWORD: "change-me-example-only"

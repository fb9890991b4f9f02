# Everything of Ambulo lives in one namespace. Apply in order (docs/deploy.md):
#   kubectl apply -f namespace.yaml -f configmap.yaml -f secret.example.yaml   (your own secret!)
#   kubectl apply -f migrate-job.yaml && kubectl -n ambulo wait --for=condition=complete job/ambulo-migrate
#   kubectl apply -f context.yaml -f activity.yaml -f calibration.yaml -f trajectory.yaml \
#                 -f gateway.yaml -f worker.yaml -f prometheus.yaml
apiVersion: v1
kind: Namespace
metadata:
  name: ambulo
  labels:
    app.kubernetes.io/part-of: ambulo

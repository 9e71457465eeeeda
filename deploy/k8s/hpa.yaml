# Scale workers on queue depth: the coordinator's /metrics gauge
# relief_tiles{state="queued"}, exposed to the HPA as the external metric
# relief_tiles_queued by prometheus-adapter (rule in docs/operations.md).
# Target: about 32 queued tiles per worker, between 1 and 20 workers.
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: relief-worker
  labels:
    app.kubernetes.io/part-of: relief
spec:
  scaleTargetRef:
    apiVersion: apps/v1
    kind: Deployment
    name: relief-worker
  minReplicas: 1
  maxReplicas: 20
  metrics:
    - type: External
      external:
        metric:
          name: relief_tiles_queued
        target:
          type: AverageValue
          averageValue: "32"
  behavior:
    scaleDown:
      stabilizationWindowSeconds: 300
      policies:
        - type: Pods
          value: 2
          periodSeconds: 60

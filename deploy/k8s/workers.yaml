# The workers: as many replicas as you like (or the HPA in hpa.yaml). Each
# serves /healthz (alive) and /readyz (registered, not draining) on port 8080
# for the probes. On termination the preStop hook sends SIGTERM and waits:
# the worker finishes its tile, uploads it and deregisters. If that outlasts
# the grace period, the kubelet's own SIGTERM is the second one: the worker
# cancels the render and releases the lease (the tile is re-queued at once).
apiVersion: apps/v1
kind: Deployment
metadata:
  name: relief-worker
  labels:
    app.kubernetes.io/name: relief-worker
    app.kubernetes.io/part-of: relief
spec:
  replicas: 2
  selector:
    matchLabels:
      app.kubernetes.io/name: relief-worker
  template:
    metadata:
      labels:
        app.kubernetes.io/name: relief-worker
        app.kubernetes.io/part-of: relief
    spec:
      securityContext:
        runAsUser: 10001
        runAsGroup: 10001
      terminationGracePeriodSeconds: 300
      containers:
        - name: worker
          image: relief:latest
          command: ["/usr/local/bin/relief-worker"]
          args:
            - --coordinator
            - http://relief-coordinator:7878
            - --health-listen
            - 0.0.0.0:8080
            - --max-jobs
            - "2"
          env:
            - name: RELIEF_WORKER_TOKEN
              valueFrom:
                secretKeyRef:
                  name: relief-tokens
                  key: worker-token
          ports:
            - name: health
              containerPort: 8080
          livenessProbe:
            httpGet:
              path: /healthz
              port: health
            periodSeconds: 10
            failureThreshold: 3
          readinessProbe:
            httpGet:
              path: /readyz
              port: health
            periodSeconds: 5
          lifecycle:
            preStop:
              exec:
                command: ["/bin/sh", "-c", "kill -TERM 1; while kill -0 1 2>/dev/null; do sleep 1; done"]
          resources:
            requests:
              cpu: "2"
              memory: 1Gi

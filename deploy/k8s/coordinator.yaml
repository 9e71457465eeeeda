# The coordinator: one replica (it owns the SQLite store), Recreate so that
# two never open the same volume, a PVC for --data, and a Service.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: relief-coordinator-data
  labels:
    app.kubernetes.io/part-of: relief
spec:
  accessModes: ["ReadWriteOnce"]
  resources:
    requests:
      storage: 10Gi
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: relief-coordinator
  labels:
    app.kubernetes.io/name: relief-coordinator
    app.kubernetes.io/part-of: relief
spec:
  replicas: 1
  strategy:
    type: Recreate
  selector:
    matchLabels:
      app.kubernetes.io/name: relief-coordinator
  template:
    metadata:
      labels:
        app.kubernetes.io/name: relief-coordinator
        app.kubernetes.io/part-of: relief
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "7878"
        prometheus.io/path: /metrics
    spec:
      securityContext:
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
      terminationGracePeriodSeconds: 30
      containers:
        - name: coordinator
          image: relief:latest
          command: ["/usr/local/bin/relief-coordinator"]
          args: ["--listen", "0.0.0.0:7878", "--data", "/var/lib/relief"]
          env:
            - name: RELIEF_CLIENT_TOKEN
              valueFrom:
                secretKeyRef:
                  name: relief-tokens
                  key: client-token
            - name: RELIEF_WORKER_TOKEN
              valueFrom:
                secretKeyRef:
                  name: relief-tokens
                  key: worker-token
          ports:
            - name: http
              containerPort: 7878
          livenessProbe:
            httpGet:
              path: /healthz
              port: http
            periodSeconds: 10
            failureThreshold: 3
          readinessProbe:
            httpGet:
              path: /healthz
              port: http
            periodSeconds: 5
          resources:
            requests:
              cpu: 500m
              memory: 512Mi
          volumeMounts:
            - name: data
              mountPath: /var/lib/relief
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: relief-coordinator-data
---
apiVersion: v1
kind: Service
metadata:
  name: relief-coordinator
  labels:
    app.kubernetes.io/name: relief-coordinator
    app.kubernetes.io/part-of: relief
spec:
  selector:
    app.kubernetes.io/name: relief-coordinator
  ports:
    - name: http
      port: 7878
      targetPort: http

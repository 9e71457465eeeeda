# The two bearer tokens. Replace the values before applying, e.g.:
#   kubectl create secret generic relief-tokens \
#     --from-literal=client-token=$(openssl rand -hex 32) \
#     --from-literal=worker-token=$(openssl rand -hex 32)
apiVersion: v1
kind: Secret
metadata:
  name: relief-tokens
  labels:
    app.kubernetes.io/part-of: relief
type: Opaque
stringData:
  client-token: change-me-client
  worker-token: change-me-worker

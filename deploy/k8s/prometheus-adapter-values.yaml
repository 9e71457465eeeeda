# prometheus-adapter (Helm chart prometheus-community/prometheus-adapter)
# values: turn the coordinator's relief_tiles{state="queued"} into the
# external metric relief_tiles_queued that hpa.yaml scales on.
rules:
  external:
    - seriesQuery: 'relief_tiles{state="queued"}'
      resources:
        namespaced: false
      name:
        as: relief_tiles_queued
      metricsQuery: 'sum(relief_tiles{state="queued"})'

# The server's settings as ASTROCONV_* variables (docs/SERVING.md); flags in the image's command
# would win over these.
apiVersion: v1
kind: ConfigMap
metadata:
  name: astroconv-config
  labels: {app.kubernetes.io/name: astroconv}
data:
  ASTROCONV_MODELS: /models/current.bundle
  ASTROCONV_LISTEN: 0.0.0.0:50051
  ASTROCONV_METRICS_LISTEN: 0.0.0.0:9464
  ASTROCONV_LOG_FORMAT: json
  ASTROCONV_SHUTDOWN_GRACE: "10"
  ASTROCONV_WATCH_INTERVAL: "5"

# Queries are CPU-bound (the evaluator): scale on CPU.
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: astroconv-predictor
spec:
  scaleTargetRef: {apiVersion: apps/v1, kind: Deployment, name: astroconv-predictor}
  minReplicas: 2
  maxReplicas: 8
  metrics:
    - type: Resource
      resource:
        name: cpu
        target: {type: Utilization, averageUtilization: 70}
  behavior:
    scaleDown:
      stabilizationWindowSeconds: 300

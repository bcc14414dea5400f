apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: astroconv-predictor
spec:
  minAvailable: 1
  selector:
    matchLabels: {app.kubernetes.io/name: astroconv, app.kubernetes.io/component: predictor}

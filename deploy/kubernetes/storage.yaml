# Bundles live on a shared volume: the training Job writes, the predictors read (and reload
# when /models/current.bundle changes).
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: astroconv-models
spec:
  accessModes: [ReadWriteMany]
  resources:
    requests: {storage: 5Gi}
---
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: astroconv-data
spec:
  accessModes: [ReadWriteOnce]
  resources:
    requests: {storage: 20Gi}

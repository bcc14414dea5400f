apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
labels:
  - pairs: {app.kubernetes.io/part-of: astroconv}
resources:
  - configmap.yaml
  - storage.yaml
  - deployment.yaml
  - service.yaml
  - pdb.yaml
  - hpa.yaml
  - train-job.yaml
images:
  - name: astroconv
    newTag: latest

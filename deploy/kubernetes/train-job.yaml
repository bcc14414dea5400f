# Simulates a dataset and trains a bundle onto the models volume, then makes it current
# (written under a temporary name and renamed, so a predictor never reads a partial file).
apiVersion: batch/v1
kind: Job
metadata:
  name: astroconv-train
spec:
  backoffLimit: 1
  ttlSecondsAfterFinished: 86400
  template:
    metadata:
      labels: {app.kubernetes.io/name: astroconv, app.kubernetes.io/component: trainer}
    spec:
      restartPolicy: Never
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile: {type: RuntimeDefault}
      containers:
        - name: train
          image: astroconv:latest
          imagePullPolicy: IfNotPresent
          command: ["/bin/sh", "-c"]
          args:
            - >-
              astroconv simulate --scenario constrained --runs 10100 --seed 1 --out /data/constrained-10100.h5 --resume --quiet &&
              astroconv train --data /data/constrained-10100.h5 --hyper /opt/astroconv/models/constrained-case1.csv
              --out /models/constrained-10100.bundle --quiet --json &&
              cp /models/constrained-10100.bundle /models/.current.tmp && mv /models/.current.tmp /models/current.bundle
          resources:
            requests: {cpu: "2", memory: 2Gi}
            limits: {cpu: "4", memory: 4Gi}
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities: {drop: [ALL]}
          volumeMounts:
            - {name: models, mountPath: /models}
            - {name: data, mountPath: /data}
      volumes:
        - name: models
          persistentVolumeClaim: {claimName: astroconv-models}
        - name: data
          persistentVolumeClaim: {claimName: astroconv-data}

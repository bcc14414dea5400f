# The predictor: replicas behind one Service, probed through the gRPC health service.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: astroconv-predictor
  labels: {app.kubernetes.io/name: astroconv, app.kubernetes.io/component: predictor}
spec:
  replicas: 2
  revisionHistoryLimit: 5
  selector:
    matchLabels: {app.kubernetes.io/name: astroconv, app.kubernetes.io/component: predictor}
  strategy:
    type: RollingUpdate
    rollingUpdate: {maxUnavailable: 0, maxSurge: 1}
  template:
    metadata:
      labels: {app.kubernetes.io/name: astroconv, app.kubernetes.io/component: predictor}
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "9464"
        prometheus.io/path: /metrics
    spec:
      # In-flight calls get --shutdown-grace (10 s) after SIGTERM; the pod gets a little more.
      terminationGracePeriodSeconds: 20
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile: {type: RuntimeDefault}
      containers:
        - name: predictor
          image: astroconv:latest
          imagePullPolicy: IfNotPresent
          envFrom:
            - configMapRef: {name: astroconv-config}
          ports:
            - {name: grpc, containerPort: 50051, protocol: TCP}
            - {name: metrics, containerPort: 9464, protocol: TCP}
          # Native gRPC probes (Kubernetes >= 1.24) on grpc.health.v1.Health.
          startupProbe:
            grpc: {port: 50051}
            periodSeconds: 2
            failureThreshold: 30
          readinessProbe:
            grpc: {port: 50051, service: astroconv.v1.ConvergencePredictor}
            periodSeconds: 5
            failureThreshold: 2
          livenessProbe:
            grpc: {port: 50051}
            periodSeconds: 10
            failureThreshold: 3
          resources:
            # A 10,100-run bundle: 164 MB resident; a query uses up to 2 cores for ~4 ms.
            requests: {cpu: "1", memory: 256Mi}
            limits: {cpu: "2", memory: 1Gi}
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities: {drop: [ALL]}
          volumeMounts:
            - {name: models, mountPath: /models, readOnly: true}
      volumes:
        - name: models
          persistentVolumeClaim: {claimName: astroconv-models, readOnly: true}

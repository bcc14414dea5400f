apiVersion: v1
kind: Service
metadata:
  name: astroconv-predictor
  labels: {app.kubernetes.io/name: astroconv, app.kubernetes.io/component: predictor}
spec:
  selector: {app.kubernetes.io/name: astroconv, app.kubernetes.io/component: predictor}
  ports:
    - {name: grpc, port: 50051, targetPort: grpc, protocol: TCP, appProtocol: grpc}
    - {name: metrics, port: 9464, targetPort: metrics, protocol: TCP}

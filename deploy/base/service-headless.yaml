# Headless Service: DNS returns one A record per ready pod, so gRPC clients
# balance calls themselves:
#   facetune --target dns:///facetune-headless.<namespace>.svc.cluster.local:8080
# with the round_robin policy (the CLI sets it for dns:/// targets).
apiVersion: v1
kind: Service
metadata:
  name: facetune-headless
  labels:
    app.kubernetes.io/name: facetune
    app.kubernetes.io/component: server
spec:
  clusterIP: None
  publishNotReadyAddresses: false
  selector:
    app.kubernetes.io/name: facetune
    app.kubernetes.io/component: server
  ports:
    - name: grpc
      port: 8080
      targetPort: grpc
      protocol: TCP
      appProtocol: kubernetes.io/h2c

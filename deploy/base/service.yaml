# ClusterIP Service: simple clients and Prometheus. kube-proxy balances
# connections, not calls: one HTTP/2 connection sticks to one pod, so
# high-volume clients should use facetune-headless with round_robin.
apiVersion: v1
kind: Service
metadata:
  name: facetune
  labels:
    app.kubernetes.io/name: facetune
    app.kubernetes.io/component: server
  annotations:
    prometheus.io/scrape: "true"
    prometheus.io/port: "9090"
    prometheus.io/path: /metrics
spec:
  type: ClusterIP
  selector:
    app.kubernetes.io/name: facetune
    app.kubernetes.io/component: server
  ports:
    - name: grpc
      port: 8080
      targetPort: grpc
      protocol: TCP
      appProtocol: kubernetes.io/h2c
    - name: metrics
      port: 9090
      targetPort: metrics
      protocol: TCP
      appProtocol: http

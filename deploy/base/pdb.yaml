# Voluntary disruptions (node drains) take one pod at a time.
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: facetune
  labels:
    app.kubernetes.io/name: facetune
    app.kubernetes.io/component: server
spec:
  maxUnavailable: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: facetune
      app.kubernetes.io/component: server

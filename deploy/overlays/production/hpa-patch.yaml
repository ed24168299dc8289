apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: facetune
spec:
  minReplicas: 3
  maxReplicas: 20

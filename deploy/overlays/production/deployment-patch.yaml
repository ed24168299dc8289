# Strategic merge: containers merge by name.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: facetune
spec:
  replicas: 3
  template:
    spec:
      containers:
        - name: facetune
          resources:
            requests:
              cpu: "4"
              memory: 2Gi
            limits:
              cpu: "4"
              memory: 2Gi

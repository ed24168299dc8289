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
          volumeMounts:
            - name: registration-prior
              mountPath: /prior
              readOnly: true
      volumes:
        - name: registration-prior
          persistentVolumeClaim:
            claimName: facetune-registration-prior
            readOnly: true

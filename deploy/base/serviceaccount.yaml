# The server needs no Kubernetes API access: no token is mounted.
apiVersion: v1
kind: ServiceAccount
metadata:
  name: facetune
  labels:
    app.kubernetes.io/name: facetune
    app.kubernetes.io/component: server
automountServiceAccountToken: false

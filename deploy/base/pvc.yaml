# The model repository, <name>/<version>/... (deploy/README.md). Shared by
# every replica and mounted read-only by them, so it needs a storage class
# with ReadWriteMany (NFS, CephFS, EFS, Filestore, ...); a publisher (a Job,
# or an operator with kubectl cp) writes new versions and the servers
# hot-reload them. Without such storage, replace the volume in the
# Deployment with an emptyDir filled by an init container (README).
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: facetune-models
  labels:
    app.kubernetes.io/name: facetune
    app.kubernetes.io/component: models
spec:
  accessModes:
    - ReadWriteMany
  resources:
    requests:
      storage: 5Gi

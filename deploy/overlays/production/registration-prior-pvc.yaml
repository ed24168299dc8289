# The shape prior of Register and of heads of any topology (UserMesh):
# ICT-FaceKit's data (neutral.obj, identity/; MIT), which the project reads
# and never copies. A publisher fills it once (a Job, or kubectl cp into a
# helper pod) before the servers start: a server whose
# FACETUNE_REGISTRATION_PRIOR does not load exits 1 (deploy/README.md).
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: facetune-registration-prior
  labels:
    app.kubernetes.io/name: facetune
    app.kubernetes.io/component: registration-prior
spec:
  accessModes:
    - ReadWriteMany
  resources:
    requests:
      storage: 256Mi

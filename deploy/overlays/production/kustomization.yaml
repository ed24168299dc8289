# Production: its own namespace, 3-20 replicas of 4 cores each, a pinned
# image, and Register's shape prior on its own volume. Render:
# kubectl kustomize deploy/overlays/production.
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
namespace: facetune
resources:
  - ../../base
  - registration-prior-pvc.yaml
# Metadata only: selectors stay as in the base (they are immutable).
labels:
  - pairs:
      app.kubernetes.io/environment: production
images:
  - name: facetune
    newName: registry.example.com/facetune/facetune-server
    newTag: 0.1.0
patches:
  - path: deployment-patch.yaml
  - path: hpa-patch.yaml
  - path: configmap-patch.yaml

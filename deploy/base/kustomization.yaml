# facetune base: one stateless gRPC Deployment behind a ClusterIP Service and
# a headless Service (client-side round_robin), autoscaled on CPU.
# Render: kubectl kustomize deploy/base (or scripts/validate-deploy.sh).
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
resources:
  - serviceaccount.yaml
  - configmap.yaml
  - pvc.yaml
  - deployment.yaml
  - service.yaml
  - service-headless.yaml
  - hpa.yaml
  - pdb.yaml

# 4 cores: twice the base's in-flight limit.
apiVersion: v1
kind: ConfigMap
metadata:
  name: facetune-config
data:
  FACETUNE_MAX_INFLIGHT: "32"
  # 2 GiB: 318 + 256 + 1024 MiB (server/README.md, Memory).
  FACETUNE_MEMORY_BUDGET_MIB: "1024"
  FACETUNE_GRPC_MEMORY_MIB: "256"
  # Register and heads of any topology: ICT-FaceKit's data on its own volume
  # (registration-prior-pvc.yaml).
  FACETUNE_REGISTRATION_PRIOR: /prior

# 4 cores: twice the base's in-flight limit.
apiVersion: v1
kind: ConfigMap
metadata:
  name: facetune-config
data:
  FACETUNE_MAX_INFLIGHT: "32"

# Server flags as environment variables: every flag --some-name is also
# FACETUNE_SOME_NAME (deploy/README.md lists the contract). FACETUNE_WORKERS
# and FACETUNE_THREADS are not here: the Deployment sets them next to the CPU
# limit (workers from limits.cpu, 1 thread each).
apiVersion: v1
kind: ConfigMap
metadata:
  name: facetune-config
  labels:
    app.kubernetes.io/name: facetune
    app.kubernetes.io/component: server
data:
  FACETUNE_PORT: "8080"
  FACETUNE_HEALTH_PORT: "8081"
  FACETUNE_METRICS_PORT: "9090"
  FACETUNE_MODEL_REPOSITORY: /models
  # Calls executing at once; more get RESOURCE_EXHAUSTED (clients retry).
  FACETUNE_MAX_INFLIGHT: "16"
  # Memory that admitted calls may hold, and gRPC's quota for messages still
  # arriving, MiB: with a served model (~318 MiB) they fit the 1 GiB limit
  # (server/README.md, Memory).
  FACETUNE_MEMORY_BUDGET_MIB: "384"
  FACETUNE_GRPC_MEMORY_MIB: "128"
  # After SIGTERM: seconds in-flight calls get to finish. Must stay below
  # terminationGracePeriodSeconds minus the preStop sleep (deployment.yaml).
  FACETUNE_DRAIN_SECONDS: "25"

# facetune-server. Shutdown sequence (deploy/README.md): preStop sleeps 5 s
# while endpoints and DNS stop sending traffic, then SIGTERM: readiness goes
# NOT_SERVING and in-flight calls get FACETUNE_DRAIN_SECONDS (25 s) to
# finish. terminationGracePeriodSeconds (40) covers 5 + 25 + 10 s margin.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: facetune
  labels:
    app.kubernetes.io/name: facetune
    app.kubernetes.io/component: server
spec:
  replicas: 2
  revisionHistoryLimit: 5
  selector:
    matchLabels:
      app.kubernetes.io/name: facetune
      app.kubernetes.io/component: server
  strategy:
    type: RollingUpdate
    rollingUpdate:
      maxSurge: 1
      maxUnavailable: 0
  template:
    metadata:
      labels:
        app.kubernetes.io/name: facetune
        app.kubernetes.io/component: server
      annotations:
        # Pod-level scraping (kubernetes_sd role: pod).
        prometheus.io/scrape: "true"
        prometheus.io/port: "9090"
        prometheus.io/path: /metrics
    spec:
      serviceAccountName: facetune
      automountServiceAccountToken: false
      terminationGracePeriodSeconds: 40
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      topologySpreadConstraints:
        - maxSkew: 1
          topologyKey: kubernetes.io/hostname
          whenUnsatisfiable: ScheduleAnyway
          labelSelector:
            matchLabels:
              app.kubernetes.io/name: facetune
              app.kubernetes.io/component: server
      containers:
        - name: facetune
          image: facetune:0.1.0
          imagePullPolicy: IfNotPresent
          # The image's ENTRYPOINT is facetune-server; every flag comes from
          # the environment.
          envFrom:
            - configMapRef:
                name: facetune-config
          env:
            # One worker per core of the CPU limit (resourceFieldRef rounds a
            # fractional limit up: 1500m -> 2). The server cannot see the
            # cgroup quota itself: its default is the affinity mask, i.e. the
            # node's cores. With the kubelet's static CPU manager policy a
            # Guaranteed pod with an integer CPU limit gets that many
            # exclusive CPUs as its cpuset, and the server's default
            # --pin-workers=auto then pins one worker to each; on the shared
            # pool (more CPUs in the mask than workers) nothing is pinned.
            - name: FACETUNE_WORKERS
              valueFrom:
                resourceFieldRef:
                  containerName: facetune
                  resource: limits.cpu
                  divisor: "1"
            # One libtorch thread per call: batch-1 Transfers gain nothing
            # from intra-op threads, throughput comes from calls side by side
            # (docs/performance.md "Service", 2 cores, 1 -> 8 clients: 2
            # workers x 2 threads 0.32x / 2.07x in two runs, 2 x 1 thread
            # 1.36-2.19x in three). Set here because the server's default,
            # max(1, CPUs / workers), would count the node's cores.
            - name: FACETUNE_THREADS
              value: "1"
            # OpenBLAS (OpenMP build) and any other OpenMP code inside a call:
            # 1 thread as well, for the same reason (a per-call BLAS pool of
            # limits.cpu threads in every worker would oversubscribe again).
            - name: OMP_NUM_THREADS
              value: "1"
          ports:
            - name: grpc
              containerPort: 8080
              protocol: TCP
            - name: health
              containerPort: 8081
              protocol: TCP
            - name: metrics
              containerPort: 9090
              protocol: TCP
          # Native gRPC probes (grpc.health.v1) on the plaintext health port.
          # Startup: the process serves health (overall service "").
          startupProbe:
            grpc:
              port: 8081
              service: ""
            periodSeconds: 2
            failureThreshold: 30
          # Ready once models are loaded; NOT_SERVING while draining.
          readinessProbe:
            grpc:
              port: 8081
              service: facetune.v1.FaceTune
            periodSeconds: 5
            timeoutSeconds: 2
            failureThreshold: 2
          # Alive: the overall service "" (stays SERVING while draining, so
          # a drain is never cut short by a restart).
          livenessProbe:
            grpc:
              port: 8081
              service: ""
            periodSeconds: 10
            timeoutSeconds: 3
            failureThreshold: 3
          lifecycle:
            preStop:
              exec:
                command: ["sleep", "5"]
          resources:
            requests:
              cpu: "2"
              memory: 1Gi
            limits:
              cpu: "2"
              memory: 1Gi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            privileged: false
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: models
              mountPath: /models
              readOnly: true
            - name: tmp
              mountPath: /tmp
      volumes:
        - name: models
          persistentVolumeClaim:
            claimName: facetune-models
            readOnly: true
        # The only writable path (root filesystem is read-only).
        - name: tmp
          emptyDir:
            sizeLimit: 256Mi

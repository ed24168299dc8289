# facetune image: facetune-server (ENTRYPOINT) plus the facetune and
# facetune-train CLIs, built from this tree.
#
#   podman build -t facetune .          # or docker build; scripts/test-image.sh
#   podman run --rm -p 8080:8080 -p 8081:8081 -p 9090:9090 facetune
#     (serves the shipped models/; -v DIR:/models:ro serves another repository)
#     (Register and heads of any topology: -v ICT_FACEKIT_DIR:/prior:ro
#      -e FACETUNE_REGISTRATION_PRIOR=/prior; the image carries no ICT data)
#
# Stage 1 builds on debian:bookworm with scripts/install-deps.sh, the same
# install script CI runs, and the release preset (tests and benchmarks off).
# Stage 2 is debian:bookworm-slim with only the runtime libraries.

# ---------------------------------------------------------------------------
FROM debian:bookworm AS build

WORKDIR /src
# install-deps.sh first, alone, so that the package layer is cached across
# source changes.
COPY scripts/install-deps.sh scripts/install-deps.sh
RUN bash scripts/install-deps.sh && rm -rf /var/lib/apt/lists/*

COPY . .
# Tests and benchmarks off: the three binaries and their libraries only.
RUN cmake --preset release -DFACETUNE_BUILD_TESTS=OFF -DFACETUNE_BUILD_BENCH=OFF \
 && cmake --build --preset release --target facetune-server facetune facetune-train \
 && mkdir -p /out/bin \
 && install -m 0755 -s build/release/server/facetune-server \
      build/release/client/facetune build/release/trainer/facetune-train /out/bin/

# ---------------------------------------------------------------------------
FROM debian:bookworm-slim

# The runtime packages of the -dev packages install-deps.sh builds against
# (abseil, Draco, OpenMesh, glog/gflags, libtorch, OpenBLAS, gRPC, protobuf,
# prometheus-cpp core, tinygltf, meshoptimizer, zlib, liblzma); apt adds
# their own dependencies. Only
# prometheus-cpp's core is linked: the server serves /metrics itself
# (server/README.md), so neither prometheus-cpp-pull nor civetweb is here.
# libopenblas0-openmp makes libtorch's BLAS OpenBLAS, not reference BLAS (30x
# slower).
# scripts/test-image.sh checks that no binary has an unresolved library.
RUN apt-get update \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
      libabsl20220623 \
      libdraco7 \
      libopenmesh1 \
      libgoogle-glog0v6 libgflags2.2 \
      libtorch1.13 \
      libopenblas0-openmp \
      libgrpc++1.51 libgrpc29 \
      libprotobuf32 \
      libprometheus-cpp-core1.0 \
      libtinygltf2d libmeshoptimizer2d \
      zlib1g liblzma5 \
 && rm -rf /var/lib/apt/lists/*

# Non-root; the uid/gid deploy/base/deployment.yaml runs as.
RUN groupadd --system --gid 10001 facetune \
 && useradd --system --uid 10001 --gid 10001 --no-create-home \
      --home-dir /nonexistent --shell /usr/sbin/nologin facetune \
 && mkdir -p /models

COPY --from=build /out/bin/ /usr/local/bin/
# The shipped models (models/*/MODEL_CARD.md); a mount at /models replaces them.
COPY --chown=10001:10001 models/ /models/

# Flag defaults the server reads from the environment (deploy/README.md).
ENV FACETUNE_MODEL_REPOSITORY=/models
USER 10001:10001
# gRPC, plaintext health (grpc.health.v1), Prometheus /metrics.
EXPOSE 8080 8081 9090
ENTRYPOINT ["facetune-server"]

#!/usr/bin/env bash
# Builds the facetune image with podman and checks it from the host, with no
# Docker engine or registry (issue #5):
#   1. installs podman + runc (+ debootstrap, python3-grpcio, python3-grpc-tools)
#      if missing, and uses its own containers.conf (runc, cgroupfs, file
#      events logger, ulimits) through CONTAINERS_CONF: the system's is untouched;
#   2. makes the base images with `debootstrap --variant=minbase bookworm`
#      + `podman import`, tagged docker.io/library/debian:bookworm-slim and
#      docker.io/library/debian:bookworm, unless they exist, so that the
#      Dockerfile stays standard;
#   3. builds the image (Dockerfile at the repo root), records build time and
#      image size;
#   4. static checks: runs as uid 10001, every binary's libraries resolve,
#      libblas.so.3 is OpenBLAS, `facetune --help` runs;
#   5. when the image has facetune-server: starts it (host network, read-only
#      root filesystem, /tmp tmpfs, the model repository mounted read-only),
#      checks health "" SERVING, then with models readiness of
#      facetune.v1.FaceTune, /metrics, ListModels/GetModel and one Transfer
#      from the host (Python grpcio, stubs generated from proto/), then
#      SIGTERM: exit code 0 within the drain.
#
#   bash scripts/test-image.sh
# Environment:
#   FACETUNE_IMAGE            image tag to build (facetune:test)
#   FACETUNE_TEST_MODELS      host model repository <dir>/<name>/<version>/ to
#                             mount at /models; without it the image's own
#                             /models (the shipped models/) are served
#   FACETUNE_TEST_PORT        host ports: PORT (gRPC), PORT+1 (health),
#                             PORT+2 (metrics); default 18080
#   FACETUNE_STORAGE_DRIVER   podman storage driver (default: overlay if it
#                             works here, else vfs)
#   FACETUNE_SKIP_BUILD=1     reuse an existing $FACETUNE_IMAGE
#   FACETUNE_IMAGE_CONTEXT    head (default: git archive HEAD, the committed
#                             tree) or worktree (the working tree as is)
# Writes a summary to out/test-image/report.txt.
set -euo pipefail

root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
image=${FACETUNE_IMAGE:-facetune:test}
models=${FACETUNE_TEST_MODELS:-}
port=${FACETUNE_TEST_PORT:-18080}
health_port=$((port + 1))
metrics_port=$((port + 2))
outdir="$root/out/test-image"
container="facetune-test-$$"
mkdir -p "$outdir"
report="$outdir/report.txt"
: >"$report"

# Debian's python3 (its python3-yaml / python3-grpcio), not a pyenv shim on PATH.
py=/usr/bin/python3
[[ -x "$py" ]] || py=python3

say() { echo "test-image: $*" | tee -a "$report"; }
fail() {
  echo "test-image: FAIL: $*" | tee -a "$report" >&2
  exit 1
}
now() { date +%s; }

# --- 1. tools ---------------------------------------------------------------
sudo=""
[[ $(id -u) -eq 0 ]] || sudo="sudo"
need=()
for cmd_pkg in podman:podman runc:runc debootstrap:debootstrap; do
  command -v "${cmd_pkg%%:*}" >/dev/null || need+=("${cmd_pkg#*:}")
done
"$py" -c 'import grpc' 2>/dev/null || need+=(python3-grpcio)
"$py" -c 'import grpc_tools.protoc' 2>/dev/null || need+=(python3-grpc-tools)
if ((${#need[@]})); then
  say "installing ${need[*]}"
  export DEBIAN_FRONTEND=noninteractive
  [[ -n "${FACETUNE_SKIP_APT_UPDATE:-}" ]] || $sudo apt-get update -qq
  $sudo apt-get install -y -qq --no-install-recommends "${need[@]}" >/dev/null
fi

work=$(mktemp -d)
cleanup() {
  podman rm -f "$container" >/dev/null 2>&1 || true
  rm -rf "$work"
}
trap cleanup EXIT

export CONTAINERS_CONF="$work/containers.conf"
cat >"$CONTAINERS_CONF" <<'EOF'
[containers]
default_ulimits = ["nofile=20000:20000", "nproc=32768:32768"]

[engine]
runtime = "runc"
cgroup_manager = "cgroupfs"
events_logger = "file"
EOF

driver=${FACETUNE_STORAGE_DRIVER:-}
if [[ -z "$driver" ]]; then
  if podman --storage-driver overlay info >/dev/null 2>&1; then
    driver=overlay
  else
    driver=vfs
  fi
fi
pm() { podman --storage-driver "$driver" "$@"; }
say "podman $(podman --version | awk '{print $3}'), runc, storage driver $driver"

# --- 2. base images ---------------------------------------------------------
if ! pm image exists docker.io/library/debian:bookworm-slim ||
  ! pm image exists docker.io/library/debian:bookworm; then
  t0=$(now)
  rootfs="$work/rootfs"
  say "debootstrap --variant=minbase bookworm (no base image in local storage)"
  $sudo debootstrap --variant=minbase bookworm "$rootfs" http://deb.debian.org/debian \
    >"$work/debootstrap.log" 2>&1 || {
    tail -20 "$work/debootstrap.log" >&2
    fail "debootstrap failed"
  }
  # Same apt sources as the official images (updates and security too).
  $sudo rm -f "$rootfs/etc/apt/sources.list"
  $sudo tee "$rootfs/etc/apt/sources.list.d/debian.sources" >/dev/null <<'EOF'
Types: deb
URIs: http://deb.debian.org/debian
Suites: bookworm bookworm-updates
Components: main
Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg

Types: deb
URIs: http://deb.debian.org/debian-security
Suites: bookworm-security
Components: main
Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg
EOF
  $sudo rm -rf "$rootfs"/var/cache/apt/archives/*.deb "$rootfs"/var/lib/apt/lists/*
  $sudo tar -C "$rootfs" -c . |
    pm import --change 'CMD ["bash"]' - docker.io/library/debian:bookworm-slim >/dev/null
  pm tag docker.io/library/debian:bookworm-slim docker.io/library/debian:bookworm
  $sudo rm -rf "$rootfs"
  say "base images imported in $(($(now) - t0)) s"
fi

# --- 3. build ---------------------------------------------------------------
if [[ -z "${FACETUNE_SKIP_BUILD:-}" ]]; then
  # The build context: by default a clean export of the committed tree
  # (git archive HEAD), so that the image is that commit's, whatever is
  # being edited in the working tree; FACETUNE_IMAGE_CONTEXT=worktree builds
  # the working tree as is (.dockerignore applies).
  context=$root
  if [[ "${FACETUNE_IMAGE_CONTEXT:-head}" == head ]] && git -C "$root" rev-parse HEAD >/dev/null 2>&1; then
    context="$work/context"
    mkdir -p "$context"
    git -C "$root" archive --format=tar HEAD | tar -x -C "$context"
    rev=$(git -C "$root" rev-parse --short HEAD)
    dirty=$(git -C "$root" status --porcelain --untracked-files=no -- Dockerfile scripts core client server trainer proto CMakeLists.txt CMakePresets.json | wc -l)
    say "context: commit $rev (git archive HEAD; $dirty tracked files differ in the working tree and are not in the image)"
  else
    say "context: the working tree $root"
  fi
  t0=$(now)
  say "building $image (whole project inside the build stage)"
  # Each log line is prefixed with the wall-clock time, so that the log shows
  # where the build's time goes.
  pm build --pull=never -t "$image" -f "$context/Dockerfile" "$context" 2>&1 |
    awk '{ print strftime("%H:%M:%S"), $0; fflush() }' >"$outdir/build.log" || {
    tail -30 "$outdir/build.log" >&2
    fail "image build failed (log: $outdir/build.log)"
  }
  say "build: $(($(now) - t0)) s"
fi
size=$(pm image inspect --format '{{.Size}}' "$image")
say "image $image: $((size / 1000000)) MB"

# --- 4. static checks -------------------------------------------------------
run_sh() { pm run --rm --network none --entrypoint /bin/sh "$image" -c "$1"; }
uid=$(run_sh 'id -u')
[[ "$uid" == 10001 ]] || fail "image runs as uid $uid, expected 10001"
# shellcheck disable=SC2016  # $b expands inside the container
missing=$(run_sh 'for b in /usr/local/bin/*; do ldd "$b" | grep "not found"; done' || true)
[[ -z "$missing" ]] || fail "unresolved libraries in the image: $missing"
blas=$(run_sh 'readlink -f /usr/lib/x86_64-linux-gnu/libblas.so.3')
[[ "$blas" == *openblas* ]] || fail "libblas.so.3 is $blas, not OpenBLAS"
binaries=$(run_sh 'ls /usr/local/bin' | tr '\n' ' ')
pm run --rm --network none --entrypoint facetune "$image" --help >/dev/null ||
  fail "facetune --help failed in the image"
say "static: uid 10001, libraries resolve, BLAS $blas, binaries: $binaries"

if [[ "$binaries" != *facetune-server* ]]; then
  say "SKIPPED server checks: this tree has no facetune-server yet"
  exit 0
fi

# --- 5. run the server --------------------------------------------------------
mounts=()
have_models=0
if [[ -n "$models" ]]; then
  [[ -d "$models" && -n "$(ls -A "$models")" ]] || fail "FACETUNE_TEST_MODELS=$models is empty"
  mounts=(-v "$models:/models:ro")
  have_models=1
elif compgen -G "$root/models/*/card.json" > /dev/null; then
  models="the image's /models (models/ of the tree)"
  have_models=1
fi
t0=$(now)
pm run -d --name "$container" --network host --read-only --tmpfs /tmp \
  "${mounts[@]}" \
  -e FACETUNE_PORT="$port" -e FACETUNE_HEALTH_PORT="$health_port" \
  -e FACETUNE_METRICS_PORT="$metrics_port" -e FACETUNE_THREADS=2 \
  -e FACETUNE_DRAIN_SECONDS=10 "$image" >/dev/null

# Host-side client: health by hand-encoded protobuf (no health stubs needed),
# FaceTune through stubs generated from proto/.
"$py" -m grpc_tools.protoc -I "$root/proto" --python_out="$work" \
  --grpc_python_out="$work" "$root/proto/facetune/v1/facetune.proto"
cat >"$work/client.py" <<'EOF'
import sys
import time
import urllib.request

import grpc

sys.path.insert(0, sys.argv[1])
from facetune.v1 import facetune_pb2 as pb  # noqa: E402
from facetune.v1 import facetune_pb2_grpc as pbg  # noqa: E402

STATUS = {0: "UNKNOWN", 1: "SERVING", 2: "NOT_SERVING", 3: "SERVICE_UNKNOWN"}


def health(target, service):
    """grpc.health.v1.Health/Check; HealthCheckRequest{service=1}."""
    raw = service.encode()
    req = (b"\x0a" + bytes([len(raw)]) + raw) if raw else b""
    check = grpc.insecure_channel(target).unary_unary(
        "/grpc.health.v1.Health/Check")
    try:
        resp = check(req, timeout=2)
    except grpc.RpcError as e:
        return e.code().name
    return STATUS.get(resp[1] if len(resp) >= 2 and resp[0] == 0x08 else 0)


def wait(target, service, want, seconds):
    deadline = time.time() + seconds
    while time.time() < deadline:
        got = health(target, service)
        if got == want:
            return
        time.sleep(0.5)
    sys.exit(f"health {service!r} on {target}: {got}, wanted {want}")


def transfer(target, metrics_port):
    stub = pbg.FaceTuneStub(grpc.insecure_channel(target))
    models = stub.ListModels(pb.ListModelsRequest(), timeout=10).models
    if not models:
        sys.exit("ListModels: no models loaded")
    info = models[0]
    got = stub.GetModel(pb.GetModelRequest(model=info.model), timeout=10)
    face = got.template_mesh
    t0 = time.time()
    resp = stub.Transfer(pb.TransferRequest(
        model=info.model, contents=[face],
        style=pb.Style(expression=info.expressions[-1])), timeout=30)
    ms = (time.time() - t0) * 1000
    mesh = resp.meshes[0].draco
    if len(resp.meshes) != 1 or mesh[:5] != b"DRACO" or \
            mesh[-16:-12] != b"FTD1":
        sys.exit("Transfer: the response is not one Draco mesh with trailer")
    metrics = urllib.request.urlopen(
        f"http://127.0.0.1:{metrics_port}/metrics", timeout=5).read().decode()
    if "facetune_" not in metrics:
        sys.exit("/metrics has no facetune_ series")
    print(f"model {info.model.name} v{info.model.version}, "
          f"{info.vertex_count} vertices; Transfer to "
          f"{info.expressions[-1]!r}: {len(mesh)} bytes in {ms:.0f} ms; "
          f"/metrics ok")


if __name__ == "__main__":
    cmd, target = sys.argv[2], sys.argv[3]
    if cmd == "wait":
        wait(target, sys.argv[4], sys.argv[5], float(sys.argv[6]))
    elif cmd == "transfer":
        transfer(target, int(sys.argv[4]))
EOF
client() { "$py" "$work/client.py" "$work" "$@"; }

client wait "127.0.0.1:$health_port" "" SERVING 60 || {
  pm logs "$container" 2>&1 | tail -20 >&2
  fail "the server did not report health \"\" SERVING"
}
say "server up (health \"\" SERVING) in $(($(now) - t0)) s"
if ((have_models)); then
  client wait "127.0.0.1:$health_port" facetune.v1.FaceTune SERVING 120 ||
    fail "facetune.v1.FaceTune did not become SERVING with models in $models"
  say "ready in $(($(now) - t0)) s; $(client transfer "127.0.0.1:$port" "$metrics_port")"
else
  client wait "127.0.0.1:$health_port" facetune.v1.FaceTune NOT_SERVING 10 ||
    fail "facetune.v1.FaceTune should be NOT_SERVING without models"
  say "SKIPPED Transfer: no model repository at $models (set FACETUNE_TEST_MODELS); readiness is NOT_SERVING as it should be"
fi

# SIGTERM: drains and exits 0.
t0=$(now)
pm stop -t 30 "$container" >/dev/null
code=$(pm inspect --format '{{.State.ExitCode}}' "$container")
[[ "$code" == 0 ]] || {
  pm logs "$container" 2>&1 | tail -20 >&2
  fail "exit code $code after SIGTERM, expected 0"
}
say "SIGTERM: exit 0 in $(($(now) - t0)) s"
say "ok (report: $report)"

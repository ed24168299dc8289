#!/usr/bin/env bash
# Installs, non-interactively and idempotently, the Debian 12 packages facetune needs
# to build, test and benchmark. Run as root (or with sudo available).
#
#   bash scripts/install-deps.sh            # build + test + bench dependencies
#   FACETUNE_SKIP_APT_UPDATE=1 bash ...     # skip `apt-get update` (offline mirrors)
set -euo pipefail

packages=(
  # Toolchain.
  build-essential cmake ninja-build pkg-config ccache git
  clang libclang-rt-14-dev            # FACETUNE_FUZZ (libFuzzer) and sanitizers
  clang-format
  # Core libraries.
  libabsl-dev
  libdraco-dev
  libopenmesh-dev
  libeigen3-dev
  libtinygltf-dev                     # glTF rigs (core/mesh/gltf_rig.h)
  libmeshoptimizer-dev                # EXT_meshopt_compression (core/mesh/gltf_meshopt.h)
  liblzma-dev                         # compressed bundles (core/util/compression.h)
  libgoogle-glog-dev
  libtorch-dev
  # libtorch's BLAS must resolve to OpenBLAS, not reference BLAS (30x slower).
  libopenblas0-openmp libopenblas-dev
  # Service.
  libgrpc++-dev libgrpc-dev protobuf-compiler-grpc protobuf-compiler libprotobuf-dev
  prometheus-cpp-dev
  # CLI and config.
  libcli11-dev nlohmann-json3-dev
  # Tests and benchmarks.
  libgtest-dev libgmock-dev googletest libbenchmark-dev
  # The Python client test (tests/python) and TLS test certificates.
  python3 python3-grpcio python3-grpc-tools openssl
  # `ss`, which the idle-connection test counts connections with.
  iproute2
  # The rig viewer's test: headless Chromium with SwiftShader.
  chromium
)

SUDO=""
if [[ $(id -u) -ne 0 ]]; then SUDO="sudo"; fi

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [[ ${#missing[@]} -eq 0 ]]; then
  echo "install-deps: all ${#packages[@]} packages already installed"
else
  echo "install-deps: installing ${#missing[@]} packages: ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  if [[ -z "${FACETUNE_SKIP_APT_UPDATE:-}" ]]; then
    $SUDO apt-get update -qq
  fi
  $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

# libopenblas-dev pulls in the pthread OpenBLAS, which outranks the OpenMP
# build in Debian's alternatives. Its own thread pool then spins against
# libtorch's OpenMP threads (sched_yield was 22% of a Transfer profile here);
# the OpenMP build follows at::set_num_threads. Select it explicitly.
multiarch="$(gcc -print-multiarch 2>/dev/null || echo x86_64-linux-gnu)"
for lib in libblas.so.3 liblapack.so.3 libopenblas.so.0; do
  target="/usr/lib/$multiarch/openblas-openmp/$lib"
  if [[ -e "$target" ]] && update-alternatives --list "$lib-$multiarch" >/dev/null 2>&1; then
    current="$(readlink -f "/etc/alternatives/$lib-$multiarch" || true)"
    if [[ "$current" != "$(readlink -f "$target")" ]]; then
      $SUDO update-alternatives --set "$lib-$multiarch" "$target" >/dev/null
      echo "install-deps: $lib -> OpenMP OpenBLAS"
    fi
  fi
done
# The JavaScript tools of the glTF rig tests (tests/js/package.json, pinned
# in its package-lock.json): the Khronos glTF-Validator and three.js.
js_missing=()
command -v node >/dev/null || js_missing+=(nodejs)
command -v npm >/dev/null || js_missing+=(npm)
if [[ ${#js_missing[@]} -gt 0 ]]; then
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get install -y -qq --no-install-recommends "${js_missing[@]}"
fi
js="$(cd "$(dirname "$0")/.." && pwd)/tests/js"
if ! cmp -s "$js/package-lock.json" "$js/node_modules/.facetune-lock-stamp" 2>/dev/null; then
  (cd "$js" && npm ci --no-audit --no-fund --ignore-scripts --loglevel=error)
  cp "$js/package-lock.json" "$js/node_modules/.facetune-lock-stamp"
  echo "install-deps: npm ci in tests/js"
fi
echo "install-deps: done"

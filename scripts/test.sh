#!/usr/bin/env bash
# The whole test suite from nothing: install dependencies, check formatting
# and function sizes (scripts/check-style.sh), configure, build, run ctest.
# This is what CI runs (.ci/run).
#
#   bash scripts/test.sh              # release build in build/release
#   PRESET=asan bash scripts/test.sh  # AddressSanitizer + UBSan build
#   FACETUNE_FUZZ_SECONDS=30 bash scripts/test.sh   # longer fuzz runs (default 3 s)
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
preset="${PRESET:-release}"

bash scripts/install-deps.sh
bash scripts/check-style.sh

data="${FACETUNE_DATA_DIR:-$root/../shared/data/ict-face}"
if [ ! -f "$data/neutral.obj" ]; then
  echo "test.sh: ICT face data not found at $data (set FACETUNE_DATA_DIR)" >&2
  exit 1
fi
export FACETUNE_DATA_DIR="$(cd "$data" && pwd)"

cmake --preset "$preset" -DFACETUNE_DATA_DIR="$FACETUNE_DATA_DIR"
cmake --build --preset "$preset"
ctest --preset "$preset" -j2

# A short libFuzzer run of every fuzz target (clang, ASan + UBSan, preset
# "fuzz"; ~4 min to build cold): 3 s per RPC and for the Draco decoder by
# default; FACETUNE_FUZZ_SECONDS=0 skips it, longer runs are
# docs/fuzzing.md's.
fuzz_seconds="${FACETUNE_FUZZ_SECONDS:-3}"
if [ "$fuzz_seconds" != 0 ]; then
  bash scripts/fuzz-smoke.sh "$fuzz_seconds"
fi

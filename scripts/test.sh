#!/usr/bin/env bash
# The whole test suite from nothing: install dependencies, check formatting
# and function sizes (scripts/check-style.sh), configure, build, run ctest.
# This is what CI runs (.ci/run).
#
#   bash scripts/test.sh              # release build in build/release
#   PRESET=asan bash scripts/test.sh  # AddressSanitizer + UBSan build
#   FACETUNE_FUZZ_SECONDS=30 bash scripts/test.sh   # also a bounded fuzz run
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

if [ -n "${FACETUNE_FUZZ_SECONDS:-}" ]; then
  bash scripts/fuzz-smoke.sh "$FACETUNE_FUZZ_SECONDS"
fi

#!/usr/bin/env bash
# Builds the libFuzzer targets (clang, ASan+UBSan) and runs each for a bounded
# time on a seed corpus made from the ICT template.
#
#   bash scripts/fuzz-smoke.sh [SECONDS]      # default 30
set -euo pipefail
seconds="${1:-30}"
root="$(cd "$(dirname "$0")/.." && pwd)"
build="$root/build/fuzz"
cmake --preset fuzz -S "$root" >/dev/null
cmake --build "$build" -j2 --target draco_decode_fuzzer facetune
corpus="$build/corpus/draco"
mkdir -p "$corpus"
data="${FACETUNE_DATA_DIR:-$root/../shared/data/ict-face}"
if [ -z "$(ls -A "$corpus")" ]; then
  # Seeds: valid encodings of small meshes in every method, both modes.
  for e in jawOpen mouthSmile_L; do
    for m in edgebreaker sequential positions; do
      "$build/client/facetune" convert --quiet --method "$m" --bits 11 \
        "$data/expression/$e.obj" "$corpus/tmp.drc"
      { printf '\0'; cat "$corpus/tmp.drc"; } > "$corpus/$e-$m-wire"
      { printf '\1'; head -c -16 "$corpus/tmp.drc"; } > "$corpus/$e-$m-sealed"
    done
  done
  rm -f "$corpus/tmp.drc"
fi
"$build/tests/fuzz/draco_decode_fuzzer" "$corpus" -max_total_time="$seconds" \
  -artifact_prefix="$build/" -timeout=2 -rss_limit_mb=2048 -max_len=65536 -print_final_stats=1 2>&1 | tail -25
echo "fuzz smoke: ${seconds}s clean"

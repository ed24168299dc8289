#!/usr/bin/env bash
# Builds the libFuzzer targets (clang, ASan+UBSan, preset "fuzz") and runs
# each for a bounded time:
#   draco_decode_fuzzer     on a seed corpus made from the ICT template;
#   service_request_fuzzer  once per RPC (FACETUNE_FUZZ_RPC=<RPC>), from the
#                           checked-in seeds in tests/fuzz/corpus/service/<RPC>.
# New inputs go to build/fuzz/corpus/ (never into the source tree). A finding
# (crash, sanitizer report, timeout, leak, an unexpected status code or
# response) leaves its input under build/fuzz/ and fails the script. Prints
# one summary line per run (docs/fuzzing.md keeps the figures).
#
#   bash scripts/fuzz-smoke.sh [SECONDS]      # default 30, per run
#   FUZZ_RPCS="Transfer Decode" bash scripts/fuzz-smoke.sh 60   # some RPCs
#   FUZZ_DRACO=0 bash scripts/fuzz-smoke.sh 60                  # service only
set -euo pipefail
seconds="${1:-30}"
root="$(cd "$(dirname "$0")/.." && pwd)"
build="$root/build/fuzz"
rpcs="${FUZZ_RPCS:-Encode Decode Transfer Neutralize Interpolate GenerateRig ListModels GetModel}"
draco="${FUZZ_DRACO:-1}"
cmake --preset fuzz -S "$root" >/dev/null
targets=(service_request_fuzzer)
if [ "$draco" = 1 ]; then targets+=(draco_decode_fuzzer facetune); fi
cmake --build "$build" -j2 --target "${targets[@]}"

# One line from a libFuzzer log: executions, rate, coverage at the end.
summary() {
  local name="$1" log="$2" last
  last="$(grep -E '^#[0-9]+' "$log" | tail -1)"
  stat_of() { awk -v k="stat::$1:" '$1 == k {print $2}' "$log"; }
  printf '%-24s %9s execs %6s/s  cov %5s  ft %6s  corpus %-10s peak RSS %s MB\n' \
    "$name" "$(stat_of number_of_executed_units)" "$(stat_of average_exec_per_sec)" \
    "$(grep -o 'cov: [0-9]*' <<<"$last" | awk '{print $2}')" \
    "$(grep -o 'ft: [0-9]*' <<<"$last" | awk '{print $2}')" \
    "$(grep -o 'corp: [0-9]*/[0-9a-zA-Z]*' <<<"$last" | awk '{print $2}')" \
    "$(stat_of peak_rss_mb)"
}

# run NAME COMMAND...: runs one fuzzer, its log in build/fuzz/NAME.log.
run() {
  local name="$1" log="$build/$1.log"
  shift
  if ! "$@" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=4096 \
      -print_final_stats=1 >"$log" 2>&1; then
    tail -60 "$log"
    echo "fuzz smoke: $name FAILED; log $log, input under $build/"
    exit 1
  fi
  summary "$name" "$log" | tee -a "$build/fuzz-smoke-summary.txt"
}

if [ "$draco" = 1 ]; then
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
  run draco_decode "$build/tests/fuzz/draco_decode_fuzzer" "$corpus" \
    -artifact_prefix="$build/draco-" -max_len=65536
fi

for rpc in $rpcs; do
  corpus="$build/corpus/service/$rpc"
  mkdir -p "$corpus"
  run "service_$rpc" env FACETUNE_FUZZ_RPC="$rpc" \
    "$build/tests/fuzz/service_request_fuzzer" "$corpus" \
    "$root/tests/fuzz/corpus/service/$rpc" \
    -artifact_prefix="$build/service-$rpc-" -max_len=32768
  # The fuzzer's own count of the run's status codes.
  grep -E "^$rpc +unparsed" "$build/service_$rpc.log" | sed 's/^/    /' |
    tee -a "$build/fuzz-smoke-summary.txt"
done
echo "fuzz smoke: ${seconds}s per run, clean"

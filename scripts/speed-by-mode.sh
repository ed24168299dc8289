#!/usr/bin/env bash
# Transfer latency per request type on one bundle, for docs/performance.md
# "Per request type": by class name, from a face's mesh, and as a change (a
# face and that person's neutral, Style.change) — in process
# (model_bench's BM_BundleTransferMode, one thread, medians of 5; with BM_BundleGenerateRig, the whole rig of the template) and through
# the service at concurrency 1 (facetune-loadgen starting facetune-server
# with one intra-op thread on loopback; its p50 against its own in-process
# call on the same decoded input).
#
#   bash scripts/speed-by-mode.sh BUNDLE [OUT_DIR]     # OUT_DIR: out/speed
#
# Run it on a quiet machine: nothing else should be running.
set -euo pipefail
cd "$(dirname "$0")/.."
bundle=$(cd "$(dirname "$1")" && pwd)/$(basename "$1")
out=${2:-out/speed}
build=${BUILD_DIR:-build/release}
data=${FACETUNE_DATA_DIR:-../shared/data/ict-face}
mkdir -p "$out/models/bench/1"
ln -sf "$bundle" "$out/models/bench/1/model.ftb"
export OMP_WAIT_POLICY=PASSIVE
FACETUNE_BENCH_BUNDLE="$bundle" "$build/bench/model_bench" \
  --benchmark_filter='BM_BundleTransferMode|BM_BundleGenerateRig' --benchmark_repetitions=5 \
  --benchmark_report_aggregates_only=true | tee "$out/model_bench.txt"
face="$data/expression/jawOpen.obj"
neutral="$data/neutral.obj"
common=(--server-binary "$build/server/facetune-server" --model-repository "$out/models"
  --threads 1 --concurrency 1 --duration 10 --warmup 2 --rounds 3)
"$build/bench/facetune-loadgen" "${common[@]}" --json "$out/class.json" | tee "$out/class.txt"
"$build/bench/facetune-loadgen" "${common[@]}" --style-mesh "$face" --json "$out/mesh.json" | tee "$out/mesh.txt"
"$build/bench/facetune-loadgen" "${common[@]}" --style-mesh "$face" --style-neutral "$neutral" \
  --json "$out/change.json" | tee "$out/change.txt"
python3 - "$out" <<'PY'
import json, statistics, sys
out = sys.argv[1]
print("| request type | in-process p50 (ms) | service p50 (ms) | service − in-process |")
print("| --- | ---: | ---: | ---: |")
for mode in ("class", "mesh", "change"):
    r = json.load(open(f"{out}/{mode}.json"))
    lv = r["levels"][0]
    svc = lv["codes"]["OK"]["p50_ms"]
    inproc = r["in_process"]["model"]["p50_ms"]
    print(f"| {mode} ({r['workload']['style']}) | {inproc:.2f} | {svc:.2f} | {svc - inproc:+.2f} |")
PY

#!/usr/bin/env bash
# Reproduces the figures of docs/results.md "Under the protocol": the four
# benchmark sets, the bundles (default preset on the main set; quick preset on
# the noisy and second-law sets and with three expressions held out), the
# choices made on validation subjects and the test-split reports.
#
#   bash scripts/protocol-results.sh [WORK]      # WORK: data and runs (/work)
#
# Every step is skipped when its output exists and training resumes from its
# checkpoint, so an interrupted run is continued by running it again. The
# default run takes ~55-70 min of both cores here, each quick run ~11 min.
# Reports are written to docs/results/protocol/ (test split) and
# WORK/eval-val/ (validation sweeps, not checked in).
set -euo pipefail
cd "$(dirname "$0")/.."
work=${1:-/work}
bin=${FACETUNE_TRAIN:-build/release/trainer/facetune-train}
export OMP_WAIT_POLICY=PASSIVE
out=docs/results/protocol
mkdir -p "$out" "$work/eval-val"

synth() {  # DIR ARGS...
  local dir=$1
  shift
  [ -f "$dir/benchmark.json" ] || "$bin" synth --out "$dir" "$@"
}
train() {  # RUN DATA ARGS...
  local run=$1 data=$2
  shift 2
  [ -f "$run/model.ftb" ] ||
    "$bin" train --data "$data" --out "$run" --threads 2 --resume "$@"
}
evaluate() {  # REPORT MODEL DATA ARGS...
  local report=$1 model=$2 data=$3
  shift 3
  [ -f "$report/report.json" ] ||
    "$bin" eval --model "$model" --data "$data" --report "$report" --threads 2 "$@"
}

main=$work/data-ict-coupled
noisy=$work/data-ict-noisy
lawb=$work/data-ict-coupled-b
wide=$work/data-ict-sigma15
synth "$main"
synth "$noisy" --noise-mm 0.1
synth "$lawb" --law ict-coupled-b
synth "$wide" --sigma 1.5 --seed 2

train "$work/run-default-v" "$main" --preset default
train "$work/run-quick-noisy" "$noisy" --preset quick
train "$work/run-quick-lawb" "$lawb" --preset quick
train "$work/run-quick-unseen" "$main" --preset quick --steps 1500 \
  --holdout-expressions grin,lip_funneler,brow_lower

# Choices on validation subjects: the support threshold, on the clean main
# set and on the noisy set (each report has every mode; 0 = support off).
for t in 0.1 0.2 0.5 1.0 2.0; do
  evaluate "$work/eval-val/main-support-$t" "$work/run-default-v/model.ftb" \
    "$main" --split val --support-mm "$t" --no-deformation-transfer
  evaluate "$work/eval-val/noisy-support-$t" "$work/run-quick-noisy/model.ftb" \
    "$noisy" --split val --support-mm "$t" --no-deformation-transfer
done

# The test split, scored once per bundle and set.
evaluate "$out/main-default" "$work/run-default-v/model.ftb" "$main"
evaluate "$out/sigma15-default" "$work/run-default-v/model.ftb" "$wide"
for r in noisy-default:run-default-v:"$noisy" coupled-b-default:run-default-v:"$lawb" \
  noisy-quick:run-quick-noisy:"$noisy" coupled-b-quick:run-quick-lawb:"$lawb" \
  unseen-quick:run-quick-unseen:"$main"; do
  IFS=: read -r report run data <<< "$r"
  evaluate "$out/$report" "$work/$run/model.ftb" "$data" --no-deformation-transfer
done
# Error maps are checked in for the main report only.
rm -f "$out"/{noisy,sigma15,coupled-b,unseen}-*/error_maps.png
echo "protocol-results: reports in $out"

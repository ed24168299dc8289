#!/usr/bin/env bash
# A trained bundle beats offset copy on held-out subjects: a short run of the
# quick preset's objective (500 steps, the class expression basis) on a
# 150-subject ict-coupled set, scored by `eval` on the bundle's test split,
# must transfer from the source's mesh alone with E_transfer below offset
# copy's (ratio < 1.0; 0.975 here, 2 min of training on 2 cores). It guards
# the training objective and the evaluation end to end: a loss that stops
# pairing, a model that ignores the style or a split that leaks shows here.
#
#   quality_check_test.sh FACETUNE_TRAIN     (FACETUNE_DATA_DIR: ICT data)
set -euo pipefail
bin="$1"
data="${FACETUNE_DATA_DIR:?}"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

"$bin" synth --ict "$data" --out "$tmp/set" --subjects 150 --triplets 5 >/dev/null
"$bin" train --data "$tmp/set" --out "$tmp/model" --preset quick --steps 500 \
  --expression-basis classes --eval-triplets 5 --threads 2 > "$tmp/train.log" \
  || { tail -20 "$tmp/train.log"; fail "train"; }
out=$("$bin" eval --model "$tmp/model/model.ftb" --data "$tmp/set" \
      --report "$tmp/eval" --triplets 10 --threads 2 --no-deformation-transfer)
echo "$out"
echo "$out" | grep -q "^scored the test split" || fail "eval did not score the test split"
line=$(echo "$out" | grep '^E_transfer ') || fail "eval printed no E_transfer line"
ratio=$(echo "$line" | sed -n 's/.*ratio \([0-9.]*\)).*/\1/p')
[ -n "$ratio" ] || fail "no ratio in: $line"
awk -v r="$ratio" 'BEGIN { exit !(r < 1.0) }' \
  || fail "E_transfer from the mesh alone is $ratio x offset copy's (want < 1.0)"
echo "quality check: E_transfer from the mesh alone $ratio x offset copy's"

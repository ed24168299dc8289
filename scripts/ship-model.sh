#!/usr/bin/env bash
# Ships a trained bundle under models/ (the server's repository layout): the
# compact form (facetune-train compact: float16 weights, the other large
# tensors rounded to 15 mantissa bits, compressed; output change <= 0.01 mm
# on the test subjects; the bundle named NAME), scored on its test split, with a model
# card (models/NAME/card.json, read by the shipped-models test, and
# models/NAME/MODEL_CARD.md); a model of the ICT shape set (synth
# --expressions ict) gets its rigs scored by eval-rig as well.
#
#   bash scripts/ship-model.sh BUNDLE NAME VERSION DATA_DIR "SYNTH ARGS" "TRAIN COMMAND"
#
# DATA_DIR is the dataset the bundle was trained on, made by
# `facetune-train synth --out DATA_DIR SYNTH ARGS`; the test recreates it.
set -euo pipefail
cd "$(dirname "$0")/.."
bundle=$1 name=$2 version=$3 data=$4 synth_args=$5 train_command=$6
bin=${FACETUNE_TRAIN:-build/release/trainer/facetune-train}
dir="models/$name/$version"
mkdir -p "$dir"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
OMP_WAIT_POLICY=PASSIVE "$bin" compact --model "$bundle" --out "$dir/model.ftb" \
  --data "$data" --max-change-mm 0.01 --float32-mantissa-bits 15 --compress \
  --name "$name" \
  | tee "$tmp/compact.txt"
OMP_WAIT_POLICY=PASSIVE "$bin" eval --model "$dir/model.ftb" --data "$data" \
  --report "$tmp/report" --no-deformation-transfer --threads 2 | tee "$tmp/eval.txt"
rig_report=()
if python3 -c 'import json,sys; sys.exit(json.load(open(sys.argv[1])).get("expression_set") != "ict")' \
    "$data/metadata.json"; then
  # A model of ICT's 53 shapes: its rigs scored too.
  OMP_WAIT_POLICY=PASSIVE "$bin" eval-rig --model "$dir/model.ftb" --data "$data" \
    --report "$tmp/rig" --threads 2 | tee "$tmp/eval-rig.txt"
  rig_report=("$tmp/rig/report.json")
fi
python3 scripts/write-model-card.py "models/$name" "$version" "$tmp/report/report.json" \
  "$tmp/compact.txt" "$synth_args" "$train_command" "${rig_report[@]}"
echo "ship-model: $dir/model.ftb and models/$name/card.json, MODEL_CARD.md"

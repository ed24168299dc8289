#!/usr/bin/env bash
# facetune-train, end to end: generate a small ict-coupled set, score the
# baselines on it, check the outputs and the error paths.
set -euo pipefail
bin="$1"
data="${FACETUNE_DATA_DIR:?}"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

"$bin" --help | grep -q synth || fail "--help lacks synth"
"$bin" synth --help | grep -q -- "--pivot-shift" || fail "synth --help"
"$bin" eval-baselines --help | grep -q -- "--report" || fail "eval-baselines --help"

out=$("$bin" synth --ict "$data" --out "$tmp/set" --subjects 12 --triplets 5 \
      --test-fraction 0.25 --contact-sheet "$tmp/sheet.png")
echo "$out"
echo "$out" | grep -q "generated 12 subjects x 20 expressions" || fail "synth summary"
[ "$(find "$tmp/set" -name '*.obj' | wc -l)" -eq 240 ] || fail "expected 240 OBJ files"
[ -s "$tmp/set/metadata.json" ] && [ -s "$tmp/set/benchmark.json" ] || fail "metadata"
head -c 8 "$tmp/sheet.png" | od -An -c | grep -q "P   N   G" || fail "contact sheet is not a PNG"
synth_offset=$(echo "$out" | sed -n 's/.*offset copy E_transfer \([0-9.]*\) mm.*/\1/p')

out=$("$bin" eval-baselines --data "$tmp/set" --report "$tmp/report" --triplets 5 \
      --test-fraction 0.25 --error-maps 2)
echo "$out"
for f in report.md report.json error_maps.png; do
  [ -s "$tmp/report/$f" ] || fail "missing $f"
done
grep -q "| expression | offset copy | deformation transfer |" "$tmp/report/report.md" \
  || fail "report table"
# Same split and triplets, files written exactly: the same offset-copy error.
eval_offset=$(echo "$out" | sed -n 's/^offset copy: E_transfer \([0-9.]*\) mm.*/\1/p')
[ "$synth_offset" = "$eval_offset" ] || fail "offset copy $synth_offset (synth) != $eval_offset (eval)"

# Train the smoke preset, then score its bundle with `eval`: the bundle must
# reproduce the trainer's own held-out E_transfer exactly.
out=$("$bin" train --data "$tmp/set" --out "$tmp/model" --preset smoke \
      --test-fraction 0.25 --eval-triplets 3 --threads 1)
echo "$out"
for f in model.ftb report.md report.json train.csv checkpoint.pt; do
  [ -s "$tmp/model/$f" ] || fail "train: missing $f"
done
grep -q "| expression | FaceTuneGAN | offset copy |" "$tmp/model/report.md" || fail "train report"
first_rec=$(sed -n 2p "$tmp/model/train.csv" | cut -d, -f5)
last_rec=$(tail -n 1 "$tmp/model/train.csv" | cut -d, -f5)
awk -v a="$first_rec" -v b="$last_rec" 'BEGIN { exit !(b < a) }' \
  || fail "reconstruction did not fall: $first_rec -> $last_rec"
train_net=$(echo "$out" | sed -n 's/.*FaceTuneGAN \([0-9.]*\) mm.*/\1/p')
out=$("$bin" eval --model "$tmp/model/model.ftb" --data "$tmp/set" --report "$tmp/eval" \
      --test-fraction 0.25 --triplets 3 --threads 1)
echo "$out"
eval_net=$(echo "$out" | sed -n 's/^E_transfer \([0-9.]*\) mm.*/\1/p')
[ -n "$train_net" ] && [ "$train_net" = "$eval_net" ] \
  || fail "bundle E_transfer $eval_net != trainer's $train_net"
[ -s "$tmp/eval/report.md" ] && [ -s "$tmp/eval/error_maps.png" ] || fail "eval outputs"
# The default preset's extensions (linear path, identity frames, residual
# translation, paired loss) at smoke size: their bundle loads and, served by
# FaceModel, reproduces the trainer's E_transfer too.
out=$("$bin" train --data "$tmp/set" --out "$tmp/ours" --preset smoke --steps 20 \
      --linear-path 1 --identity-frames 1 --residual 1 \
      --pair-weight 1 --content-dim 8 --style-dim 4 --lr-final 0.1 \
      --test-fraction 0.25 --eval-triplets 3 --threads 1)
echo "$out"
# The bundle's training config (stored as JSON text in model.ftb) has the
# extensions on, and the paired loss was computed: the last logged pair_mm
# (train.csv's last column) is a positive number.
for key in '"linear_path": true' '"identity_frames": true' '"residual": true'; do
  grep -aq "$key" "$tmp/ours/model.ftb" || fail "ours: bundle config lacks $key"
done
last_pair=$(tail -n 1 "$tmp/ours/train.csv" | awk -F, '{print $NF}')
awk -v p="$last_pair" 'BEGIN { exit !(p + 0 > 0) }' \
  || fail "ours: paired loss not computed (last pair_mm '$last_pair')"
ours_net=$(echo "$out" | sed -n 's/.*FaceTuneGAN \([0-9.]*\) mm.*/\1/p')
out=$("$bin" eval --model "$tmp/ours/model.ftb" --data "$tmp/set" --report "$tmp/eval-ours" \
      --test-fraction 0.25 --triplets 3 --threads 1)
echo "$out"
eval_ours=$(echo "$out" | sed -n 's/^E_transfer \([0-9.]*\) mm.*/\1/p')
[ -n "$ours_net" ] && [ "$ours_net" = "$eval_ours" ] \
  || fail "linear-path bundle E_transfer $eval_ours != trainer's $ours_net"
# --resume continues from the checkpoint.
out=$("$bin" train --data "$tmp/set" --out "$tmp/model" --preset smoke --steps 45 \
      --resume --test-fraction 0.25 --eval-triplets 1 --threads 1)
echo "$out" | grep -q "resumed at step 40" || fail "resume"
# A corrupt bundle is refused with a message.
head -c 1000 "$tmp/model/model.ftb" > "$tmp/bad.ftb"
if msg=$("$bin" eval --model "$tmp/bad.ftb" --data "$tmp/set" --report "$tmp/r3" 2>&1); then
  fail "truncated bundle accepted"
fi
echo "$msg" | grep -qi "truncated" || fail "truncated bundle message: $msg"

# Errors: clear message, non-zero exit.
if msg=$("$bin" eval-baselines --data "$tmp/nothing" --report "$tmp/r2" 2>&1); then
  fail "missing dataset accepted"
fi
echo "$msg" | grep -q "no such dataset directory" || fail "message: $msg"
if msg=$("$bin" synth --ict "$tmp/nothing" --out "$tmp/x" 2>&1); then
  fail "missing ICT dir accepted"
fi
echo "trainer e2e: all checks passed"

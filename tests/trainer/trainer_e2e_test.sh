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
# reproduce the trainer's own validation E_transfer exactly. 12 subjects:
# 3 test (--test-fraction 0.25), 2 validation (0.1, at least 2), 7 train.
out=$("$bin" train --data "$tmp/set" --out "$tmp/model" --preset smoke \
      --test-fraction 0.25 --eval-triplets 3 --threads 1)
echo "$out"
echo "$out" | grep -q "data: 12 subjects (7 train, 2 validation, 3 test)" \
  || fail "train: split line"
echo "$out" | grep -q "^validation E_transfer: FaceTuneGAN" || fail "train: not on validation"
grep -q "^- scored split: validation, 2 subjects" "$tmp/model/report.md" \
  || fail "train report does not say it scored the validation split"
for f in model.ftb report.md report.json train.csv checkpoint.pt; do
  [ -s "$tmp/model/$f" ] || fail "train: missing $f"
done
grep -q "| expression | FaceTuneGAN | offset copy |" "$tmp/model/report.md" || fail "train report"
first_rec=$(sed -n 2p "$tmp/model/train.csv" | cut -d, -f5)
last_rec=$(tail -n 1 "$tmp/model/train.csv" | cut -d, -f5)
awk -v a="$first_rec" -v b="$last_rec" 'BEGIN { exit !(b < a) }' \
  || fail "reconstruction did not fall: $first_rec -> $last_rec"
train_net=$(echo "$out" | sed -n 's/.*FaceTuneGAN \([0-9.]*\) mm.*/\1/p')
out=$("$bin" eval --model "$tmp/model/model.ftb" --data "$tmp/set" --report "$tmp/eval-val" \
      --split val --triplets 3 --threads 1 --no-deformation-transfer)
echo "$out"
eval_net=$(echo "$out" | sed -n 's/^E_transfer \([0-9.]*\) mm.*/\1/p')
[ -n "$train_net" ] && [ "$train_net" = "$eval_net" ] \
  || fail "bundle E_transfer $eval_net != trainer's $train_net"
echo "$out" | grep -q "^scored the validation split: 2 subjects" || fail "eval --split val"
# The protocol (docs/evaluation.md): on its training data, eval scores the
# test subjects the bundle stores, and says which split, how many subjects
# and the dataset's fingerprint (stdout, report.md, report.json).
out=$("$bin" eval --model "$tmp/model/model.ftb" --data "$tmp/set" --report "$tmp/eval" \
      --triplets 3 --threads 1)
echo "$out"
echo "$out" | grep -q "^split: scoring the test split the bundle stores: 3 of 12 subjects" \
  || fail "eval does not say it scores the stored test split"
fp=$(echo "$out" | sed -n 's/^scored the test split: 3 subjects, .* dataset fingerprint \([0-9a-f]\{16\}\) (the bundle.s training data.*/\1/p')
[ -n "$fp" ] || fail "eval: no 'scored the test split: 3 subjects ... fingerprint' line"
grep -q "^- scored split: test, 3 subjects" "$tmp/eval/report.md" || fail "report.md split"
grep -q "^- dataset fingerprint: \`$fp\`" "$tmp/eval/report.md" || fail "report.md fingerprint"
grep -q "\"split\": \"test\"" "$tmp/eval/report.json" || fail "report.json split"
# Every method says what it is given, and the report names bundle and preset.
for row in "| offset copy / class-mean offset | the source's expression mesh and the source's neutral mesh |" \
           "by class name | the class name (no source face) |" \
           "training offset) | the class name and the training subjects' offsets of that class |"; do
  grep -qF "$row" "$tmp/eval/report.md" || fail "report.md lacks the inputs row: $row"
done
grep -q "^- model: .*preset smoke)" "$tmp/eval/report.md" || fail "report.md: no bundle and preset"
grep -q '"inputs": "the source' "$tmp/eval/report.json" || fail "report.json: no inputs"
grep -q "\"dataset_fingerprint\": \"$fp\"" "$tmp/eval/report.json" || fail "report.json fingerprint"
grep -q "\"test_subjects\": 3" "$tmp/eval/report.json" || fail "report.json subjects"
grep -aq "$fp" "$tmp/model/model.ftb" || fail "the bundle does not store the fingerprint"
[ -s "$tmp/eval/report.md" ] && [ -s "$tmp/eval/error_maps.png" ] || fail "eval outputs"
# Another split of the same dataset would score subjects the bundle trained
# on: refused, naming them.
if msg=$("$bin" eval --model "$tmp/model/model.ftb" --data "$tmp/set" --report "$tmp/eval-bad" \
         --split-seed 8 --triplets 1 --threads 1 --no-deformation-transfer 2>&1); then
  fail "eval scored another split of the training data"
fi
echo "$msg"
echo "$msg" | grep -q "refusing to score the test split of .*--split-seed 8 on the dataset the bundle was trained on" \
  || fail "refusal message: $msg"
echo "$msg" | grep -q "subject(s) the bundle trained on: subject_" || fail "refusal names no subject: $msg"
[ ! -e "$tmp/eval-bad/report.md" ] || fail "a refused eval wrote a report"
# Another dataset (one subject less: another fingerprint): its own split,
# and it says so.
cp -r "$tmp/set" "$tmp/set11"
rm -rf "$tmp/set11/$(ls "$tmp/set11" | grep -m1 '^subject_')"
out=$("$bin" eval --model "$tmp/model/model.ftb" --data "$tmp/set11" --report "$tmp/eval-11" \
      --split-seed 8 --triplets 1 --threads 1 --no-deformation-transfer 2>&1)
echo "$out" | grep -q "scoring this dataset's own test split: 3 of 11 subjects" \
  || fail "other dataset: $out"
echo "$out" | grep -q "differs from the bundle's training data ($fp)" || fail "other dataset: $out"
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
      --split val --test-fraction 0.25 --triplets 3 --threads 1 --no-deformation-transfer)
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

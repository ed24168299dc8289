#!/usr/bin/env bash
# The ICT shape set end to end: synth --expressions ict writes 54 classes
# that the loader reads from the file names, a smoke bundle trains on them
# (the style code sized for the classes), and eval-rig scores its rigs per
# shape on the shape's support and on random weight combinations, next to
# ICT's shapes offset-copied and deformation-transferred. A FaceScape-set
# dataset is refused with the reason. tune-rig fits a bundle to the rig's
# loss. eval-stream scores a synthetic performance of validation subjects as
# mesh frames (clean, noisy, smoothed) and ARKit weight frames, and writes
# the sequences and a Live Link CSV.
# eval-register rebuilds a validation face as heads of other topologies and
# scores its registration and the rig carried to them.
#
#   eval_rig_test.sh FACETUNE_TRAIN
set -euo pipefail
train="$1"
source "$(dirname "$0")/../testing/e2e.sh"
"$train" synth --out "$tmp/shapes" --expressions ict --subjects 12 --threads 2 \
  > "$tmp/synth.txt" || fail "synth --expressions ict"
grep -q "12 subjects x 54 expressions" "$tmp/synth.txt" || fail "$(cat "$tmp/synth.txt")"
[ -f "$tmp/shapes/subject_003/models_reg/28_jawOpen.obj" ] || fail "no 28_jawOpen.obj"
"$train" train --data "$tmp/shapes" --out "$tmp/run" --preset smoke --steps 20 \
  --style-dim 8 --val-fraction 0.25 --threads 2 > "$tmp/train.txt" \
  || fail "train: $(tail "$tmp/train.txt")"
"$train" eval-rig --model "$tmp/run/model.ftb" --data "$tmp/shapes" \
  --report "$tmp/report" --combinations 20 --threads 2 > "$tmp/eval.txt" \
  || fail "eval-rig: $(cat "$tmp/eval.txt")"
python3 - "$tmp/report/report.json" <<'PY' || fail "report.json"
import json, sys
j = json.load(open(sys.argv[1]))
methods = ["rig", "rig_deltas_on_neutral", "rig_without_class_support",
           "ict_offset_copy", "ict_deformation_transfer", "floor_population_style"]
assert sorted(j["overall"]) == sorted(methods), j["overall"]
assert len(j["per_shape"]) == 53, len(j["per_shape"])
blink = j["per_shape"]["eyeBlink_L"]
assert blink["arkit"] == "eyeBlinkLeft", blink
assert blink["support_vertices"] > 10, blink
assert j["per_shape"]["browInnerUp_R"]["arkit"] == "browInnerUp"
assert j["combinations"]["count"] == 20, j["combinations"]
for m in methods:
    assert 0 < j["overall"][m] < 20, (m, j["overall"][m])
    assert 0 < j["combinations"]["on_support"][m] < 20
# On the support a shape's error is not diluted by the still face: offset
# copy's error there exceeds its whole-face combination error.
assert j["combinations"]["on_support"]["ict_offset_copy"] > \
       j["combinations"]["whole_face"]["ict_offset_copy"]
assert j["subjects"] == 1 and j["split"] == "test", (j["subjects"], j["split"])
# The floor (the generator's shapes at the population's style) is far below
# a smoke bundle's rig, and below offset copy.
assert j["overall"]["floor_population_style"] < j["overall"]["ict_offset_copy"]
assert j["overall"]["floor_population_style"] < j["overall"]["rig"]
# train stores the class support: the rig keeps it, unlike the network's own
# shapes.
assert j["overall"]["rig"] != j["overall"]["rig_without_class_support"]
PY
grep -q "| eyeBlink_L | eyeBlinkLeft |" "$tmp/report/report.md" || fail "report.md table"
# class-support adds it to a bundle (here: recomputes the one train stored).
"$train" class-support --model "$tmp/run/model.ftb" --data "$tmp/shapes" \
  --out "$tmp/again.ftb" > "$tmp/support.txt" || fail "class-support: $(cat "$tmp/support.txt")"
grep -q "class support of 54 classes from 8 training subjects" "$tmp/support.txt" \
  || fail "class-support: $(cat "$tmp/support.txt")"
cmp -s "$tmp/run/model.ftb" "$tmp/again.ftb" || fail "class-support changed the bundle train wrote"
# tune-rig fits the class codes and the decoder to the rig's own loss on the
# training subjects: the loss over all of them falls, and the tuned bundle
# scores with eval-rig. A bad learning rate is refused.
"$train" tune-rig --model "$tmp/run/model.ftb" --data "$tmp/shapes" \
  --out "$tmp/tuned.ftb" --steps 15 --subjects-per-step 2 --codes-lr 0.01 \
  --decoder-lr 0.001 > "$tmp/tune.txt" || fail "tune-rig: $(cat "$tmp/tune.txt")"
python3 - "$tmp/tune.txt" <<'PY' || fail "tune-rig: $(cat "$tmp/tune.txt")"
import re, sys
m = re.search(r"rig loss on 8 training subjects: ([0-9.]+) -> ([0-9.]+) mm "
              r"\(codes and decoder\)", open(sys.argv[1]).read())
assert m, "no summary line"
before, after = float(m.group(1)), float(m.group(2))
assert 0 < after < before, (before, after)
PY
"$train" eval-rig --model "$tmp/tuned.ftb" --data "$tmp/shapes" \
  --report "$tmp/tuned-report" --combinations 0 --threads 2 > /dev/null \
  || fail "eval-rig on the tuned bundle"
# The terms that keep Transfer from a mesh and Neutralize, with the still
# vertices scored: each reports its loss over the training subjects.
"$train" tune-rig --model "$tmp/run/model.ftb" --data "$tmp/shapes" \
  --out "$tmp/tuned-all.ftb" --steps 5 --subjects-per-step 2 --decoder-lr 0.001 \
  --transfer-weight 1 --neutralize-weight 1 --still-weight 0.5 \
  > "$tmp/tune-all.txt" || fail "tune-rig, all terms: $(cat "$tmp/tune-all.txt")"
grep -Eq "^transfer term .*: [0-9.]+ -> [0-9.]+ mm" "$tmp/tune-all.txt" \
  && grep -Eq "^neutralize term: [0-9.]+ -> [0-9.]+ mm" "$tmp/tune-all.txt" \
  && [ -s "$tmp/tuned-all.ftb" ] || fail "tune-rig, all terms: $(cat "$tmp/tune-all.txt")"
set +e
"$train" tune-rig --model "$tmp/run/model.ftb" --data "$tmp/shapes" \
  --out "$tmp/none.ftb" --codes-lr 0 > "$tmp/tune-bad.txt" 2>&1
rc=$?
set -e
[ "$rc" -ne 0 ] && [ ! -e "$tmp/none.ftb" ] || fail "tune-rig tuned nothing and succeeded"
grep -q "positive codes or decoder learning rate" "$tmp/tune-bad.txt" \
  || fail "tune-rig reason: $(cat "$tmp/tune-bad.txt")"
# A FaceScape-set dataset is not an ICT shape set.
"$train" synth --out "$tmp/facescape" --subjects 3 --threads 2 > /dev/null
set +e
"$train" eval-rig --model "$tmp/run/model.ftb" --data "$tmp/facescape" \
  --report "$tmp/bad" > "$tmp/bad.txt" 2>&1
rc=$?
set -e
[ "$rc" -ne 0 ] || fail "eval-rig accepted the FaceScape set"
grep -q "expression classes differ from the model's" "$tmp/bad.txt" || fail "reason: $(cat "$tmp/bad.txt")"
echo "eval-rig e2e ok"

# Streams: a 1 s performance of the validation subjects.
"$train" eval-stream --model "$tmp/run/model.ftb" --data "$tmp/shapes" \
  --report "$tmp/stream" --split val --avatars 1 --seconds 1 --fps 30 \
  --smoothing 3,1 --write-sequences "$tmp/seq" --sequence-format drc \
  --threads 2 > "$tmp/stream.txt" || fail "eval-stream: $(cat "$tmp/stream.txt")"
python3 - "$tmp/stream/report.json" <<'PY' || fail "eval-stream report.json"
import json, sys
j = json.load(open(sys.argv[1]))
s = j["sequences"]
assert sorted(s) == ["mesh_clean", "mesh_noisy", "weights_clean"], sorted(s)
for seq in ("mesh_clean", "mesh_noisy"):
    assert sorted(s[seq]) == ["model", "model_smoothed_mc3_b1", "offset_copy"], s[seq]
    for m in s[seq].values():
        assert m["frames"] == 30 and 0 < m["error_mm"] < 20 and m["jitter_mm"] >= 0, m
# Scan noise makes offset copy jitter; a clean performance barely does.
assert s["mesh_noisy"]["offset_copy"]["jitter_mm"] > 10 * s["mesh_clean"]["offset_copy"]["jitter_mm"]
assert sorted(s["weights_clean"]) == ["ict_offset_copy_weights", "model_rig_weights"]
assert j["part"] == "validation" and len(j["avatars"]) == 1, j
PY
[ "$(ls "$tmp/seq/performer/noisy" | wc -l)" -eq 30 ] || fail "not 30 noisy frames"
[ -f "$tmp/seq/performer/neutral.drc" ] || fail "no performer neutral"
[ "$(wc -l < "$tmp/seq/take.csv")" -eq 31 ] || fail "take.csv: not a header and 30 rows"
head -1 "$tmp/seq/take.csv" | grep -q "^Timecode,BlendShapeCount,EyeBlinkLeft," || fail "take.csv header"

# Heads of any topology: one validation face as the template triangulation
# and remeshed to ~3k vertices (cropped, back of head, eyeballs, metres).
"$train" eval-register --model "$tmp/run/model.ftb" --data "$tmp/shapes" \
  --report "$tmp/register" --split val --subjects 1 --variants 0,2 \
  --threads 2 > "$tmp/register.txt" || fail "eval-register: $(cat "$tmp/register.txt")"
python3 - "$tmp/register/report.json" <<'PY' || fail "eval-register report.json"
import json, sys
j = json.load(open(sys.argv[1]))
heads = j["heads"]
assert [h["head"] for h in heads] == ["template triangulation", "remeshed ~3k"], heads
for h in heads:
    assert h["refused"] == 0, h
    assert 0 < h["registration_mean_mm"] <= h["registration_p95_mm"], h
    assert all(t > 0 for t in h["seconds"].values()), h
    rig = h["rig"]
    assert 0 < rig["rig_on_head"] < 20 and 0 < rig["rig_on_template"] < 20, rig
    assert 0 < rig["ict_offset_copy_on_head"] < 20, rig
    assert 0 < rig["transfer_on_head"] < 20 and 0 < rig["transfer_on_template"] < 20, rig
assert 3000 < heads[1]["vertices"] < 5000, heads[1]  # 3k face + parts
# The template triangulation with 1.5 mm of detail beyond the identity span
# registers within 2 mm. (This smoke set's ~3k head is found in a wrong
# pose, 6 mm off: docs/registration.md "Not done".)
assert heads[0]["registration_mean_mm"] < 2.0, heads[0]
PY
echo OK

#!/usr/bin/env bash
# Every bundle shipped under models/ (each models/NAME/card.json): its file
# matches the card's SHA-256 and size, facetune-server serves it, and
# `facetune-train eval` on its recreated dataset (synth with the card's
# arguments) scores the card's test figures within 1e-4 mm; a card with rig
# figures (a model of ICT's 53 shapes) has `eval-rig` recompute them too, and
# its ARKit .glb from the server passes the glTF-Validator.
#
#   shipped_models_test.sh FACETUNE_TRAIN FACETUNE_SERVER FACETUNE
set -euo pipefail
train="$1"
server_bin="$2"
cli="$3"
root="$(cd "$(dirname "$0")/../.." && pwd)"
source "$(dirname "$0")/../testing/e2e.sh"
cards=("$root"/models/*/card.json)
[ -f "${cards[0]}" ] || fail "no models/*/card.json"
export OMP_WAIT_POLICY=PASSIVE
start_server "$server_bin" "$root/models"
for card in "${cards[@]}"; do
  dir=$(dirname "$card")
  read -r name version bundle sha bytes < <(python3 -c '
import json, sys
c = json.load(open(sys.argv[1]))
print(c["name"], c["version"], c["bundle"], c["sha256"], c["bytes"])' "$card")
  file="$dir/$bundle"
  [ -f "$file" ] || fail "$card names $bundle, which is missing"
  [ "$(stat -c %s "$file")" = "$bytes" ] || fail "$file: size differs from $card"
  [ "$(sha256sum "$file" | cut -d' ' -f1)" = "$sha" ] || fail "$file: SHA-256 differs from $card"
  echo "$name v$version: $bytes bytes, SHA-256 as the card says"
  for _ in $(seq 1 300); do
    "$cli" models --target "$target" > "$tmp/models.txt" 2>&1 && grep -q "$name" "$tmp/models.txt" && break
    kill -0 "$pid" 2>/dev/null || fail "the server exited"
    sleep 0.1
  done
  grep -q "$name" "$tmp/models.txt" || fail "the server does not list $name: $(cat "$tmp/models.txt")"
  mapfile -t synth_args < <(python3 -c 'import json,sys; [print(a) for a in json.load(open(sys.argv[1]))["synth_args"]]' "$card")
  data="$tmp/data-$name"
  "$train" synth --out "$data" "${synth_args[@]}" > "$tmp/synth.txt" || fail "synth: $(tail -3 "$tmp/synth.txt")"
  "$train" eval --model "$file" --data "$data" --report "$tmp/report-$name" \
    --no-deformation-transfer --threads 2 > "$tmp/eval.txt" || fail "eval: $(tail -5 "$tmp/eval.txt")"
  python3 - "$root/scripts" "$card" "$tmp/report-$name/report.json" <<'PY' || fail "$name: test figures differ from its card"
import json, sys
sys.path.insert(0, sys.argv[1])
import model_card
card = json.load(open(sys.argv[2]))["test_e_transfer"]
lines, ok = model_card.compare(card, model_card.transfer_figures(json.load(open(sys.argv[3]))), 1e-4)
print("\n".join(lines))
assert ok
PY
  if python3 -c 'import json,sys; sys.exit("test_rig" not in json.load(open(sys.argv[1])))' "$card"; then
    for tool in node "$root/tests/js/node_modules/gltf-validator"; do
      [ -e "$tool" ] || command -v "$tool" > /dev/null ||
        fail "$tool is missing (scripts/install-deps.sh installs it)"
    done
    "$train" eval-rig --model "$file" --data "$data" --report "$tmp/rig-$name" \
      --threads 2 > "$tmp/eval-rig.txt" || fail "eval-rig: $(tail -5 "$tmp/eval-rig.txt")"
    python3 - "$root/scripts" "$card" "$tmp/rig-$name/report.json" <<'PY' || fail "$name: rig figures differ from its card"
import json, sys
sys.path.insert(0, sys.argv[1])
import model_card
card = json.load(open(sys.argv[2]))["test_rig"]
lines, ok = model_card.compare(card, model_card.rig_figures(json.load(open(sys.argv[3]))), 1e-4)
print("\n".join(lines))
assert ok
PY
    # Its ARKit rig from the server, as a platform loads it.
    "$cli" rig --target "$target" --model "$name" "$data/subject_000/models_reg/1_neutral.obj" \
      "$tmp/$name-arkit.glb" --names arkit || fail "$name: rig --names arkit"
    node "$root/tests/js/validate_glb.mjs" "$tmp/$name-arkit.glb" || fail "$name: glTF-Validator"
  fi
  rm -rf "$data"
done
echo "shipped models: all checks passed"

#!/usr/bin/env bash
# Every bundle shipped under models/ (each models/NAME/card.json): its file
# matches the card's SHA-256 and size, facetune-server serves it, and
# `facetune-train eval` on its recreated dataset (synth with the card's
# arguments) scores the card's test figures within 1e-4 mm.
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
  python3 - "$card" "$tmp/report-$name/report.json" <<'PY' || fail "$name: test figures differ from its card"
import json, sys
card = json.load(open(sys.argv[1]))["test_e_transfer"]
methods = json.load(open(sys.argv[2]))["methods"]
got = {}
for m in methods:
    if "e_transfer" not in m:
        continue
    n, v = m["name"], m["e_transfer"]["overall_mm"]
    if n == "offset copy / class-mean offset": got["offset_copy_mm"] = v
    elif ", by class name" in n: got["by_class_mm"] = v
    elif "relative with the source's support" in n: got["change_with_support_mm"] = v
    elif "relative to the source's neutral" in n: got["change_mm"] = v
    elif n.startswith("class-mean offset") or "support of its neutralization" in n: pass
    else: got["from_mesh_mm"] = v
for k in ("from_mesh_mm", "change_mm", "change_with_support_mm", "by_class_mm", "offset_copy_mm"):
    d = abs(got[k] - card[k])
    print(f"  {k}: card {card[k]:.6f}, now {got[k]:.6f} (|diff| {d:.1e} mm)")
    assert d <= 1e-4, k
PY
done
echo "shipped models: all checks passed"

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

# Errors: clear message, non-zero exit.
if msg=$("$bin" eval-baselines --data "$tmp/nothing" --report "$tmp/r2" 2>&1); then
  fail "missing dataset accepted"
fi
echo "$msg" | grep -q "no such dataset directory" || fail "message: $msg"
if msg=$("$bin" synth --ict "$tmp/nothing" --out "$tmp/x" 2>&1); then
  fail "missing ICT dir accepted"
fi
echo "trainer e2e: all checks passed"

#!/usr/bin/env bash
# facetune-train synth's benchmark variants (docs/dataset.md "Variants"): the
# flags reach the generator and its files; absent flags leave the main set.
set -euo pipefail
bin="$1"
data="${FACETUNE_DATA_DIR:?}"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
command -v python3 >/dev/null || fail "python3 is needed to read the JSON files"
# json FILE EXPR: prints EXPR evaluated on the parsed FILE (as j).
json() { python3 -c "import json,sys; j=json.load(open(sys.argv[1])); print(($2))" "$1"; }
synth() { "$bin" synth --ict "$data" --subjects 3 --triplets 2 --test-fraction 0.34 "$@"; }

help=$("$bin" synth --help)
for flag in --law --noise-mm --sigma --seed; do
  echo "$help" | grep -q -- "$flag" || fail "synth --help lacks $flag"
done

synth --out "$tmp/clean" >/dev/null
[ "$(json "$tmp/clean/metadata.json" "'law' in j or 'scan_noise' in j")" = False ] \
  || fail "the clean default writes variant keys into metadata.json"
[ "$(json "$tmp/clean/benchmark.json" "j['law'], j['noise_mm']")" = "('ict-coupled', 0.0)" ] \
  || fail "benchmark.json of the clean default"

out=$(synth --out "$tmp/noisy" --noise-mm)
echo "$out" | grep -q "noise alone" || fail "no noise figure: $out"
[ "$(json "$tmp/noisy/metadata.json" "j['scan_noise']['sigma_mm'], j['scan_noise']['field_mm']")" = "(0.1, 0.2)" ] \
  || fail "bare --noise-mm is not 0.1 mm"
synth --out "$tmp/noisy2" --noise-mm 0.05 >/dev/null
[ "$(json "$tmp/noisy2/benchmark.json" "j['noise_mm']")" = 0.05 ] || fail "--noise-mm 0.05"
cmp -s "$tmp/clean/subject_000/models_reg/2_smile.obj" \
  "$tmp/noisy/subject_000/models_reg/2_smile.obj" && fail "noisy mesh equals the clean one"

synth --out "$tmp/lawb" --law ict-coupled-b >/dev/null
[ "$(json "$tmp/lawb/metadata.json" "j['law']")" = ict-coupled-b ] || fail "--law"
cmp -s "$tmp/clean/subject_000/models_reg/2_smile.obj" \
  "$tmp/lawb/subject_000/models_reg/2_smile.obj" && fail "law b mesh equals law a's"
cmp -s "$tmp/clean/subject_000/models_reg/1_neutral.obj" \
  "$tmp/lawb/subject_000/models_reg/1_neutral.obj" || fail "law b changed the neutral face"

synth --out "$tmp/wide" --sigma 1.5 --seed 2 >/dev/null
[ "$(json "$tmp/wide/metadata.json" "j['seed'], j['options']['identity_sigma']")" = "(2, 1.5)" ] \
  || fail "--sigma 1.5 --seed 2"

for bad in "--law ict-coupled-c" "--noise-mm -1"; do
  # shellcheck disable=SC2086
  if synth --out "$tmp/bad" $bad >/dev/null 2>&1; then fail "accepted $bad"; fi
done
echo "synth variants: OK"

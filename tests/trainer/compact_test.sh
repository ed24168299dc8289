#!/usr/bin/env bash
# facetune-train compact on the test bundle (every tensor of 1,000 elements
# or more to float16): the compact bundle is smaller, framed as format
# version 2, within --max-change-mm and served by facetune-server; with
# --float32-mantissa-bits 15 --compress it is framed as version 3, smaller
# still, and served too; a limit it cannot meet writes nothing and exits 1
# with the measured change.
#
#   compact_test.sh FACETUNE_TRAIN WRITE_TEST_BUNDLE FACETUNE FACETUNE_SERVER
set -euo pipefail
train="$1"
write_bundle="$2"
cli="$3"
server_bin="$4"
source "$(dirname "$0")/../testing/e2e.sh"
"$write_bundle" "$tmp/models" ict 1 > /dev/null
in="$tmp/models/ict/1/model.ftb"
mkdir -p "$tmp/models/ict/2"
"$train" compact --model "$in" --out "$tmp/models/ict/2/model.ftb" --min-elements 1000 \
  --max-change-mm 0.01 --threads 1 | tee "$tmp/out.txt" || fail "compact"
grep -q "output change over 1 faces" "$tmp/out.txt" || fail "no change figure"
a=$(stat -c %s "$in")
b=$(stat -c %s "$tmp/models/ict/2/model.ftb")
[ "$b" -lt $((a * 8 / 10)) ] || fail "compact bundle $b bytes, original $a"
version=$(python3 -c 'import sys; d=open(sys.argv[1],"rb").read(12); print(int.from_bytes(d[8:12],"little"))' "$tmp/models/ict/2/model.ftb")
[ "$version" = 2 ] || fail "format version $version, not 2"
# --name renames the bundle (format 2 keeps its header's name readable).
"$train" compact --model "$in" --out "$tmp/renamed.ftb" --min-elements 1000 \
  --name ict-renamed --threads 1 > /dev/null || fail "compact --name"
grep -q "ict-renamed" "$tmp/renamed.ftb" || fail "--name did not rename the bundle"
"$train" compact --model "$in" --out "$tmp/unnamed.ftb" --name "" > "$tmp/noname.txt" 2>&1 \
  && fail "an empty --name was accepted"
grep -q "must not be empty" "$tmp/noname.txt" || fail "no reason: $(cat "$tmp/noname.txt")"
mkdir -p "$tmp/models/ict/3"
"$train" compact --model "$in" --out "$tmp/models/ict/3/model.ftb" --min-elements 1000 \
  --max-change-mm 0.01 --float32-mantissa-bits 15 --compress --threads 1 \
  | tee "$tmp/out3.txt" || fail "compact --compress"
grep -q "; compressed; bundle" "$tmp/out3.txt" || fail "not reported compressed"
c=$(stat -c %s "$tmp/models/ict/3/model.ftb")
[ "$c" -lt "$b" ] || fail "compressed bundle $c bytes, float16 $b"
version=$(python3 -c 'import sys; d=open(sys.argv[1],"rb").read(12); print(int.from_bytes(d[8:12],"little"))' "$tmp/models/ict/3/model.ftb")
[ "$version" = 3 ] || fail "format version $version, not 3"
set +e
"$train" compact --model "$in" --out "$tmp/never.ftb" --min-elements 1000 \
  --max-change-mm 0.0000001 --threads 1 > "$tmp/bad.txt" 2>&1
rc=$?
set -e
[ "$rc" -eq 1 ] || fail "an unmet --max-change-mm exits $rc"
grep -q "more than --max-change-mm" "$tmp/bad.txt" || fail "no reason: $(cat "$tmp/bad.txt")"
[ ! -e "$tmp/never.ftb" ] || fail "a refused bundle was written"
start_server "$server_bin" "$tmp/models"
for _ in $(seq 1 100); do
  "$cli" models --target "$target" > "$tmp/models.txt" 2>&1 && break
  sleep 0.1
done
grep -q "ict" "$tmp/models.txt" || fail "no models listed: $(cat "$tmp/models.txt"; tail "$tmp/server.log")"
"$cli" transfer --target "$target" --version 2 "${FACETUNE_DATA_DIR:?}/neutral.obj" \
  "$tmp/out.obj" --expression smile || fail "Transfer on the compact bundle"
[ -s "$tmp/out.obj" ] || fail "no output"
"$cli" transfer --target "$target" --version 3 "${FACETUNE_DATA_DIR:?}/neutral.obj" \
  "$tmp/out3.obj" --expression smile || fail "Transfer on the compressed bundle"
[ -s "$tmp/out3.obj" ] || fail "no output from the compressed bundle"
echo "compact: all checks passed"

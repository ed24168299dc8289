#!/usr/bin/env bash
# facetune (the CLI) against the real facetune-server binary on a loopback
# port, end to end: models, transfer, rig, a batch job with a failing job
# (exit 1, failure listed), --skip-existing resume, exit codes, --help of
# every subcommand, and a TLS + bearer-token server.
#
#   rpc_e2e_test.sh FACETUNE FACETUNE_SERVER WRITE_TEST_BUNDLE
#
# The bundle is tests/core/model's test bundle (FACETUNE_TEST_BUNDLE=path
# replaces it, e.g. a trained smoke bundle over the ICT template); faces are
# the ICT data's identities (FACETUNE_DATA_DIR).
set -euo pipefail
# The TLS + token checks need openssl: without it this test fails, first
# thing (client.rpc_e2e_fails_without_openssl keeps it so).
if ! command -v openssl > /dev/null 2>&1; then
  echo "FAIL: openssl is not on PATH; the TLS + bearer-token checks need it" \
    "(scripts/install-deps.sh installs it)" >&2
  exit 1
fi
cli="$1"
server_bin="$2"
write_bundle="$3"
data="${FACETUNE_DATA_DIR:?}"
tmp=$(mktemp -d)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  for p in "${pids[@]}"; do wait "$p" 2>/dev/null || true; done
  rm -rf "$tmp"
}
trap cleanup EXIT
fail() {
  echo "FAIL: $*" >&2
  for log in "$tmp"/server*.log; do
    [ -f "$log" ] && { echo "--- $log" >&2; tail -20 "$log" >&2; }
  done
  exit 1
}
free_port() {
  python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'
}

# --help everywhere.
"$cli" --help | grep -q batch || fail "--help does not list batch"
for sub in convert models encode decode transfer neutralize interpolate rig batch; do
  "$cli" "$sub" --help > "$tmp/help.txt" || fail "$sub --help exit code"
  grep -q "Usage" "$tmp/help.txt" || fail "$sub --help prints no usage"
done
"$cli" transfer --help | grep -q -- "--token-file" || fail "transfer --help lacks --token-file"
"$cli" batch --help | grep -q -- "--skip-existing" || fail "batch --help lacks --skip-existing"
set +e
"$cli" transfer 2>/dev/null; rc=$?
set -e
[ "$rc" -eq 2 ] || fail "bad command line exits $rc, not 2"

"$write_bundle" "$tmp/models" ict 1 > /dev/null
port=$(free_port)
"$server_bin" --model-repository "$tmp/models" --host 127.0.0.1 --port "$port" \
  --health-port 0 --metrics-port 0 --threads 1 --reload-seconds 0 \
  > "$tmp/server.log" 2>&1 &
pids+=($!)
server_pid=$!
srv=(--server "127.0.0.1:$port" --deadline 60)

# The first call retries until the server listens and has loaded the model.
"$cli" models "${srv[@]}" --retries 12 --retry-backoff 0.25 > "$tmp/models.txt" \
  || fail "models"
grep -q "^ict  *1  *6706 " "$tmp/models.txt" || fail "models output: $(cat "$tmp/models.txt")"
"$cli" models "${srv[@]}" --model ict --template "$tmp/template.obj" \
  | grep -q "expressions: neutral, smile, jaw_open" || fail "models --model"
[ -s "$tmp/template.obj" ] || fail "no template written"

# --pin-workers auto: the default workers (one per CPU of the mask) x 1
# thread fill the mask, so each ft-worker-<i> is pinned to its own CPU, the
# i-th of the mask, as the log says.
mask=($(python3 -c 'import os; print(*sorted(os.sched_getaffinity(0)))'))
workers=0
for t in /proc/"$server_pid"/task/*; do
  name=$(cat "$t/comm")
  case "$name" in ft-worker-*) ;; *) continue ;; esac
  i=${name#ft-worker-}
  allowed=$(awk '/^Cpus_allowed_list:/ {print $2}' "$t/status")
  [ "$allowed" = "${mask[$i]}" ] \
    || fail "$name may run on CPUs $allowed, not only CPU ${mask[$i]}"
  grep -q "worker $i pinned to CPU(s) ${mask[$i]}\$" "$tmp/server.log" \
    || fail "the log does not say where $name was pinned"
  workers=$((workers + 1))
done
[ "$workers" -eq "${#mask[@]}" ] \
  || fail "$workers ft-worker threads for ${#mask[@]} CPUs"

# transfer: a real ICT identity gets the smile class, written as PLY.
"$cli" transfer "${srv[@]}" "$data/identity/identity003.obj" "$tmp/smile.ply" -e smile \
  || fail "transfer"
"$cli" convert "$tmp/smile.ply" "$tmp/smile.obj" | grep -q "6706 vertices, 13120 triangles" \
  || fail "transfer output is not the template topology"
cmp -s "$tmp/smile.obj" "$data/identity/identity003.obj" && fail "transfer changed nothing"
# Output keeps the input's face list: same 'f' lines as the input OBJ.
diff <(grep '^f ' "$tmp/smile.obj") <(grep '^f ' "$("$cli" convert --quiet \
  "$data/identity/identity003.obj" "$tmp/in.obj"; echo "$tmp/in.obj")") > /dev/null \
  || fail "transfer output triangles differ from the input's"
# Unknown expression: exit 1 with the server's NOT_FOUND.
set +e
out=$("$cli" transfer "${srv[@]}" "$data/identity/identity003.obj" "$tmp/x.obj" -e frown 2>&1); rc=$?
set -e
[ "$rc" -eq 1 ] || fail "unknown expression exits $rc"
echo "$out" | grep -q "NOT_FOUND" || fail "unknown expression message: $out"
[ ! -e "$tmp/x.obj" ] || fail "output written on error"

# rig: every class plus rig.json.
"$cli" rig "${srv[@]}" "$data/identity/identity004.obj" "$tmp/rig" --format drc || fail "rig"
for e in neutral smile jaw_open; do
  [ -s "$tmp/rig/$e.drc" ] || fail "rig lacks $e.drc"
done
grep -q '"base": "neutral.drc"' "$tmp/rig/rig.json" || fail "rig.json: $(cat "$tmp/rig/rig.json")"

# encode -> decode (the codes file's model), neutralize, interpolate.
"$cli" encode "${srv[@]}" "$data/identity/identity003.obj" "$data/identity/identity004.obj" \
  -o "$tmp/codes.json" || fail "encode"
grep -q '"version": 1' "$tmp/codes.json" || fail "codes file: $(head -c 300 "$tmp/codes.json")"
"$cli" decode "${srv[@]}" "$tmp/codes.json" "$tmp/dec3.obj" "$tmp/dec4.off" || fail "decode"
"$cli" convert "$tmp/dec4.off" "$tmp/dec4.obj" | grep -q "6706 vertices" || fail "decode output"
"$cli" neutralize "${srv[@]}" "$data/identity/identity003.obj" "$tmp/neutral.obj" || fail "neutralize"
"$cli" interpolate "${srv[@]}" "$data/identity/identity003.obj" "$tmp/codes.json" \
  "$tmp/interp" --t 0,0.5,1 --space both --format ply || fail "interpolate"
[ -s "$tmp/interp/002.ply" ] && [ ! -e "$tmp/interp/003.ply" ] || fail "interpolate outputs"

# batch: a CSV jobs file with one failing job -> exit 1 and the failure listed.
mkdir -p "$tmp/batch"
{
  echo "input,output,expression,alpha"
  for i in 0 1 2 3; do
    echo "$data/identity/identity00$i.obj,out/face$i.obj,,"
  done
  echo "$data/identity/identity005.obj,out/bad.obj,no_such_class,"
  echo "$data/identity/identity006.obj,out/half.stl,smile,0.5"
} > "$tmp/batch/jobs.csv"
set +e
"$cli" batch transfer "${srv[@]}" --jobs "$tmp/batch/jobs.csv" -e jaw_open -c 3 \
  > "$tmp/batch/summary.txt" 2> "$tmp/batch/progress.txt"; rc=$?
set -e
[ "$rc" -eq 1 ] || fail "batch with a failing job exits $rc"
grep -q "6 jobs: 5 ok, 1 failed, 0 skipped" "$tmp/batch/summary.txt" \
  || fail "batch summary: $(cat "$tmp/batch/summary.txt")"
grep -q "FAILED $tmp/batch/jobs.csv:6 .*NOT_FOUND" "$tmp/batch/summary.txt" \
  || fail "batch failure not listed: $(cat "$tmp/batch/summary.txt")"
grep -q "^\[6/6\]" "$tmp/batch/progress.txt" || fail "no plain progress lines (not a tty)"
for i in 0 1 2 3; do [ -s "$tmp/batch/out/face$i.obj" ] || fail "batch output $i"; done
[ -s "$tmp/batch/out/half.stl" ] || fail "batch stl output"

# Resume: drop the failing job; done jobs are skipped, the removed one reruns.
grep -v no_such_class "$tmp/batch/jobs.csv" > "$tmp/batch/jobs2.csv"
rm "$tmp/batch/out/face2.obj"
"$cli" batch transfer "${srv[@]}" --jobs "$tmp/batch/jobs2.csv" -e jaw_open --skip-existing \
  > "$tmp/batch/summary2.txt" 2>/dev/null || fail "resumed batch failed"
grep -q "5 jobs: 1 ok, 0 failed, 4 skipped" "$tmp/batch/summary2.txt" \
  || fail "resume summary: $(cat "$tmp/batch/summary2.txt")"

# --inputs GLOB --out DIR, neutralize, JSONL-free.
"$cli" batch neutralize "${srv[@]}" --inputs "$data/identity/identity01[0-2].obj" \
  --out "$tmp/neutral" --format ply > "$tmp/batch/summary3.txt" 2>/dev/null \
  || fail "batch --inputs"
grep -q "3 jobs: 3 ok" "$tmp/batch/summary3.txt" || fail "inputs summary: $(cat "$tmp/batch/summary3.txt")"
[ -s "$tmp/neutral/identity011.ply" ] || fail "batch --inputs output"

# A JSONL rig batch.
printf '{"input": "%s", "output": "rigs/a", "expressions": ["smile"]}\n' \
  "$data/identity/identity007.obj" > "$tmp/batch/rigs.jsonl"
"$cli" batch rig "${srv[@]}" --jobs "$tmp/batch/rigs.jsonl" > /dev/null 2>&1 || fail "batch rig"
[ -s "$tmp/batch/rigs/a/smile.obj" ] && [ -s "$tmp/batch/rigs/a/rig.json" ] || fail "batch rig outputs"

# TLS + bearer token: a second server with both.
pki="$tmp/pki"
mkdir -p "$pki"
(
  cd "$pki"
  printf 'subjectAltName=DNS:localhost,IP:127.0.0.1\nextendedKeyUsage=serverAuth\n' > server.ext
  openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes \
    -keyout ca.key -out ca.crt -days 1 -subj /CN=facetune-e2e-ca \
    -addext basicConstraints=critical,CA:TRUE -addext keyUsage=critical,keyCertSign,cRLSign
  openssl req -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes \
    -keyout server.key -out server.csr -subj /CN=localhost
  openssl x509 -req -in server.csr -CA ca.crt -CAkey ca.key -CAcreateserial \
    -days 1 -extfile server.ext -out server.crt
) > "$tmp/openssl.log" 2>&1 || fail "openssl: $(cat "$tmp/openssl.log")"
echo "e2e-secret" > "$tmp/token"
tls_port=$(free_port)
"$server_bin" --model-repository "$tmp/models" --host 127.0.0.1 --port "$tls_port" \
  --health-port 0 --metrics-port 0 --threads 1 --reload-seconds 0 \
  --tls-cert "$pki/server.crt" --tls-key "$pki/server.key" \
  --auth-token-file "$tmp/token" > "$tmp/server-tls.log" 2>&1 &
pids+=($!)
tls=(--server "localhost:$tls_port" --tls-ca "$pki/ca.crt" --deadline 60)
"$cli" models "${tls[@]}" --token-file "$tmp/token" --retries 12 --retry-backoff 0.25 \
  > /dev/null || fail "models over TLS with the token"
"$cli" transfer "${tls[@]}" --token-file "$tmp/token" \
  "$data/identity/identity003.obj" "$tmp/tls.obj" -e smile || fail "transfer over TLS"
cmp -s "$tmp/tls.obj" "$tmp/smile.obj" || fail "TLS transfer differs from plaintext"
set +e
out=$("$cli" models "${tls[@]}" --token wrong 2>&1); rc=$?
set -e
[ "$rc" -eq 1 ] && echo "$out" | grep -q UNAUTHENTICATED || fail "wrong token: rc $rc: $out"
if grep -q e2e-secret "$tmp/server-tls.log"; then fail "the server's log shows the token"; fi

echo "rpc e2e: all checks passed"

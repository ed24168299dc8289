#!/usr/bin/env bash
# facetune-loadgen against the real facetune-server binary that it starts on
# loopback: 2 s at concurrency 2 with the test bundle (tests/core/model's
# untrained generator over the ICT template), the in-process baseline, the
# JSON report; then the streaming mode (Retarget streams at 30 fps, mesh and
# weight frames). Checks plumbing, not speed.
#
#   loadgen_smoke_test.sh FACETUNE_LOADGEN FACETUNE_SERVER WRITE_TEST_BUNDLE
set -euo pipefail
loadgen="$1"
server_bin="$2"
write_bundle="$3"
: "${FACETUNE_DATA_DIR:?}"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() {
  echo "FAIL: $*" >&2
  [ -f "$tmp/server.log" ] && { echo "--- server log" >&2; tail -20 "$tmp/server.log" >&2; }
  exit 1
}

"$write_bundle" "$tmp/models" ict 1 > /dev/null
out=$("$loadgen" --server-binary "$server_bin" --model-repository "$tmp/models" \
  --server-log "$tmp/server.log" --threads 1 --concurrency 2 --duration 2 \
  --warmup 0.3 --model-seconds 0.5 --expression smile --min-ok 1 \
  --json "$tmp/out.json") || fail "loadgen exit code: $out"
echo "$out"
echo "$out" | grep -q "^2 .* OK " || fail "no OK row in the table"
echo "$out" | grep -q "FaceModel::Transfer" || fail "no in-process row"
echo "$out" | grep -q "server memory: VmRSS" || fail "no server memory line"
python3 - "$tmp/out.json" <<'PY' || fail "JSON report"
import json, sys
r = json.load(open(sys.argv[1]))
level = r["levels"][0]
assert level["concurrency"] == 2, level
ok = level["codes"]["OK"]
assert ok["count"] > 0 and ok["p50_ms"] > 0 and ok["max_ms"] >= ok["p99_ms"], ok
assert sum(b["count"] for b in ok["histogram"]) == ok["count"], ok["histogram"]
assert level["throughput_per_s_median"] > 0
assert r["in_process"]["model"]["count"] > 0
assert r["server_memory"]["vmhwm_kb"] > 0
assert r["server"]["exit_code"] == 0, r["server"]
assert r["workload"]["vertices"] == 6706
print("json ok:", ok["count"], "OK calls, p50", round(ok["p50_ms"], 2), "ms")
PY

# As a change (Style.change: a face and that person's neutral), both ways.
style="$FACETUNE_DATA_DIR/expression/jawOpen.obj"
out=$("$loadgen" --server-binary "$server_bin" --model-repository "$tmp/models" \
  --threads 1 --concurrency 1 --duration 1 --warmup 0.2 --model-seconds 0.3 \
  --style-mesh "$style" --style-neutral "$FACETUNE_DATA_DIR/neutral.obj" \
  --min-ok 1 --json "$tmp/change.json") || fail "loadgen (change) exit code: $out"
python3 - "$tmp/change.json" <<'PY' || fail "JSON report (change)"
import json, sys
r = json.load(open(sys.argv[1]))
assert r["workload"]["style"].startswith("change "), r["workload"]["style"]
assert r["levels"][0]["codes"]["OK"]["count"] > 0, r["levels"][0]["codes"]
assert r["in_process"]["model"]["count"] > 0
print("change ok:", r["workload"]["style"])
PY
"$loadgen" --server-binary "$server_bin" --model-repository "$tmp/models" \
  --style-neutral "$FACETUNE_DATA_DIR/neutral.obj" --duration 1 > "$tmp/bad.txt" 2>&1 \
  && fail "--style-neutral without --style-mesh was accepted"
grep -q "needs --style-mesh" "$tmp/bad.txt" || fail "no reason given: $(cat "$tmp/bad.txt")"
# Streaming mode: Retarget streams at a frame rate (mesh and weight frames).
for frames in mesh weights; do
  out=$("$loadgen" --server-binary "$server_bin" --model-repository "$tmp/models" \
    --threads 1 --streams 2 --fps 30 --frames "$frames" --duration 1 --warmup 0.2 \
    --style-mesh "$style" --style-neutral "$FACETUNE_DATA_DIR/neutral.obj" \
    --json "$tmp/streams-$frames.json") || fail "loadgen --streams ($frames): $out"
  python3 - "$tmp/streams-$frames.json" "$frames" <<'PY' || fail "JSON report (streams, $frames)"
import json, sys
r = json.load(open(sys.argv[1]))
s = r["streams"]
assert s["frames"] == sys.argv[2] and s["fps"] == 30, s
level = s["levels"][0]
assert level["streams"] == 2 and level["lost"] == 0 and level["reordered"] == 0, level
# 2 streams x 30 fps x 1 s, give or take a frame per stream.
assert 56 <= level["sent"] <= 62 and level["answered"] == level["sent"], level
assert level["latency"]["p50_ms"] > 0, level["latency"]
print("streams ok:", sys.argv[2], level["answered"], "frames, p50",
      round(level["latency"]["p50_ms"], 2), "ms")
PY
done
echo "loadgen smoke: all checks passed"

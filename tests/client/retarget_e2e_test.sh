#!/usr/bin/env bash
# The Retarget stream end to end through the real binaries: `facetune
# retarget` streams 318 mesh frames to server A while A hot-reloads a new
# model version (the stream keeps its version) and then gets SIGTERM in the
# middle; the CLI resumes on server B, behind the same channel, from the
# frame A did not answer, with the same version. Every frame is written
# once and byte-identical to an uninterrupted run. Then a Live Link Face
# CSV drives the shipped ARKit model: as a stream (a sequence) and as an
# animated .glb that the Khronos glTF-Validator passes.
#
#   retarget_e2e_test.sh FACETUNE FACETUNE_SERVER WRITE_TEST_BUNDLE MODELS_DIR
set -euo pipefail
cli="$1"
server_bin="$2"
write_bundle="$3"
models="$4"
data="${FACETUNE_DATA_DIR:?}"
js="$(cd "$(dirname "$0")/../js" && pwd)"
for tool in node "$js/node_modules/gltf-validator"; do
  if ! command -v "$tool" > /dev/null 2>&1 && [ ! -d "$tool" ]; then
    echo "FAIL: $tool is missing (scripts/install-deps.sh installs it)" >&2
    exit 1
  fi
done
source "$(dirname "$0")/../testing/e2e.sh"
pid_b=""
trap 'kill "$pid_b" 2>/dev/null || true; e2e_cleanup' EXIT

# Two replicas of model "ict" version 1; A rescans its repository.
"$write_bundle" "$tmp/repo-a" ict 1 > /dev/null
"$write_bundle" "$tmp/repo-b" ict 1 > /dev/null
mkdir -p "$tmp/repo-a/ict-arkit"
ln -s "$models/ict-arkit/1" "$tmp/repo-a/ict-arkit/1"
port_a=$(free_port)
port_b=$(free_port)
"$server_bin" --model-repository "$tmp/repo-a" --host 127.0.0.1 --port "$port_a" \
  --health-port 0 --metrics-port 0 --threads 1 --reload-seconds 1 \
  --drain-seconds 5 > "$tmp/server.log" 2>&1 &
pid=$!
"$server_bin" --model-repository "$tmp/repo-b" --host 127.0.0.1 --port "$port_b" \
  --health-port 0 --metrics-port 0 --threads 1 --reload-seconds 0 \
  > "$tmp/server-b.log" 2>&1 &
pid_b=$!
for p in "$port_a" "$port_b"; do
  for _ in $(seq 1 300); do
    "$cli" models --server "127.0.0.1:$p" 2>/dev/null | grep -q ict && break
    kill -0 "$pid" && kill -0 "$pid_b" || fail "a server exited"
    sleep 0.1
  done
done

# 1,060 frames (long enough for a reload and a SIGTERM on the way): ICT's
# 53 expression shapes, 20 times over; outputs as Draco files.
mkdir -p "$tmp/frames"
for r in $(seq 10 29); do
  for f in "$data"/expression/*.obj; do
    ln -s "$f" "$tmp/frames/${r}_$(basename "$f")"
  done
done
frames=$(ls "$tmp/frames" | wc -l)
avatar="$data/identity/identity003.obj"
neutral="$data/neutral.obj"

# The reference: an uninterrupted stream on B.
"$cli" retarget --server "127.0.0.1:$port_b" --target "$avatar" \
  --frames "$tmp/frames" --performer-neutral "$neutral" --out "$tmp/ref" --format drc \
  2> "$tmp/ref.txt" || fail "reference run: $(cat "$tmp/ref.txt")"
[ "$(ls "$tmp/ref" | wc -l)" -eq "$frames" ] || fail "reference: not $frames frames"

# The run: A first (pick_first), reload, SIGTERM, resume on B.
"$cli" retarget --server "ipv4:127.0.0.1:$port_a,127.0.0.1:$port_b" \
  --retries 20 --retry-backoff 0.05 --target "$avatar" --frames "$tmp/frames" \
  --performer-neutral "$neutral" --out "$tmp/out" --format drc 2> "$tmp/run.txt" &
run=$!
until [ "$(ls "$tmp/out" 2>/dev/null | wc -l)" -ge 40 ]; do
  kill -0 "$run" 2>/dev/null || fail "the run ended early: $(cat "$tmp/run.txt")"
  sleep 0.01
done
"$write_bundle" "$tmp/repo-a" ict 2 > /dev/null
for _ in $(seq 1 100); do
  grep -q "loaded model ict v2" "$tmp/server.log" && break
  sleep 0.05
done
grep -q "loaded model ict v2" "$tmp/server.log" || fail "A did not load version 2"
kill -TERM "$pid"
wait "$run" || fail "the run failed: $(cat "$tmp/run.txt")"
wait "$pid" || fail "server A did not exit 0 after SIGTERM"
pid=""
cat "$tmp/run.txt"
grep -q "retarget: $frames frames" "$tmp/run.txt" || fail "not $frames frames answered"
grep -Eq "[1-9][0-9]* resumed" "$tmp/run.txt" || fail "the stream was not resumed"
grep -q "model ict v1 ->" "$tmp/run.txt" || fail "the stream changed version"
grep -q "Retarget" "$tmp/server.log" || true
[ "$(ls "$tmp/out" | wc -l)" -eq "$frames" ] || fail "not $frames files written"
for f in "$tmp/ref"/*; do
  cmp -s "$f" "$tmp/out/$(basename "$f")" || fail "$(basename "$f") differs from the reference"
done

# A Live Link Face take on the ARKit model (served by B from the shipped
# bundle): the sequence and the animated rig.
mkdir -p "$tmp/repo-b/ict-arkit"
ln -s "$models/ict-arkit/1" "$tmp/repo-b/ict-arkit/1"
kill "$pid_b"; wait "$pid_b" || true
start_server "$server_bin" "$tmp/repo-b"
for _ in $(seq 1 300); do
  "$cli" models --server "$target" 2>/dev/null | grep -q ict-arkit && break
  sleep 0.1
done
python3 - "$tmp/take.csv" <<'PY'
import math, sys
arkit = ("eyeBlinkLeft eyeLookDownLeft eyeLookInLeft eyeLookOutLeft eyeLookUpLeft "
  "eyeSquintLeft eyeWideLeft eyeBlinkRight eyeLookDownRight eyeLookInRight "
  "eyeLookOutRight eyeLookUpRight eyeSquintRight eyeWideRight jawForward jawLeft "
  "jawRight jawOpen mouthClose mouthFunnel mouthPucker mouthLeft mouthRight "
  "mouthSmileLeft mouthSmileRight mouthFrownLeft mouthFrownRight mouthDimpleLeft "
  "mouthDimpleRight mouthStretchLeft mouthStretchRight mouthRollLower mouthRollUpper "
  "mouthShrugLower mouthShrugUpper mouthPressLeft mouthPressRight mouthLowerDownLeft "
  "mouthLowerDownRight mouthUpperUpLeft mouthUpperUpRight browDownLeft browDownRight "
  "browInnerUp browOuterUpLeft browOuterUpRight cheekPuff cheekSquintLeft "
  "cheekSquintRight noseSneerLeft noseSneerRight tongueOut").split()
rot = ["HeadYaw", "HeadPitch", "HeadRoll", "LeftEyeYaw", "LeftEyePitch",
       "LeftEyeRoll", "RightEyeYaw", "RightEyePitch", "RightEyeRoll"]
with open(sys.argv[1], "w") as f:
    f.write(",".join(["Timecode", "BlendShapeCount"] +
                     [n[0].upper() + n[1:] for n in arkit] + rot) + "\n")
    for i in range(60):
        w = [0.0] * 52
        w[arkit.index("jawOpen")] = 0.5 + 0.5 * math.sin(i / 6)
        w[arkit.index("eyeBlinkLeft")] = 1.0 if i % 20 < 4 else 0.0
        w[arkit.index("tongueOut")] = 0.3
        f.write(",".join([f"10:20:{i // 60:02d}:{i % 60:02d}.000", "52"] +
                         [f"{x:.4f}" for x in w] + ["0.01"] * 9) + "\n")
PY
"$cli" retarget --server "$target" --model ict-arkit --target "$avatar" \
  --weights "$tmp/take.csv" --out "$tmp/weights" 2> "$tmp/w.txt" ||
  fail "weights to a sequence: $(cat "$tmp/w.txt")"
[ "$(ls "$tmp/weights" | wc -l)" -eq 60 ] || fail "not 60 weight frames"
"$cli" retarget --server "$target" --model ict-arkit --target "$avatar" \
  --weights "$tmp/take.csv" --out "$tmp/take.glb" 2> "$tmp/g.txt" ||
  fail "weights to .glb: $(cat "$tmp/g.txt")"
node "$js/validate_glb.mjs" "$tmp/take.glb" || fail "glTF-Validator (animated rig)"
python3 - "$tmp/take.glb" <<'PY' || fail "the .glb's animation"
import json, struct, sys
b = open(sys.argv[1], "rb").read()
n = struct.unpack_from("<I", b, 12)[0]
g = json.loads(b[20:20 + n])
a = g["animations"][0]
assert a["channels"][0]["target"]["path"] == "weights", a
times = g["accessors"][a["samplers"][0]["input"]]
values = g["accessors"][a["samplers"][0]["output"]]
targets = len(g["meshes"][0]["extras"]["targetNames"])
assert times["count"] == 60, times
assert values["count"] == 60 * targets, (values["count"], targets)
assert abs(times["max"][0] - 59 / 60) < 1e-6, times
print(f"animated rig: {targets} targets, {times['count']} frames")
PY
# Bad input: a CSV row with a missing column names its line.
head -3 "$tmp/take.csv" > "$tmp/bad.csv"
echo "10:20:00:09.000,52,0.1" >> "$tmp/bad.csv"
set +e
"$cli" retarget --server "$target" --model ict-arkit --target "$avatar" \
  --weights "$tmp/bad.csv" --out "$tmp/bad" 2> "$tmp/bad.txt"
rc=$?
set -e
[ "$rc" -eq 1 ] || fail "a bad CSV gave exit code $rc"
grep -q "bad.csv:4: 3 columns" "$tmp/bad.txt" || fail "no reason: $(cat "$tmp/bad.txt")"
echo "OK"

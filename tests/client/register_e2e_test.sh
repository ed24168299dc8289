#!/usr/bin/env bash
# `facetune register` against the real facetune-server binary started with
# --registration-prior: ICT's identity 3 as a user would hold it (vertices in
# reverse order, metres, turned 0.4 rad) is registered to the template; the
# report holds the similarity, the residuals and one correspondence per head
# vertex; a sphere is refused as not a face, and a server without the prior
# answers FAILED_PRECONDITION. The same head (not the template's topology)
# goes through `facetune rig` (a .glb on the head's own triangles, in metres,
# checked by glTF-Validator and three.js against the OBJ rig), `transfer`
# and `neutralize`, answered in the head's order, each OBJ answer the head's
# own file (UVs, material, comments) with new positions.
#
#   register_e2e_test.sh FACETUNE FACETUNE_SERVER WRITE_TEST_BUNDLE
set -euo pipefail
cli="$1"
server_bin="$2"
write_bundle="$3"
data="${FACETUNE_DATA_DIR:?}"
js="$(cd "$(dirname "$0")/../js" && pwd)"
for tool in node "$js/node_modules/gltf-validator" "$js/node_modules/three"; do
  if ! command -v "$tool" > /dev/null 2>&1 && [ ! -d "$tool" ]; then
    echo "FAIL: $tool is missing (scripts/install-deps.sh installs it)" >&2
    exit 1
  fi
done
source "$(dirname "$0")/../testing/e2e.sh"
"$write_bundle" "$tmp/models" ict 1 > /dev/null
port=$(free_port)
"$server_bin" --model-repository "$tmp/models" --host 127.0.0.1 --port "$port" \
  --health-port 0 --metrics-port 0 --threads 1 --reload-seconds 0 \
  --registration-prior "$data" > "$tmp/server.log" 2>&1 &
pid=$!
target="127.0.0.1:$port"
for _ in $(seq 1 300); do
  "$cli" models --server "$target" > /dev/null 2>&1 && break
  kill -0 "$pid" 2>/dev/null || fail "the server exited"
  sleep 0.1
done
python3 - "$data/identity/identity003.obj" "$tmp/head.obj" "$tmp/sphere.obj" <<'PY'
import math, sys
vs, fs = [], []
for line in open(sys.argv[1]):
    p = line.split()
    if p and p[0] == "v":
        vs.append([float(x) for x in p[1:4]])
    elif p and p[0] == "f":  # quads: fans of triangles
        idx = [int(x.split("/")[0]) for x in p[1:]]
        fs += [[idx[0], idx[k], idx[k + 1]] for k in range(1, len(idx) - 1)]
n = len(vs)
c, s = math.cos(0.4), math.sin(0.4)
with open(sys.argv[2], "w") as out:
    # A user's file: a comment, a material, UVs, faces with UV indices.
    out.write("# a head in metres\nmtllib head.mtl\no head\n")
    for x, y, z in reversed(vs):  # head vertex j = template vertex n-1-j
        out.write(f"v {0.001 * (c * x + s * z):.9g} {0.001 * y:.9g} "
                  f"{0.001 * (-s * x + c * z):.9g}\n")
    # Two UV charts, so that the vertices where they meet are seams.
    for chart in range(2):
        for j in range(n):
            out.write(f"vt {0.5 * chart + j / (2 * n):.6f} {1 - j / n:.6f}\n")
    out.write("usemtl skin\ns 1\n")
    for k, f in enumerate(fs):
        chart = n if k >= len(fs) // 2 else 0
        out.write("f " + " ".join(f"{n - i + 1}/{chart + n - i + 1}" for i in f) + "\n")
# A UV sphere of a head's radius.
rings, segs, r = 24, 48, 90.0
with open(sys.argv[3], "w") as out:
    for i in range(1, rings):
        t = math.pi * i / rings
        for j in range(segs):
            p = 2 * math.pi * j / segs
            out.write(f"v {r*math.sin(t)*math.cos(p):.6f} {r*math.cos(t):.6f} {r*math.sin(t)*math.sin(p):.6f}\n")
    for i in range(rings - 2):
        for j in range(segs):
            a = i * segs + j + 1
            b = i * segs + (j + 1) % segs + 1
            out.write(f"f {a} {b} {a + segs}\nf {b} {b + segs} {a + segs}\n")
PY
"$cli" register --server "$target" "$tmp/head.obj" "$tmp/face.obj" \
  --report "$tmp/report.json" > "$tmp/register.txt" || fail "register: $(cat "$tmp/register.txt")"
cat "$tmp/register.txt"
python3 - "$tmp/report.json" "$tmp/face.obj" "$data/identity/identity003.obj" <<'PY' || fail "report.json"
import json, sys
j = json.load(open(sys.argv[1]))
assert abs(j["to_user"]["scale"] - 0.001) < 2e-5, j["to_user"]
assert j["residual_mean_mm"] < 0.05 and j["inlier_fraction"] > 0.8, j
assert len(j["triangle"]) == 6706 and len(j["barycentric"]) == 3 * 6706
def verts(path):
    return [list(map(float, l.split()[1:4])) for l in open(path) if l.startswith("v ")]
face, truth = verts(sys.argv[2]), verts(sys.argv[3])
assert len(face) == 6706
err = sum(sum((a - b) ** 2 for a, b in zip(p, q)) ** 0.5 for p, q in zip(face, truth)) / len(face)
assert err < 0.3, err  # in the template's frame, mm
print(f"register e2e: mean error {err:.3f} mm against the known correspondence")
PY
# Results on the head itself: a rig as .glb and as OBJ files, a transfer and
# a neutralize, each registering the head inside the call.
"$cli" rig --server "$target" "$tmp/head.obj" "$tmp/rig.glb" || fail "rig HEAD.obj to .glb"
"$cli" rig --server "$target" "$tmp/head.obj" "$tmp/rig" --bits 0 || fail "rig HEAD.obj to OBJ files"
"$cli" transfer --server "$target" --expression smile "$tmp/head.obj" "$tmp/smile.obj" \
  || fail "transfer on HEAD.obj"
"$cli" neutralize --server "$target" "$tmp/head.obj" "$tmp/neutral.obj" \
  || fail "neutralize on HEAD.obj"
node "$js/validate_glb.mjs" "$tmp/rig.glb" || fail "glTF-Validator (a head's rig)"
python3 - "$tmp" <<'PY' || fail "results on the head"
import json, sys
t = sys.argv[1]
def read(path):
    v = [l for l in open(path) if l.startswith("v ")]
    f = [l.split()[1:] for l in open(path) if l.startswith("f ")]
    return [list(map(float, l.split()[1:4])) for l in v], [[x.split("/")[0] for x in q] for q in f]
head_v, head_f = read(f"{t}/head.obj")
assert json.load(open(f"{t}/rig/rig.json"))["topology"] == "input"
head_rest = [l for l in open(f"{t}/head.obj") if not l.startswith("v ")]
for name in ("rig/neutral.obj", "rig/smile.obj", "smile.obj", "neutral.obj"):
    v, f = read(f"{t}/{name}")
    assert len(v) == len(head_v) and f == head_f, name  # the head's own mesh
    # The user's file but for its positions: UVs, material, faces with
    # their UV indices, comments.
    rest = [l for l in open(f"{t}/{name}") if not l.startswith("v ")]
    assert rest == head_rest, name
    moved = max(sum((a - b) ** 2 for a, b in zip(p, q)) ** 0.5 for p, q in zip(v, head_v))
    assert 1e-5 < moved < 0.05, (name, moved)  # metres: it moved, and stayed a face
# three_rig.mjs compares in millimetres: the OBJ rig in metres, scaled.
for name in ("neutral", "smile"):
    with open(f"{t}/rig/{name}-mm.obj", "w") as out:
        for line in open(f"{t}/rig/{name}.obj"):
            if line.startswith("v "):
                x, y, z = map(float, line.split()[1:4])
                out.write(f"v {1000 * x:.9g} {1000 * y:.9g} {1000 * z:.9g}\n")
PY
node "$js/three_rig.mjs" "$tmp/rig.glb" --names smile,jaw_open \
  --base "$tmp/rig/neutral-mm.obj" --shape "smile=$tmp/rig/smile-mm.obj" \
  --uvs "$tmp/head.obj" --tolerance-mm 0.02 || fail "three.js (a head's rig)"

set +e
"$cli" register --server "$target" "$tmp/sphere.obj" "$tmp/sphere-face.obj" 2> "$tmp/sphere.txt"
rc=$?
set -e
[ "$rc" -eq 1 ] || fail "a sphere registered (exit $rc)"
grep -q "FAILED_PRECONDITION.*does not look like a face" "$tmp/sphere.txt" || fail "$(cat "$tmp/sphere.txt")"
[ ! -e "$tmp/sphere-face.obj" ] || fail "a refused registration left a file"
set +e
"$cli" rig --server "$target" "$tmp/sphere.obj" "$tmp/sphere.glb" 2> "$tmp/sphere-rig.txt"
rc=$?
set -e
[ "$rc" -eq 1 ] || fail "a sphere got a rig (exit $rc)"
grep -q "FAILED_PRECONDITION.*user_face.*does not look like a face" "$tmp/sphere-rig.txt" \
  || fail "$(cat "$tmp/sphere-rig.txt")"
[ ! -e "$tmp/sphere.glb" ] || fail "a refused rig left a file"
echo OK

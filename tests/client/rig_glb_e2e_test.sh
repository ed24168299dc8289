#!/usr/bin/env bash
# Rigs as binary glTF, end to end: `facetune rig FACE OUT.glb` against the
# real facetune-server binary on loopback (the test bundle), and ICT's own
# shapes under ARKit's names, quantized, float and with
# EXT_meshopt_compression; each .glb must pass the Khronos glTF-Validator
# with 0 errors and 0 warnings and load in three.js's GLTFLoader (Node, with
# MeshoptDecoder) with every target named and each weight reproducing its
# shape within 0.01 mm.
#
#   rig_glb_e2e_test.sh FACETUNE FACETUNE_SERVER WRITE_TEST_BUNDLE WRITE_ICT_ARKIT_GLB
set -euo pipefail
cli="$1"
server_bin="$2"
write_bundle="$3"
write_arkit="$4"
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
start_server "$server_bin" "$tmp/models"
for _ in $(seq 1 100); do
  "$cli" models --target "$target" > /dev/null 2>&1 && break
  kill -0 "$pid" 2>/dev/null || fail "the server exited"
  sleep 0.1
done

face="$data/identity/identity003.obj"
"$cli" rig --target "$target" "$face" "$tmp/rig.glb" || fail "rig to .glb"
"$cli" rig --target "$target" "$face" "$tmp/rig-float.glb" --no-quantize \
  -e smile || fail "rig to .glb, float, one class"
"$cli" rig --target "$target" "$face" "$tmp/rig-meshopt.glb" --meshopt \
  || fail "rig to .glb with EXT_meshopt_compression"
"$cli" rig --target "$target" "$face" "$tmp/rig" --bits 0 || fail "rig to OBJ files"
# The validator does not know EXT_meshopt_compression: it checks the rest
# of the file (0 errors, 0 warnings; an info names the extension).
node "$js/validate_glb.mjs" "$tmp/rig.glb" "$tmp/rig-float.glb" "$tmp/rig-meshopt.glb" \
  || fail "glTF-Validator"
node "$js/three_rig.mjs" "$tmp/rig.glb" --names smile,jaw_open \
  --base "$tmp/rig/neutral.obj" --shape "smile=$tmp/rig/smile.obj" \
  --shape "jaw_open=$tmp/rig/jaw_open.obj" || fail "three.js (quantized)"
node "$js/three_rig.mjs" "$tmp/rig-meshopt.glb" --names smile,jaw_open \
  --base "$tmp/rig/neutral.obj" --shape "smile=$tmp/rig/smile.obj" \
  --shape "jaw_open=$tmp/rig/jaw_open.obj" || fail "three.js (meshopt)"
[ "$(stat -c %s "$tmp/rig-meshopt.glb")" -lt "$(stat -c %s "$tmp/rig.glb")" ] \
  || fail "meshopt did not make the rig smaller"
node "$js/three_rig.mjs" "$tmp/rig-float.glb" --names smile \
  --base "$tmp/rig/neutral.obj" --shape "smile=$tmp/rig/smile.obj" \
  || fail "three.js (float)"
set +e
"$cli" rig --target "$target" "$face" "$tmp/arkit.glb" --names arkit 2> "$tmp/err.txt"
rc=$?
set -e
[ "$rc" -ne 0 ] || fail "--names arkit on a 3-class model succeeded"
grep -q "FAILED_PRECONDITION.*53 shapes" "$tmp/err.txt" || fail "no reason: $(cat "$tmp/err.txt")"
[ ! -e "$tmp/arkit.glb" ] || fail "a failed rig left a file"

# The template as .glb: stock glTF loaders get it in template vertex order.
"$cli" models --target "$target" --model ict --template "$tmp/template.glb" > /dev/null ||
  fail "models --template .glb"
"$cli" models --target "$target" --model ict --template "$tmp/template.obj" > /dev/null ||
  fail "models --template .obj"
node "$js/validate_glb.mjs" "$tmp/template.glb" || fail "glTF-Validator (template)"
# The server's template_glb holds the exact template (the test bundle's is
# ICT's neutral), in its vertex order; the Draco template is 15-bit.
node "$js/three_rig.mjs" "$tmp/template.glb" --names "" --base "${FACETUNE_DATA_DIR:?}/neutral.obj" \
  --tolerance-mm 0.0001 || fail "three.js (template, exact)"
node "$js/three_rig.mjs" "$tmp/template.glb" --names "" --base "$tmp/template.obj" \
  --tolerance-mm 0.006 || fail "three.js (template, against the Draco template)"

# ICT's shapes as ARKit's 51: validator, names, shapes, sides.
"$write_arkit" "$tmp/ict-arkit.glb" || fail "write_ict_arkit_glb"
"$write_arkit" "$tmp/ict-arkit-float.glb" --float || fail "write_ict_arkit_glb --float"
"$write_arkit" "$tmp/ict-arkit-meshopt.glb" --meshopt || fail "write_ict_arkit_glb --meshopt"
size=$(stat -c %s "$tmp/ict-arkit.glb")
echo "ICT ARKit rig: $size bytes quantized, $(stat -c %s "$tmp/ict-arkit-float.glb") float," \
  "$(stat -c %s "$tmp/ict-arkit-meshopt.glb") quantized with meshopt"
[ "$size" -le $((4 * 1024 * 1024)) ] || fail "the ARKit rig is $size bytes, over 4 MB"
node "$js/validate_glb.mjs" "$tmp/ict-arkit.glb" "$tmp/ict-arkit-float.glb" \
  "$tmp/ict-arkit-meshopt.glb" || fail "glTF-Validator (ARKit)"
names=$(python3 -c 'print(",".join([
 "eyeBlinkLeft","eyeLookDownLeft","eyeLookInLeft","eyeLookOutLeft","eyeLookUpLeft","eyeSquintLeft","eyeWideLeft",
 "eyeBlinkRight","eyeLookDownRight","eyeLookInRight","eyeLookOutRight","eyeLookUpRight","eyeSquintRight","eyeWideRight",
 "jawForward","jawLeft","jawRight","jawOpen","mouthClose","mouthFunnel","mouthPucker","mouthLeft","mouthRight",
 "mouthSmileLeft","mouthSmileRight","mouthFrownLeft","mouthFrownRight","mouthDimpleLeft","mouthDimpleRight",
 "mouthStretchLeft","mouthStretchRight","mouthRollLower","mouthRollUpper","mouthShrugLower","mouthShrugUpper",
 "mouthPressLeft","mouthPressRight","mouthLowerDownLeft","mouthLowerDownRight","mouthUpperUpLeft","mouthUpperUpRight",
 "browDownLeft","browDownRight","browInnerUp","browOuterUpLeft","browOuterUpRight","cheekPuff",
 "cheekSquintLeft","cheekSquintRight","noseSneerLeft","noseSneerRight"]))')
for f in ict-arkit.glb ict-arkit-float.glb ict-arkit-meshopt.glb; do
  node "$js/three_rig.mjs" "$tmp/$f" --names "$names" --base "$data/neutral.obj" \
    --shape "eyeBlinkLeft=$data/expression/eyeBlink_L.obj" \
    --shape "mouthSmileRight=$data/expression/mouthSmile_R.obj" \
    --shape "jawOpen=$data/expression/jawOpen.obj" \
    --left eyeBlinkLeft --right eyeBlinkRight || fail "three.js ($f)"
  node "$js/three_rig.mjs" "$tmp/$f" --left mouthSmileLeft --right mouthSmileRight \
    --left browDownLeft --right browDownRight > /dev/null || fail "three.js sides ($f)"
done
echo "rig glb e2e: all checks passed"

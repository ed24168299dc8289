#!/usr/bin/env bash
# The rig viewer (client/viewer, served by scripts/view-rig.py) in headless
# Chromium with software GL (SwiftShader), on ICT's ARKit rig: one screenshot
# per state, kept in OUT_DIR. A weight must change the pixels where its shape
# moves and nowhere else: eyeBlinkLeft the image's right upper part (the
# subject's left eye faces the camera), eyeBlinkRight the left, jawOpen the
# lower half; the same state rendered twice is pixel-identical, and the same
# rig with EXT_meshopt_compression (decoded by three.js's MeshoptDecoder in
# the page) renders as the rig without it.
#
#   rig_viewer_test.sh WRITE_ICT_ARKIT_GLB OUT_DIR
set -euo pipefail
write_arkit="$1"
out="$2"
root="$(cd "$(dirname "$0")/../.." && pwd)"
browser=""
for b in chromium chromium-browser; do
  command -v "$b" > /dev/null 2>&1 && { browser="$b"; break; }
done
[ -n "$browser" ] || { echo "FAIL: chromium is not installed (scripts/install-deps.sh installs it)" >&2; exit 1; }
source "$(dirname "$0")/../testing/e2e.sh"
mkdir -p "$out"
"$write_arkit" "$tmp/rig.glb" > /dev/null || fail "write_ict_arkit_glb"
"$write_arkit" "$tmp/rig-meshopt.glb" --meshopt > /dev/null || fail "write_ict_arkit_glb --meshopt"
served_url=""
serve() {  # GLB LOG: serves GLB in the background; sets $served_url
  python3 "$root/scripts/view-rig.py" "$1" --port 0 > "$2" 2>&1 &
  servers+=($!)
  served_url=""
  for _ in $(seq 1 50); do
    served_url=$(grep -o 'http://[^ ]*' "$2" || true)
    [ -n "$served_url" ] && break
    kill -0 "${servers[-1]}" 2>/dev/null || fail "view-rig.py exited: $(cat "$2")"
    sleep 0.1
  done
  [ -n "$served_url" ] || fail "view-rig.py printed no address"
}
servers=()
trap 'kill "${servers[@]}" 2>/dev/null || true; e2e_cleanup' EXIT
serve "$tmp/rig.glb" "$tmp/serve.log"
url=$served_url
serve "$tmp/rig-meshopt.glb" "$tmp/serve-meshopt.log"
meshopt_url=$served_url
shot() {  # NAME WEIGHTS [URL]
  rm -f "$out/$1.png"
  "$browser" --headless=new --no-sandbox --use-angle=swiftshader \
    --enable-unsafe-swiftshader --window-size=320,320 --virtual-time-budget=10000 \
    --screenshot="$out/$1.png" "${3:-$url}?ui=0&weights=$2" > "$tmp/$1.log" 2>&1 ||
    fail "chromium ($1): $(tail -3 "$tmp/$1.log")"
  [ -s "$out/$1.png" ] || fail "no screenshot for $1"
}
shot base ""
shot base-again ""
shot eyeBlinkLeft "eyeBlinkLeft:1"
shot eyeBlinkRight "eyeBlinkRight:1"
shot jawOpen "jawOpen:1"
shot jawOpen-meshopt "jawOpen:1" "$meshopt_url"
"$browser" --headless=new --no-sandbox --use-angle=swiftshader --enable-unsafe-swiftshader \
  --window-size=800,600 --virtual-time-budget=10000 --screenshot="$out/sliders.png" \
  "${url}?weights=jawOpen:0.6,mouthSmileLeft:1,mouthSmileRight:1,eyeBlinkLeft:1" \
  > "$tmp/sliders.log" 2>&1 || fail "chromium (sliders)"
for s in base-again eyeBlinkLeft eyeBlinkRight jawOpen; do
  python3 "$root/tests/testing/png_diff.py" "$out/base.png" "$out/$s.png" > "$tmp/$s.json"
  echo "$s vs base: $(cat "$tmp/$s.json")"
done
python3 "$root/tests/testing/png_diff.py" "$out/jawOpen.png" "$out/jawOpen-meshopt.png" \
  > "$tmp/meshopt.json"
echo "jawOpen with meshopt vs without: $(cat "$tmp/meshopt.json")"
python3 -c 'import json,sys; d=json.load(open(sys.argv[1])); assert d["changed"] <= 20, d' \
  "$tmp/meshopt.json" || fail "the meshopt rig renders differently"
python3 - "$tmp" <<'PY' || fail "the pixels a weight changes"
import json, sys
d = {s: json.load(open(f"{sys.argv[1]}/{s}.json"))
     for s in ("base-again", "eyeBlinkLeft", "eyeBlinkRight", "jawOpen")}
assert d["base-again"]["changed"] == 0, "the same state rendered twice differs"
for name, side in (("eyeBlinkLeft", 1), ("eyeBlinkRight", -1)):
    r = d[name]
    assert r["changed"] >= 100, (name, "changes too few pixels", r)
    assert (r["centroid"][0] - 0.5) * side > 0.05, (name, "not on its side", r)
    assert sum(r["rows"][5:]) == 0, (name, "changes the lower half", r)
    assert sum(r["rows"][:4]) >= 0.9 * r["changed"], (name, "not at the eyes", r)
j = d["jawOpen"]
assert j["changed"] >= 1000 and j["centroid"][1] > 0.55, ("jawOpen", j)
assert sum(j["rows"][:3]) <= 0.05 * j["changed"], ("jawOpen moves the eyes", j)
print("pixels: every weight changes its own region only")
PY
echo "rig viewer: all checks passed (screenshots in $out)"

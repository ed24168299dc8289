#!/usr/bin/env bash
# facetune convert and render, end to end: every format pair on the ICT
# template, a rendered sheet, exit codes and messages on bad input.
set -euo pipefail
bin="$1"
data="${FACETUNE_DATA_DIR:?}"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

"$bin" --help | grep -q convert || fail "--help does not list convert"
"$bin" convert --help | grep -q -- "--bits" || fail "convert --help lacks --bits"

for ext in obj ply off stl drc; do
  "$bin" convert --quiet "$data/neutral.obj" "$tmp/a.$ext" || fail "to $ext"
  [ -s "$tmp/a.$ext" ] || fail "empty $ext"
  "$bin" convert "$tmp/a.$ext" "$tmp/b-$ext.obj" | grep -q "6706 vertices, 13120 triangles" \
    || fail "read back $ext"
done
# Exact formats reproduce the OBJ byte for byte.
cmp "$tmp/b-ply.obj" "$tmp/b-off.obj" || fail "ply and off disagree"
"$bin" convert --quiet "$data/neutral.obj" "$tmp/ref.obj"
cmp "$tmp/ref.obj" "$tmp/b-ply.obj" || fail "ply round trip not exact"
# --bits changes the Draco size.
"$bin" convert --quiet --bits 11 "$data/neutral.obj" "$tmp/small.drc"
[ "$(stat -c %s "$tmp/small.drc")" -lt "$(stat -c %s "$tmp/a.drc")" ] || fail "--bits ignored"

# Bad input: non-zero exit and a message naming the problem.
expect_error() {  # expect_error PATTERN ARGS...
  local pattern="$1"; shift
  if out=$("$bin" convert "$@" 2>&1); then fail "succeeded: $*"; fi
  echo "$out" | grep -q "$pattern" || fail "message for '$*' lacks '$pattern': $out"
}
expect_error "no such file" "$tmp/missing.obj" "$tmp/x.ply"
expect_error "unsupported mesh file extension" "$data/neutral.obj" "$tmp/x.fbx"
printf 'v 0 0 0\nv 1 0 0\nf 1 2 3\n' > "$tmp/bad.obj"
expect_error "outside \[0, 2)" "$tmp/bad.obj" "$tmp/x.ply"
head -c 5000 "$tmp/a.drc" > "$tmp/trunc.drc"
expect_error "may be truncated" "$tmp/trunc.drc" "$tmp/x.obj"
: > "$tmp/empty.ply"
expect_error "is empty" "$tmp/empty.ply" "$tmp/x.obj"
if "$bin" convert --bits 40 "$data/neutral.obj" "$tmp/x.drc" 2>/dev/null; then
  fail "--bits 40 accepted"
fi

# render: a labelled PNG sheet; --reference colours by distance (colour bar).
"$bin" --help | grep -q render || fail "--help does not list render"
out=$("$bin" render "$data/neutral.obj" "$data/expression/jawOpen.obj" "$tmp/a.drc" \
  -o "$tmp/sheet.png" --size 64 --labels n,jaw,drc --reference "$data/neutral.obj")
echo "$out" | grep -q "3 meshes, .* coloured by distance" || fail "render summary: $out"
head -c 8 "$tmp/sheet.png" | od -An -c | grep -q "P   N   G" || fail "render: not a PNG"
if out=$("$bin" render "$tmp/bad.obj" -o "$tmp/x.png" 2>&1); then fail "render bad.obj succeeded"; fi
echo "$out" | grep -q "bad.obj" || fail "render error does not name the file: $out"
if "$bin" render "$data/neutral.obj" -o "$tmp/x.jpg" 2>/dev/null; then fail "render to .jpg accepted"; fi
echo "convert e2e: all checks passed"

#!/usr/bin/env bash
# The main job, as far as it goes today (the service issue #5 turns it into
# the full transfer demo): builds facetune, generates the ict-coupled
# benchmark, scores the transfer baselines on its held-out subjects, renders
# the pictures, and round-trips faces through every mesh format and the
# Draco wire codec. Everything lands in one folder.
#
#   bash scripts/demo.sh [OUT_DIR]     # default: out/demo
#   SUBJECTS=330 bash scripts/demo.sh  # the full benchmark (default 100)
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
out="$(mkdir -p "${1:-$root/out/demo}" && cd "${1:-$root/out/demo}" && pwd)"
data="$(cd "${FACETUNE_DATA_DIR:-$root/../shared/data/ict-face}" && pwd)"
subjects="${SUBJECTS:-100}"
cd "$root"
bash scripts/install-deps.sh
cmake --preset release -DFACETUNE_DATA_DIR="$data" >/dev/null
cmake --build --preset release --target facetune facetune-train
bin="$root/build/release/client/facetune"
train="$root/build/release/trainer/facetune-train"
report="$out/report.txt"
{
  echo "facetune demo, $(date -u +%FT%TZ)"
  echo "== ict-coupled benchmark: $subjects subjects x 20 expressions"
  "$train" synth --ict "$data" --out "$out/ict-coupled" --subjects "$subjects" \
    --contact-sheet "$out/contact_sheet.png"
  echo "== baselines on the held-out subjects"
  "$train" eval-baselines --data "$out/ict-coupled" --report "$out/baselines"
  echo "== mesh formats and the Draco wire codec"
  mkdir -p "$out/meshes"
  for src in neutral expression/jawOpen expression/mouthSmile_L; do
    name=$(basename "$src")
    for ext in ply off stl drc; do
      "$bin" convert "$data/$src.obj" "$out/meshes/$name.$ext"
    done
    "$bin" convert --method positions "$data/$src.obj" "$out/meshes/$name.wire.drc"
    "$bin" convert "$out/meshes/$name.drc" "$out/meshes/$name.from-drc.obj"
  done
} 2>&1 | tee "$report"
echo "wrote $out: report.txt, contact_sheet.png, baselines/{report.md,error_maps.png}, meshes/"

#!/usr/bin/env bash
# The main job, for now (issue #5 completes it with the service): builds
# facetune, then round-trips ICT faces through every mesh format and the Draco
# wire codec, and writes the results and a short report to one folder.
#
#   bash scripts/demo.sh [OUT_DIR]     # default: out/demo
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
out="${1:-$root/out/demo}"
data="${FACETUNE_DATA_DIR:-$root/../shared/data/ict-face}"
cd "$root"
bash scripts/install-deps.sh
cmake --preset release -DFACETUNE_DATA_DIR="$data" >/dev/null
cmake --build --preset release --target facetune
bin="$root/build/release/client/facetune"
mkdir -p "$out"
report="$out/report.txt"
{
  echo "facetune mesh round trip, $(date -u +%FT%TZ)"
  echo "input: $data"
  for src in neutral expression/jawOpen expression/mouthSmile_L; do
    name=$(basename "$src")
    for ext in ply off stl drc; do
      "$bin" convert "$data/$src.obj" "$out/$name.$ext"
    done
    "$bin" convert "$out/$name.drc" "$out/$name.from-drc.obj"
  done
} | tee "$report"
echo "wrote $out (report: $report)"

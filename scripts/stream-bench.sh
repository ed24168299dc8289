#!/usr/bin/env bash
# The Retarget stream's performance targets (docs/benchmarks.md "Streams"),
# each a facetune-loadgen run that starts facetune-server (one intra-op
# thread per worker, two workers) on loopback, on the shipped models:
#   1. mesh frames, 4 streams at 60 fps from random phases, smoothing off:
#      per-frame latency percentiles, frames lost and reordered;
#   2. mesh frames, one stream as fast as flow control allows: frames/s;
#   3. ARKit weight frames (ict-arkit), one stream at full speed: frames/s;
#   4. the baseline in the same run: the same frame as unary Transfer calls
#      (the avatar and the change in every request), one at a time.
# Each frame is the performer's face (ICT's jawOpen and the avatar's own
# face, alternating) as a change from ICT's neutral.
#
#   bash scripts/stream-bench.sh [OUT_DIR] [ROUNDS]    # out/streams, 3
#
# Run it on a quiet machine: nothing else should be running.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-out/streams}
rounds=${2:-3}
build=${BUILD_DIR:-build/release}
data=${FACETUNE_DATA_DIR:-../shared/data/ict-face}
mkdir -p "$out"
export OMP_WAIT_POLICY=PASSIVE
common=(--server-binary "$build/server/facetune-server" --model-repository models
  --threads 1 --duration 10 --warmup 2 --rounds "$rounds"
  --content "$data/identity/identity003.obj")
mesh=(--style-mesh "$data/expression/jawOpen.obj" --style-neutral "$data/neutral.obj")
"$build/bench/facetune-loadgen" "${common[@]}" "${mesh[@]}" --model ict-coupled \
  --streams 4 --fps 60 --json "$out/mesh-4x60.json" | tee "$out/mesh-4x60.txt"
"$build/bench/facetune-loadgen" "${common[@]}" "${mesh[@]}" --model ict-coupled \
  --streams 1 --fps 0 --json "$out/mesh-full.json" | tee "$out/mesh-full.txt"
"$build/bench/facetune-loadgen" "${common[@]}" --model ict-arkit --frames weights \
  --streams 1 --fps 0 --json "$out/weights-full.json" | tee "$out/weights-full.txt"
"$build/bench/facetune-loadgen" "${common[@]}" "${mesh[@]}" --model ict-coupled \
  --concurrency 1 --no-model-baseline --json "$out/unary-c1.json" | tee "$out/unary-c1.txt"

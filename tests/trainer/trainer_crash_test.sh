#!/usr/bin/env bash
# facetune-train is crash-safe: a run SIGKILLed at seeded points (inside a
# step, halfway through a checkpoint's temporary file, after a train.csv row
# before its checkpoint, at a random time, halfway through the bundle's
# temporary file) and resumed with --resume after each kill ends with the
# same train.csv as an uninterrupted run (each step once, in order, the same
# losses), a bundle that loads and scores the same, and no temporary files;
# stale temporaries are removed on start, a truncated or damaged checkpoint
# is refused with a message, and a second trainer cannot share the directory.
# The write windows are hit with the trainer's documented test hook
# FACETUNE_TRAIN_CRASH_AT (trainer/run_files.h).
set -euo pipefail
bin="$1"
data="${FACETUNE_DATA_DIR:?}"
command -v flock > /dev/null || { echo "FAIL: flock (util-linux) missing" >&2; exit 1; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
start=$SECONDS

"$bin" synth --ict "$data" --out "$tmp/set" --subjects 8 --triplets 1 \
  --test-fraction 0.25 > /dev/null
# 24 steps, a row every 5 (smoke), a checkpoint every 4: most checkpoints fall
# inside a logging window, which the checkpoint must carry over.
train=("$bin" train --data "$tmp/set" --preset smoke --steps 24 --checkpoint-every 4
       --seed 7 --test-fraction 0.25 --eval-triplets 1 --threads 2)
"${train[@]}" --out "$tmp/ref" > "$tmp/ref.log" || { cat "$tmp/ref.log"; fail "reference run"; }

run="$tmp/run"
log="$tmp/run.log"
# One --resume run that the hook (or a timer) kills: exit status 137.
killed_at() {
  local spec="$1"
  echo "--- kill at $spec" >> "$log"
  set +e
  FACETUNE_TRAIN_CRASH_AT="$spec" "${train[@]}" --out "$run" --resume >> "$log" 2>&1
  local rc=$?
  set -e
  [ "$rc" -eq 137 ] || { cat "$log"; fail "run to be killed at $spec exited $rc, not 137 (SIGKILL)"; }
}
temporaries() { find "$run" -maxdepth 1 -name '.*.tmp-*' | wc -l; }
# The log of the run started at marker $1 (to the next marker).
section() { awk -v m="--- $1" '$0 == m { on = 1; next } /^--- / { on = 0 } on' "$log"; }

RANDOM=${FACETUNE_CRASH_SEED:-20261222}  # random kill points, the same on every run
k1=$((RANDOM % 4 + 1))   # inside step 1..4: before the first checkpoint
k2=$((RANDOM % 2 + 1))   # its 1st or 2nd checkpoint
k3=$((RANDOM % 2 + 1))   # its 1st or 2nd logged row
k4=$((RANDOM % 3 + 1))   # the 1st..3rd step after resuming (at most step 11)
t5=$((RANDOM % 6 + 2))   # tenths of a second after training began
echo "kill points: step $k1, checkpoint $k2, log $k3, step $k4, ${t5}/10 s, bundle"

killed_at "step:$k1"
[ ! -e "$run/checkpoint.pt" ] || fail "checkpoint before step 4"

killed_at "checkpoint:$k2"
[ "$(temporaries)" -eq 1 ] || fail "no half-written checkpoint temporary after the kill"
tmpfile=$(find "$run" -maxdepth 1 -name '.checkpoint.tmp-*.pt')
[ -n "$tmpfile" ] || fail "temporary name: $(ls -a "$run")"

killed_at "log:$k3"
section "kill at log:$k3" | grep -qF "removed $tmpfile (a temporary of a killed run)" \
  || fail "stale temporary not logged"
[ ! -e "$tmpfile" ] || fail "stale temporary $tmpfile left"

# The last kill came after a row and before its checkpoint (rows 5, 10, 15,
# 20 are never checkpoint steps): this run must drop that row.
killed_at "step:$k4"
section "kill at step:$k4" | grep -q "train.csv: dropped 1 line(s) written after the checkpoint" \
  || fail "the row past the checkpoint was not dropped"

# A kill at a random time once training has begun (a step, a write, or,
# if the run was fast, after it finished).
echo "--- kill after ${t5}/10 s of training" >> "$log"
"${train[@]}" --out "$run" --resume > "$tmp/timed.log" 2>&1 &
pid=$!
for _ in $(seq 1 600); do
  grep -q "^resumed at step" "$tmp/timed.log" && break
  kill -0 "$pid" 2> /dev/null || break
  sleep 0.05
done
sleep "0.$t5"
kill -KILL "$pid" 2> /dev/null || true
wait "$pid" || true
cat "$tmp/timed.log" >> "$log"

# Halfway through the bundle's temporary file: model.ftb is absent, or the
# whole one of before (if the timed run got that far), never a torn one.
[ -e "$run/model.ftb" ] && cp "$run/model.ftb" "$tmp/before.ftb"
killed_at "bundle:1"
if [ -e "$tmp/before.ftb" ]; then
  cmp -s "$tmp/before.ftb" "$run/model.ftb" || fail "model.ftb changed by a torn write"
else
  [ ! -e "$run/model.ftb" ] || fail "model.ftb before the bundle was written whole"
fi
[ -n "$(find "$run" -maxdepth 1 -name '.model.tmp-*.ftb')" ] || fail "no half-written bundle temporary"

echo "--- final" >> "$log"
"${train[@]}" --out "$run" --resume >> "$log" 2>&1 || { cat "$log"; fail "final resume"; }
grep -q "resumed at step 24" "$log" || fail "final run did not resume at step 24"
[ "$(temporaries)" -eq 0 ] || fail "temporaries left: $(ls -a "$run")"

# train.csv: the same steps, each once, in order, and the same losses. The
# trainer is deterministic for a fixed seed and thread count and a
# checkpoint restores everything a step reads (weights, both Adam states,
# the sampler's and libtorch's RNG, the unfinished logging window), so the
# rows match exactly, column 11 (samples/s, a timing) aside.
cut -d, -f1 "$tmp/ref/train.csv" > "$tmp/ref.steps"
cut -d, -f1 "$run/train.csv" > "$tmp/run.steps"
diff "$tmp/ref.steps" "$tmp/run.steps" || fail "train.csv steps differ from the reference"
[ "$(sed -n '$p' "$tmp/run.steps")" = 24 ] || fail "last step is not 24"
cut -d, -f1-10,12- "$tmp/ref/train.csv" > "$tmp/ref.losses"
cut -d, -f1-10,12- "$run/train.csv" > "$tmp/run.losses"
diff "$tmp/ref.losses" "$tmp/run.losses" || fail "the resumed loss curve differs from the reference"

# The bundle loads and scores as the reference's.
score() {
  "$bin" eval --model "$1" --data "$tmp/set" --report "$2" --test-fraction 0.25 \
    --triplets 1 --threads 2 | sed -n 's/^E_transfer \([0-9.]*\) mm.*/\1/p'
}
ref_score=$(score "$tmp/ref/model.ftb" "$tmp/eval-ref")
run_score=$(score "$run/model.ftb" "$tmp/eval-run")
[ -n "$run_score" ] && [ "$run_score" = "$ref_score" ] \
  || fail "resumed bundle E_transfer $run_score != reference $ref_score"

# Damaged checkpoints are refused, with a message, never read.
mkdir "$tmp/bad"
size=$(stat -c %s "$run/checkpoint.pt")
head -c $((size / 2)) "$run/checkpoint.pt" > "$tmp/bad/checkpoint.pt"
if msg=$("${train[@]}" --out "$tmp/bad" --resume 2>&1); then fail "truncated checkpoint accepted"; fi
echo "$msg" | grep -q "cannot load checkpoint .*truncated" || fail "truncated checkpoint: $msg"
cp "$run/checkpoint.pt" "$tmp/bad/checkpoint.pt"
printf '\xff\xff\xff\xff' | dd of="$tmp/bad/checkpoint.pt" bs=1 seek=$((size / 2)) conv=notrunc 2> /dev/null
if msg=$("${train[@]}" --out "$tmp/bad" --resume 2>&1); then fail "damaged checkpoint accepted"; fi
echo "$msg" | grep -q "checksum mismatch" || fail "damaged checkpoint: $msg"

# Two trainers never share a directory (nor clean up each other's files).
if msg=$(flock "$run/.train.lock" "${train[@]}" --out "$run" --resume 2>&1); then
  fail "second trainer on a locked directory"
fi
echo "$msg" | grep -q "another facetune-train is writing" || fail "lock: $msg"

echo "trainer crash test: all checks passed in $((SECONDS - start)) s"

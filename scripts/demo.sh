#!/usr/bin/env bash
# The main job, end to end (issue #5), into one folder:
#   1. installs the Debian packages (scripts/install-deps.sh);
#   2. builds facetune, facetune-train and facetune-server (release preset);
#   3. generates the ict-coupled benchmark (kept when it is already there
#      with the same subject count), renders its contact sheet and scores
#      offset copy and deformation transfer on its held-out subjects;
#   4. serves the shipped model (models/ict-coupled/1, the default preset
#      trained under the evaluation protocol; models/ict-coupled/MODEL_CARD.md),
#      or $FACETUNE_BUNDLE; with DEMO_TRAIN=1 (or DEMO_QUICK=1) it trains
#      FaceTuneGAN with the quick preset (~13 min on 2 cores) instead, reusing
#      <out>/model/model.ftb from a previous run of the same settings (an
#      interrupted training resumes from its checkpoint);
#   5. lays out a model repository <out>/models/ict-coupled/1/model.ftb and
#      starts facetune-server on a free loopback port (stopped on exit);
#   6. generates held-out faces (new identities, another generator seed:
#      in no training set made with the default seed) and, with the facetune
#      CLI: lists the model, runs a batch job transferring expressions onto
#      them (by class, and one copied from another face's expression), and
#      builds a blendshape rig for one of them, as OBJ files and as one
#      binary glTF (rig.glb, docs/gltf-rigs.md); with the shipped ARKit model
#      (models/ict-arkit) also its ARKit rig as arkit-rig.glb (51 ARKit-named
#      morph targets) and pictures of ten of its shapes;
#   7. renders PNGs of the inputs, outputs and ground truth (facetune render),
#      scores the outputs against the generator's ground truth, scrapes the
#      server's /metrics, round-trips faces through the mesh formats and the
#      Draco codec, and writes report.md.
#
#   bash scripts/demo.sh [OUT_DIR]        # default: out/demo
#   SUBJECTS=330 bash scripts/demo.sh     # the full benchmark (default 100)
#   DEMO_QUICK=1 bash scripts/demo.sh     # fast functional run: 20 subjects,
#                                         # smoke preset, out/demo-quick
#   FACETUNE_BUNDLE=path/model.ftb bash scripts/demo.sh   # another bundle
#   DEMO_TRAIN=1 bash scripts/demo.sh     # train a quick-preset bundle
#
# Environment: SUBJECTS, PRESET (quick; smoke|quick|default), DEMO_QUICK, DEMO_TRAIN,
# FACETUNE_BUNDLE, BUILD_DIR (build/release), JOBS (build jobs, 2), THREADS
# (training and server threads, 2), FACETUNE_DATA_DIR (../shared/data/ict-face),
# EXPRESSIONS (classes for the batch, comma-separated), HELDOUT (held-out faces,
# 4), DEMO_ARKIT (0: leave out the ARKit model), FACETUNE_SKIP_APT_UPDATE
# (passed to install-deps.sh).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"

quick="${DEMO_QUICK:-}"
if [[ -n "$quick" ]]; then
  subjects="${SUBJECTS:-20}"
  preset="${PRESET:-smoke}"
  default_out="$root/out/demo-quick"
else
  subjects="${SUBJECTS:-100}"
  preset="${PRESET:-quick}"
  default_out="$root/out/demo"
fi
out_arg="${1:-$default_out}"
mkdir -p "$out_arg"
out="$(cd "$out_arg" && pwd)"
data_arg="${FACETUNE_DATA_DIR:-$root/../shared/data/ict-face}"
if [[ ! -f "$data_arg/neutral.obj" ]]; then
  echo "demo: ICT face data not found at $data_arg (set FACETUNE_DATA_DIR)" >&2
  exit 1
fi
data="$(cd "$data_arg" && pwd)"
build="${BUILD_DIR:-$root/build/release}"
[[ "$build" = /* ]] || build="$root/$build"
jobs="${JOBS:-2}"
threads="${THREADS:-2}"
heldout_n="${HELDOUT:-4}"
expressions="${EXPRESSIONS:-smile,mouth_stretch,jaw_left,anger,lip_puckerer}"
bundle_env="${FACETUNE_BUNDLE:-}"
shipped="$root/models/ict-coupled/1/model.ftb"
if [[ -z "$bundle_env" && -z "${DEMO_TRAIN:-}" && -z "$quick" && -f "$shipped" ]]; then
  bundle_env="$shipped"
fi
model_name=ict-coupled
# The shipped ARKit model (models/ict-arkit): served beside the main model for
# the ARKit rig of step 6 (DEMO_ARKIT=0 leaves it out).
arkit_shipped="$root/models/ict-arkit/1/model.ftb"
arkit=""
if [[ "${DEMO_ARKIT:-1}" != 0 && -f "$arkit_shipped" ]]; then arkit=ict-arkit; fi
heldout_seed=1001
py=/usr/bin/python3
[[ -x "$py" ]] || py=python3

log="$out/demo.log"
steps="$out/steps.tsv"
: >"$steps"
exec > >(tee "$log") 2>&1

demo_start=$(date +%s)
current=""
step_start=0
# step NAME: starts timing a step (and closes the previous one).
step() {
  end_step
  current="$1"
  step_start=$(date +%s)
  echo
  echo "== [$(date -u +%H:%M:%S), +$((step_start - demo_start)) s] $current"
}
# end_step [NOTE]: records the running step's duration in steps.tsv.
end_step() {
  if [[ -n "$current" ]]; then
    printf '%s\t%s\t%s\n' "$current" "$(($(date +%s) - step_start))" "${1:-}" >>"$steps"
  fi
  current=""
}
die() {
  echo "demo: FAIL: $*" >&2
  exit 1
}

# A failing command ends the demo (set -e); say which step it was.
trap 'echo "demo: FAIL: step \"${current:-setup}\" failed (exit $?); log: $log" >&2' ERR

server_pid=""
cleanup() {
  if [[ -n "$server_pid" ]] && kill -0 "$server_pid" 2>/dev/null; then
    kill -TERM "$server_pid" 2>/dev/null || true
    wait "$server_pid" 2>/dev/null || true
  fi
}
trap cleanup EXIT

echo "facetune demo, $(date -u +%FT%TZ): $subjects subjects, preset $preset, out $out"
echo "commit $(git -C "$root" rev-parse --short HEAD 2>/dev/null || echo unknown), $(nproc) CPUs, build dir $build"

# --- 1. dependencies ----------------------------------------------------------
step "install dependencies (scripts/install-deps.sh)"
bash scripts/install-deps.sh

# --- 2. build -------------------------------------------------------------------
step "build (release preset, -j$jobs)"
cmake --preset release -B "$build" -DFACETUNE_DATA_DIR="$data" >/dev/null
cmake --build "$build" -j "$jobs" --target facetune facetune-train facetune-server
cli="$build/client/facetune"
train="$build/trainer/facetune-train"
server="$build/server/facetune-server"

# --- 3. data, baselines ---------------------------------------------------------
dataset="$out/ict-coupled"
have_subjects=$("$py" -c 'import json,sys; print(len(json.load(open(sys.argv[1]))["subjects"]))' \
  "$dataset/metadata.json" 2>/dev/null || echo 0)
step "ict-coupled benchmark: $subjects subjects x 20 expressions"
if [[ "$have_subjects" == "$subjects" && -f "$dataset/benchmark.json" ]]; then
  echo "kept: $dataset already has $subjects subjects (delete it to regenerate)"
  end_step "kept from a previous run"
else
  rm -rf "$dataset" "$out/baselines"
  "$train" synth --ict "$data" --out "$dataset" --subjects "$subjects" \
    --threads "$threads" --contact-sheet "$out/contact_sheet.png"
fi

step "baselines (offset copy, deformation transfer) on the held-out subjects"
if [[ -f "$out/baselines/report.md" ]]; then
  echo "kept: $out/baselines/report.md"
  end_step "kept from a previous run"
else
  "$train" eval-baselines --data "$dataset" --report "$out/baselines" --threads "$threads"
fi

# --- 4. the model -----------------------------------------------------------------
model_dir="$out/model"
stamp="subjects=$subjects preset=$preset"
if [[ -n "$bundle_env" ]]; then
  step "model: the given bundle"
  [[ -f "$bundle_env" ]] || die "FACETUNE_BUNDLE=$bundle_env: no such file"
  bundle="$(cd "$(dirname "$bundle_env")" && pwd)/$(basename "$bundle_env")"
  if [[ "$bundle_env" == "$shipped" ]]; then
    bundle_source="the shipped model (models/ict-coupled/1, models/ict-coupled/MODEL_CARD.md)"
  else
    bundle_source="FACETUNE_BUNDLE=$bundle_env"
  fi
  echo "using $bundle (no training)"
  end_step "FACETUNE_BUNDLE"
else
  if [[ -d "$model_dir" && "$(cat "$model_dir/demo-stamp" 2>/dev/null)" != "$stamp" ]]; then
    echo "demo: $model_dir was made with other settings ($(cat "$model_dir/demo-stamp" 2>/dev/null || echo unknown)); training anew"
    rm -rf "$model_dir"
  fi
  bundle="$model_dir/model.ftb"
  if [[ -f "$bundle" ]]; then
    step "model: reusing $bundle"
    echo "reused from a previous run ($stamp); delete $model_dir to retrain"
    bundle_source="reused $model_dir/model.ftb (previous run, $stamp)"
    end_step "reused"
  else
    resume=()
    if [[ -f "$model_dir/checkpoint.pt" ]]; then resume=(--resume); fi
    step "train FaceTuneGAN, preset $preset ($threads threads${resume:+, resuming})"
    mkdir -p "$model_dir"
    echo "$stamp" >"$model_dir/demo-stamp"
    eval_triplets=50
    [[ -z "$quick" ]] || eval_triplets=10
    # facetune-train prints a progress line per logging interval (step,
    # losses, held-out probe, rate, ETA); the full log is model/train.log.
    "$train" train --data "$dataset" --out "$model_dir" --preset "$preset" \
      --threads "$threads" --eval-triplets "$eval_triplets" --name "$model_name" \
      "${resume[@]}" 2>&1 | tee "$model_dir/train.log"
    [[ -f "$bundle" ]] || die "training wrote no $bundle"
    bundle_source="trained by this run"
  fi
fi

# --- 5. the server ----------------------------------------------------------------
step "model repository and facetune-server"
repo="$out/models"
rm -rf "$repo"
mkdir -p "$repo/$model_name/1"
cp "$bundle" "$repo/$model_name/1/model.ftb"
if [[ -n "$arkit" ]]; then
  mkdir -p "$repo/$arkit/1"
  cp "$arkit_shipped" "$repo/$arkit/1/model.ftb"
fi
free_port() {
  "$py" -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'
}
port=$(free_port)
metrics_port=$(free_port)
[[ "$metrics_port" != "$port" ]] || metrics_port=$(free_port)
"$server" --host 127.0.0.1 --port "$port" --health-port 0 --metrics-port "$metrics_port" \
  --model-repository "$repo" --threads "$threads" --reload-seconds 0 \
  >"$out/server.log" 2>&1 &
server_pid=$!
target="127.0.0.1:$port"
conn=(--server "$target" --model "$model_name")
echo "facetune-server pid $server_pid on $target (metrics :$metrics_port), log $out/server.log"
# Ready when ListModels lists the model (the CLI retries UNAVAILABLE).
ready=""
for _ in $(seq 1 120); do
  kill -0 "$server_pid" 2>/dev/null || {
    tail -20 "$out/server.log" >&2
    die "facetune-server exited (log above)"
  }
  if "$cli" models --server "$target" --retries 0 --deadline 2 2>/dev/null | grep -q "$model_name"; then
    ready=1
    break
  fi
  sleep 0.5
done
[[ -n "$ready" ]] || {
  tail -20 "$out/server.log" >&2
  die "facetune-server did not load $model_name within 60 s"
}
echo "ready after $(($(date +%s) - step_start)) s"
"$cli" models "${conn[@]:0:2}"
"$cli" models "${conn[@]}" --json >"$out/model.json"

# --- 6. held-out faces, transfer batch, rig -----------------------------------------
step "held-out faces: $heldout_n new identities (synth --seed $heldout_seed)"
heldout="$out/heldout"
rm -rf "$heldout"
"$train" synth --ict "$data" --out "$heldout" --subjects "$heldout_n" --seed "$heldout_seed" \
  --threads "$threads" --test-fraction 0.5 --triplets 5

step "facetune batch transfer: ${expressions//,/, } and a copied expression onto $heldout_n faces"
faces=()
for d in "$heldout"/subject_*/; do
  d="${d%/}"
  faces+=("${d##*/}")
done
((${#faces[@]} >= 2)) || die "expected at least 2 held-out faces in $heldout"
# Check the classes against the model before queueing jobs.
"$py" - "$out/model.json" "$expressions" <<'EOF'
import json, sys
have = json.load(open(sys.argv[1]))["expressions"]
bad = [e for e in sys.argv[2].split(",") if e not in have]
if bad:
    sys.exit(f"demo: EXPRESSIONS {bad} are not classes of the model: {', '.join(have)}")
EOF
jobs_csv="$out/transfer/jobs.csv"
mkdir -p "$out/transfer"
{
  echo "input,output,expression,style_mesh,style_neutral"
  for i in "${!faces[@]}"; do
    f="${faces[$i]}"
    IFS=, read -ra classes <<<"$expressions"
    for e in "${classes[@]}"; do
      echo "../heldout/$f/models_reg/1_neutral.obj,$f/$e.obj,$e,,"
    done
    # The next face's grin, copied by example (Transfer with a style mesh).
    g="${faces[$(((i + 1) % ${#faces[@]}))]}"
    echo "../heldout/$f/models_reg/1_neutral.obj,$f/grin_from_$g.obj,,../heldout/$g/models_reg/16_grin.obj,"
    # ... and as the change from that face's own neutral (Style.change).
    echo "../heldout/$f/models_reg/1_neutral.obj,$f/grin_change_from_$g.obj,,../heldout/$g/models_reg/16_grin.obj,../heldout/$g/models_reg/1_neutral.obj"
  done
} >"$jobs_csv"
"$cli" batch transfer "${conn[@]}" --jobs "$jobs_csv" -c 2 --progress lines |
  tee "$out/transfer/summary.txt"

step "facetune rig: every class for ${faces[0]}"
"$cli" rig "${conn[@]}" "$heldout/${faces[0]}/models_reg/1_neutral.obj" "$out/rig"
"$cli" rig "${conn[@]}" "$heldout/${faces[0]}/models_reg/1_neutral.obj" "$out/rig.glb"
arkit_shapes=eyeBlink_L,eyeBlink_R,jawOpen,mouthSmile_L,mouthFunnel,browInnerUp_L,browDown_R,cheekPuff_L,mouthLeft,noseSneer_L
if [[ -n "$arkit" ]]; then
  step "ARKit rig (models/$arkit): ${faces[0]} as .glb with ARKit's 51 names"
  "$cli" rig --server "$target" --model "$arkit" "$heldout/${faces[0]}/models_reg/1_neutral.obj" \
    "$out/arkit-rig.glb" --names arkit
  "$cli" rig --server "$target" --model "$arkit" "$heldout/${faces[0]}/models_reg/1_neutral.obj" \
    "$out/arkit-rig" -e "neutral,$arkit_shapes"
  node_validator="$root/tests/js/validate_glb.mjs"
  if command -v node >/dev/null && [[ -d "$root/tests/js/node_modules/gltf-validator" ]]; then
    node "$node_validator" "$out/arkit-rig.glb" | tee "$out/arkit-rig.validator.txt"
  fi
fi

# --- 7. renders, scores, metrics, mesh formats, report ------------------------------------
step "renders (facetune render)"
mkdir -p "$out/renders"
neutrals=()
for f in "${faces[@]}"; do neutrals+=("$heldout/$f/models_reg/1_neutral.obj"); done
"$cli" render "${neutrals[@]}" -o "$out/renders/inputs.png" --labels "$(IFS=,; echo "${faces[*]}")"
IFS=, read -ra classes <<<"$expressions"
for f in "${faces[@]}"; do
  files=() labels=()
  for e in "${classes[@]}"; do
    files+=("$out/transfer/$f/$e.obj")
    labels+=("$e")
  done
  for e in "${classes[@]}"; do
    truth=("$heldout/$f/models_reg/"[0-9]*"_$e.obj")
    [[ -f "${truth[0]}" ]] || die "no ground truth for $e in $heldout/$f/models_reg"
    files+=("${truth[0]}")
    labels+=("truth")
  done
  "$cli" render "${files[@]}" -o "$out/renders/transfer_$f.png" --columns "${#classes[@]}" \
    --labels "$(IFS=,; echo "${labels[*]}")" --reference "$heldout/$f/models_reg/1_neutral.obj"
done
g="${faces[1]}"
"$cli" render "$heldout/$g/models_reg/16_grin.obj" "$heldout/${faces[0]}/models_reg/1_neutral.obj" \
  "$out/transfer/${faces[0]}/grin_from_$g.obj" "$heldout/${faces[0]}/models_reg/16_grin.obj" \
  -o "$out/renders/copied_grin.png" --labels "style $g,content ${faces[0]},output,truth" \
  --reference "$heldout/${faces[0]}/models_reg/1_neutral.obj"
mapfile -t rig_files < <("$py" -c 'import json,sys; [print(s["file"]) for s in json.load(open(sys.argv[1]))["shapes"]]' "$out/rig/rig.json")
rig_paths=()
rig_labels=()
for r in "${rig_files[@]}"; do
  rig_paths+=("$out/rig/$r")
  rig_labels+=("${r%.*}")
done
"$cli" render "${rig_paths[@]}" -o "$out/renders/rig.png" --columns 5 \
  --labels "$(IFS=,; echo "${rig_labels[*]}")" --reference "$out/rig/neutral.obj"
if [[ -n "$arkit" ]]; then
  arkit_paths=()
  IFS=, read -ra arkit_list <<<"$arkit_shapes"
  for r in "${arkit_list[@]}"; do arkit_paths+=("$out/arkit-rig/$r.obj"); done
  "$cli" render "${arkit_paths[@]}" -o "$out/renders/arkit-rig.png" --columns 5 \
    --labels "$arkit_shapes" --reference "$out/arkit-rig/neutral.obj"
fi

step "scores against the ground truth, /metrics"
"$py" - "$jobs_csv" "$out/transfer/scores.json" <<'EOF'
import csv, glob, json, math, os, sys

def read_obj(path):
    with open(path) as f:
        return [tuple(map(float, l.split()[1:4])) for l in f if l.startswith("v ")]

def avd(a, b):
    assert len(a) == len(b), (len(a), len(b))
    return sum(math.dist(p, q) for p, q in zip(a, b)) / len(a)

jobs_dir = os.path.dirname(sys.argv[1])
rows = []
for job in csv.DictReader(open(sys.argv[1])):
    inp = os.path.normpath(os.path.join(jobs_dir, job["input"]))
    out = os.path.join(jobs_dir, job["output"])
    face_dir = os.path.dirname(inp)
    expr = job["expression"] or os.path.basename(job["style_mesh"]).split("_", 1)[1][:-4]
    truth = [p for p in glob.glob(os.path.join(face_dir, "*.obj"))
             if os.path.basename(p).split("_", 1)[1] == expr + ".obj"][0]
    neutral, pred, gt = read_obj(inp), read_obj(out), read_obj(truth)
    rows.append({"face": os.path.basename(os.path.dirname(face_dir)),
                 "output": job["output"], "expression": expr,
                 "by": "class" if job["expression"] else
                       "change from its neutral" if job.get("style_neutral") else "style mesh",
                 "avd_mm": avd(pred, gt), "motion_mm": avd(gt, neutral)})
json.dump(rows, open(sys.argv[2], "w"), indent=1)
mean = sum(r["avd_mm"] for r in rows) / len(rows)
print(f"{len(rows)} transfers: mean distance to the ground truth {mean:.3f} mm "
      f"(the true expressions move the face {sum(r['motion_mm'] for r in rows) / len(rows):.3f} mm on average)")
EOF
"$py" -c 'import sys, urllib.request; sys.stdout.write(urllib.request.urlopen(sys.argv[1], timeout=5).read().decode())' \
  "http://127.0.0.1:$metrics_port/metrics" >"$out/metrics.txt"
grep -E '^facetune_requests_total' "$out/metrics.txt" || die "/metrics has no facetune_requests_total"

step "stop the server (SIGTERM drain)"
kill -TERM "$server_pid"
if wait "$server_pid"; then server_rc=0; else server_rc=$?; fi
server_pid=""
echo "facetune-server exited with $server_rc"
[[ "$server_rc" == 0 ]] || die "facetune-server exited with $server_rc after SIGTERM"

step "mesh formats and the Draco wire codec"
mkdir -p "$out/meshes"
for src in neutral expression/jawOpen expression/mouthSmile_L; do
  name=$(basename "$src")
  for ext in ply off stl drc; do
    "$cli" convert "$data/$src.obj" "$out/meshes/$name.$ext"
  done
  "$cli" convert --method positions "$data/$src.obj" "$out/meshes/$name.wire.drc"
  "$cli" convert "$out/meshes/$name.drc" "$out/meshes/$name.from-drc.obj"
done
end_step

# --- the report ------------------------------------------------------------------------
total=$(($(date +%s) - demo_start))
commit=$(git -C "$root" rev-parse --short HEAD 2>/dev/null || echo unknown)
if [[ -n "$(git -C "$root" status --porcelain --untracked-files=no 2>/dev/null)" ]]; then
  commit="$commit + uncommitted changes"
fi
"$py" - "$out" "$total" "$bundle" "$bundle_source" "$subjects" "$preset" "$heldout_seed" \
  "$commit" <<'EOF'
import json, os, sys, datetime
out, total, bundle, source, subjects, preset, seed, commit = sys.argv[1:]
steps = [l.rstrip("\n").split("\t") for l in open(os.path.join(out, "steps.tsv"))]
info = json.load(open(os.path.join(out, "model.json")))
meta = info.get("metadata", {})
ev = json.loads(meta["evaluation"]) if "evaluation" in meta else None
cfg = json.loads(meta["training_config"]) if "training_config" in meta else {}
scores = json.load(open(os.path.join(out, "transfer", "scores.json")))
summary = open(os.path.join(out, "transfer", "summary.txt")).read().strip().splitlines()
metrics = [l for l in open(os.path.join(out, "metrics.txt"))
           if l.startswith("facetune_requests_total") and not l.rstrip().endswith(" 0")]
rel = lambda p: os.path.relpath(p, out)

md = ["# facetune demo", ""]
md.append(f"{datetime.datetime.utcnow():%Y-%m-%d %H:%M} UTC, commit {commit}, "
          f"{os.cpu_count()} CPUs. Command: `bash scripts/demo.sh` "
          f"(SUBJECTS={subjects}, preset {preset}); full log: [demo.log](demo.log).")
md += ["", "## Steps", "", "| step | seconds | note |", "| --- | ---: | --- |"]
md += [f"| {s[0]} | {s[1]} | {s[2] if len(s) > 2 else ''} |" for s in steps]
md += [f"| **total** | **{total}** | |", ""]

md += ["## The model", ""]
md.append(f"- bundle: `{bundle}` ({source}), served as `{info['model']['name']}` "
          f"version {info['model'].get('version', 0)}: {len(info['expressions'])} classes, "
          f"content {info['content_size']} + style {info['style_size']} latents, "
          f"{info['vertex_count']} vertices")
if cfg:
    md.append(f"- training: preset {cfg.get('preset', '?')}, "
              f"{cfg.get('steps', '?')} steps, {cfg.get('train_seconds', 0):.0f} s")
if ev:
    by = {m["name"]: m["e_transfer"]["overall_mm"] for m in ev["methods"]}
    part = ev.get("split", "held-out")
    line = f"- E_transfer on the {part} split of its training data (the bundle's own report"
    line += f", {ev.get('test_subjects', '?')} subjects, {ev.get('triplets', '?')} triplets): "
    line += ", ".join(f"{k} **{v:.3f} mm**" for k, v in by.items())
    md.append(line)
    md.append(f"- dataset it was trained on: `{ev.get('dataset', '?')}`")
else:
    md.append("- the bundle carries no evaluation report")
md.append("- baselines on this run's benchmark: [baselines/report.md](baselines/report.md)")
md.append("")

md += ["## Transfer onto held-out faces", ""]
md.append(f"{len(set(r['face'] for r in scores))} new identities from the same generator with "
          f"seed {seed} (`heldout/`; training sets use seed 1), neutral faces in "
          "[renders/inputs.png](renders/inputs.png):")
md += ["", "![inputs](renders/inputs.png)", ""]
md.append("`facetune batch transfer --jobs transfer/jobs.csv` (one Transfer call per job, "
          "2 in flight):")
md += ["", "    " + "\n    ".join(summary), ""]
md.append("Distance of each output to the generator's ground truth for that face "
          "(mean vertex distance, mm; it includes the face's own expression style, "
          "which no method can know, see docs/dataset.md), next to how far the "
          "true expression moves the face:")
md += ["", "| face | expression | by | output | to truth, mm | motion, mm |",
       "| --- | --- | --- | --- | ---: | ---: |"]
md += [f"| {r['face']} | {r['expression']} | {r['by']} | [{r['output']}](transfer/{r['output']}) "
       f"| {r['avd_mm']:.3f} | {r['motion_mm']:.3f} |" for r in scores]
mean = sum(r["avd_mm"] for r in scores) / len(scores)
md += [f"| **mean** | | | | **{mean:.3f}** | |", ""]
md.append("Renders, coloured by the distance of each vertex to the face's neutral "
          "(0–8 mm; outputs on the first row, ground truth on the second):")
md.append("")
for f in sorted(set(r["face"] for r in scores)):
    md += [f"- {f}: [renders/transfer_{f}.png](renders/transfer_{f}.png)"]
first = sorted(set(r["face"] for r in scores))[0]
md += ["", f"![transfer {first}](renders/transfer_{first}.png)", ""]
md.append("An expression copied by example (`style_mesh`): another face's grin on "
          f"{first} ([renders/copied_grin.png](renders/copied_grin.png)); every tile is "
          f"coloured by its distance to {first}'s neutral, so the style face's colours "
          "also show its other identity:")
md += ["", "![copied grin](renders/copied_grin.png)", ""]

rig = json.load(open(os.path.join(out, "rig", "rig.json")))
md += ["## A rig", ""]
md.append(f"`facetune rig` (GenerateRig) for {first}: {len(rig['shapes'])} shapes in "
          "[rig/](rig/) with [rig/rig.json](rig/rig.json), and the same rig as one "
          "binary glTF with a morph target per shape, [rig.glb](rig.glb) "
          f"({os.path.getsize(os.path.join(out, 'rig.glb')):,} bytes; "
          "`python3 scripts/view-rig.py rig.glb` shows it with sliders); "
          "[renders/rig.png](renders/rig.png):")
md += ["", "![rig](renders/rig.png)", ""]
if os.path.exists(os.path.join(out, "arkit-rig.glb")):
    validator = os.path.join(out, "arkit-rig.validator.txt")
    md += ["## An ARKit rig", ""]
    md.append(f"The shipped ARKit model (`models/ict-arkit`, trained on ICT-FaceKit's 53 "
              f"shapes; its card: models/ict-arkit/MODEL_CARD.md) for {first}: "
              "GenerateRig with ARKit names answers one .glb with ARKit's 51 morph "
              f"targets, [arkit-rig.glb](arkit-rig.glb) "
              f"({os.path.getsize(os.path.join(out, 'arkit-rig.glb')):,} bytes"
              + ("; glTF-Validator: " + open(validator).read().strip().splitlines()[0].split(": ", 1)[1]
                 if os.path.exists(validator) else "") +
              "); ten of its shapes as meshes in [arkit-rig/](arkit-rig/), "
              "[renders/arkit-rig.png](renders/arkit-rig.png), coloured by the distance to the "
              "rig's neutral:")
    md += ["", "![ARKit rig](renders/arkit-rig.png)", ""]

md += ["## The server", ""]
md.append("`facetune-server` on loopback ([server.log](server.log)), `/metrics` after the "
          "calls ([metrics.txt](metrics.txt)), then SIGTERM → exit 0:")
md += [""] + ["    " + l.rstrip() for l in metrics] + [""]
md += ["## Also here", "",
       "- [contact_sheet.png](contact_sheet.png): one held-out subject of the benchmark, "
       "every expression",
       "- [baselines/](baselines/): offset copy and deformation transfer, report and error maps",
       "- [meshes/](meshes/): faces through every mesh format and the Draco codec", ""]
open(os.path.join(out, "report.md"), "w").write("\n".join(md))
EOF
echo
echo "demo: done in $total s. Everything is in $out:"
echo "  report.md (start here), renders/*.png, transfer/, rig/, model.json, metrics.txt,"
echo "  baselines/, contact_sheet.png, meshes/, demo.log"

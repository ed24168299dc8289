#!/usr/bin/env python3
"""Writes models/NAME/card.json and MODEL_CARD.md for a shipped bundle
(scripts/ship-model.sh calls it).

    write-model-card.py MODEL_DIR VERSION REPORT.json COMPACT_LOG SYNTH_ARGS TRAIN_COMMAND [RIG_REPORT.json]

RIG_REPORT.json (facetune-train eval-rig's, for a model of ICT's 53 shapes)
adds the rig's figures (test_rig) to the card.
"""
import hashlib
import json
import os
import re
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import model_card  # noqa: E402

model_dir, version, report_path, compact_log, synth_args, train_command = sys.argv[1:7]
rig_report = json.load(open(sys.argv[7])) if len(sys.argv) > 7 else None
bundle = os.path.join(model_dir, version, "model.ftb")
report = json.load(open(report_path))
data = open(bundle, "rb").read()
change = re.search(r"output change over .*: max ([0-9.]+) mm, mean ([0-9.]+) mm",
                   open(compact_log).read())
figures = model_card.transfer_figures(report)
name = os.path.basename(model_dir.rstrip("/"))
card = {
    "name": name,
    "version": int(version),
    "bundle": f"{version}/model.ftb",
    "sha256": hashlib.sha256(data).hexdigest(),
    "bytes": len(data),
    "synth_args": synth_args.split(),
    "train_command": train_command,
    "eval": "facetune-train eval --model MODEL --data DATA --split test "
            "--no-deformation-transfer (50 triplets per expression, seed 2021)",
    "test_subjects": report.get("test_subjects"),
    "triplets": report.get("triplets"),
    "test_e_transfer": figures,
    "float16_change_mm": {"max": float(change.group(1)), "mean": float(change.group(2))}
    if change else None,
}
if rig_report is not None:
    card["rig_eval"] = ("facetune-train eval-rig --model MODEL --data DATA --split test "
                        f"(support > {rig_report['support_mm']:g} mm, "
                        f"{rig_report['combinations']['count']} combinations, "
                        f"seed {rig_report['combinations']['seed']})")
    card["test_rig"] = model_card.rig_figures(rig_report)
json.dump(card, open(os.path.join(model_dir, "card.json"), "w"), indent=1)
open(os.path.join(model_dir, "card.json"), "a").write("\n")
f = figures
o = f["offset_copy_mm"]
md = f"""# Model card: {name} v{version}

FaceTuneGAN (the paper's network with facetune's default preset) trained on
{"the ICT shape set (the ict-coupled subjects and coupling law, each of ICT-FaceKit's 53 blendshapes on its own: an ARKit-style rig)" if rig_report else "the ict-coupled benchmark"}; the server serves it as `{name}` version
{version} from this repository (`facetune-server --model-repository
models`). Written by `scripts/ship-model.sh`; checked by the
`models.shipped` test (SHA-256, and the test figures below recomputed on
regenerated data within 1e-4 mm).

| | |
| --- | --- |
| file | `{version}/model.ftb`, {len(data):,} bytes, SHA-256 `{card['sha256']}` |
| weights | float16 for the large tensors, the rest of the large ones rounded to 15 mantissa bits, the file compressed (bundle format 3; `facetune-train compact --float32-mantissa-bits 15 --compress`): output change on the test subjects max {card['float16_change_mm']['max'] if change else '?'} mm, mean {card['float16_change_mm']['mean'] if change else '?'} mm |
| data | `facetune-train synth --out DATA {synth_args}` (330 subjects, seed 1) |
| split | by subject: test 0.1, validation 0.1, seed 7 (stored in the bundle with the dataset's fingerprint); training saw only the training subjects |
| training | `{train_command}` |
| classes | {"neutral and ICT-FaceKit's 53 blendshapes, each on its own (an ARKit-style rig: GenerateRig with ARKit names gives ARKit's 51)" if rig_report else "the 20 FaceScape expressions (neutral included)"} |

Test split ({card['test_subjects']} subjects, {card['triplets']} triplets), E_transfer in mm:

| mode (inputs besides the target face) | E_transfer | / offset copy |
| --- | ---: | ---: |
| from the source's mesh alone | {f['from_mesh_mm']:.4f} | {f['from_mesh_mm'] / o:.3f} |
| the source's change from its neutral (`Style.change`, support off) | {f.get('change_mm', float('nan')):.4f} | {f.get('change_mm', float('nan')) / o:.3f} |
| the change, keeping the source's support (0.2 mm, adapting to its noise) | {f.get('change_with_support_mm', float('nan')):.4f} | {f.get('change_with_support_mm', float('nan')) / o:.3f} |
| by class name | {f['by_class_mm']:.4f} | {f['by_class_mm'] / o:.3f} |
| offset copy (source mesh and its neutral) | {o:.4f} | 1 |
| class-mean training offset (class name) | {f.get('class_mean_offset_mm', float('nan')):.4f} | {f.get('class_mean_offset_mm', float('nan')) / o:.3f} |

Per expression and on the variant sets: [docs/results.md](../../docs/results.md).
"""
if rig_report is not None:
    r = card["test_rig"]
    shapes = r["shapes_on_support_mm"]
    combos = r["combinations_on_support_mm"]
    below = r["shapes_below_offset_copy"]
    off = shapes["ict_offset_copy"]
    rows = [("the rig as generated (the .glb's base and deltas)", "rig"),
            ("the rig's deltas on the face's own neutral", "rig_deltas_on_neutral"),
            ("the rig without its class support (the network's shapes)", "rig_without_class_support"),
            ("offset copy of ICT's shapes (what platforms do today)", "ict_offset_copy"),
            ("deformation transfer of ICT's shapes", "ict_deformation_transfer"),
            ("floor: the generator's shapes at the population's style (the person's own intensity and asymmetry unknown)", "floor_population_style")]
    md += f"""
## The rig (`facetune-train eval-rig`, test split)

Each of the 53 shapes scored on its own support (vertices its true shape
moves by more than {rig_report['support_mm']:g} mm), mean over shapes, mm; and
{r['combinations']} random sparse weight combinations (1-{rig_report['combinations']['max_active']} shapes) applied
linearly, on their support:

| rig | shapes | / offset copy | shapes below offset copy | combinations |
| --- | ---: | ---: | ---: | ---: |
""" + "".join(
        f"| {label} | {shapes[k]:.4f} | {shapes[k] / off:.3f} | {below[k]} / {len(rig_report['per_shape'])} | {combos[k]:.4f} |\n"
        for label, k in rows)
open(os.path.join(model_dir, "MODEL_CARD.md"), "w").write(md)

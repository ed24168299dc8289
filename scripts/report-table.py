#!/usr/bin/env python3
"""Markdown tables of E_transfer from `facetune-train eval` report.json files.

    python3 scripts/report-table.py REPORT.json             # per expression
    python3 scripts/report-table.py --overall NAME=REPORT.json ...

Per expression: every method's E_transfer (mm) and, for each, the ratio to
offset copy; a last row overall, and how many expressions each method beats
offset copy on. --overall: one row per report, the overall figure of each
mode and its ratio to offset copy. docs/results.md's tables are printed by
this script from the checked-in reports.
"""
import json
import sys

OFFSET = "offset copy / class-mean offset"


def modes(report):
    """(short label, method) for every method with a transfer figure."""
    out = []
    for m in report["methods"]:
        name = m["name"]
        if "e_transfer" not in m:
            continue
        if name == OFFSET:
            label = "offset copy"
        elif name == "deformation transfer":
            label = "deformation transfer"
        elif name.startswith("class-mean offset"):
            label = "class-mean offset"
        elif ", by class name" in name:
            label = "by class name"
        elif "support of its neutralization" in name:
            label = "mesh, support of its neutralization"
        elif "relative with the source's support" in name:
            label = "change + support"
        elif "relative to the source's neutral" in name:
            label = "change (relative)"
        else:
            label = "from the mesh alone"
        out.append((label, m))
    return out


def offset_of(report):
    for m in report["methods"]:
        if m["name"] == OFFSET:
            return m["e_transfer"]
    sys.exit("report has no offset copy")


def per_expression(path):
    r = json.load(open(path))
    ms = modes(r)
    off = offset_of(r)
    names = [l for l, _ in ms]
    print("| expression | " + " | ".join(names) + " |")
    print("| --- |" + " ---: |" * len(names))
    better = {l: 0 for l in names}
    for e in sorted(off["per_expression_mm"]):
        o = off["per_expression_mm"][e]
        cells = []
        for l, m in ms:
            v = m["e_transfer"]["per_expression_mm"].get(e)
            if v is None:
                cells.append("–")
                continue
            if v < o:
                better[l] += 1
            cells.append(f"{v:.3f}" if l == "offset copy" else f"{v:.3f} ({v / o:.2f}×)")
        print(f"| {e} | " + " | ".join(cells) + " |")
    cells = []
    for l, m in ms:
        v = m["e_transfer"]["overall_mm"]
        o = off["overall_mm"]
        cells.append(f"**{v:.3f}**" if l == "offset copy" else f"**{v:.3f} ({v / o:.3f}×)**")
    print("| **overall** | " + " | ".join(cells) + " |")
    n = len(off["per_expression_mm"])
    print("| below offset copy | " + " | ".join(
        "–" if l == "offset copy" else f"{better[l]} of {n}" for l in names) + " |")


def overall(pairs):
    rows, labels = [], []
    for name, path in pairs:
        r = json.load(open(path))
        o = offset_of(r)["overall_mm"]
        row = {}
        for l, m in modes(r):
            row[l] = m["e_transfer"]["overall_mm"]
            if l not in labels:
                labels.append(l)
        rows.append((name, o, row))
    print("| set / bundle | " + " | ".join(labels) + " |")
    print("| --- |" + " ---: |" * len(labels))
    for name, o, row in rows:
        cells = []
        for l in labels:
            v = row.get(l)
            if v is None:
                cells.append("–")
            elif l == "offset copy":
                cells.append(f"{v:.3f}")
            else:
                cells.append(f"{v:.3f} ({v / o:.3f}×)")
        print(f"| {name} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    a = sys.argv[1:]
    if not a:
        sys.exit(__doc__)
    if a[0] == "--overall":
        overall([x.split("=", 1) for x in a[1:]])
    else:
        per_expression(a[0])

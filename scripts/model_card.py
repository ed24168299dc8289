"""The figures of a model card, read from facetune-train's reports: shared by
scripts/write-model-card.py (which writes the card) and
tests/models/shipped_models_test.sh (which recomputes them)."""


def transfer_figures(report):
    """`facetune-train eval`'s report.json -> the card's test_e_transfer."""
    figures = {}
    for m in report["methods"]:
        if "e_transfer" not in m:
            continue
        n, v = m["name"], m["e_transfer"]["overall_mm"]
        if n == "offset copy / class-mean offset":
            figures["offset_copy_mm"] = v
        elif n.startswith("class-mean offset"):
            figures["class_mean_offset_mm"] = v
        elif ", by class name" in n:
            figures["by_class_mm"] = v
        elif "relative with the source's support" in n:
            figures["change_with_support_mm"] = v
        elif "relative to the source's neutral" in n:
            figures["change_mm"] = v
        elif "support of its neutralization" in n or n == "deformation transfer":
            continue
        else:
            figures["from_mesh_mm"] = v
            figures["e_neu_mm"] = m["e_neu"]["overall_mm"] if "e_neu" in m else None
    return figures


def rig_figures(report):
    """`facetune-train eval-rig`'s report.json -> the card's test_rig."""
    return {
        "shapes_on_support_mm": report["overall"],
        "shapes_below_offset_copy": report["shapes_below_offset_copy"],
        "combinations_on_support_mm": report["combinations"]["on_support"],
        "combinations_whole_face_mm": report["combinations"]["whole_face"],
        "combinations": report["combinations"]["count"],
    }


def compare(card, got, tolerance, path=""):
    """Every number of `card` within `tolerance` of `got`'s; the differences
    as printable lines, and whether all were within."""
    lines, ok = [], True
    for k, v in card.items():
        if isinstance(v, dict):
            more, fine = compare(v, got[k], tolerance, f"{path}{k}.")
            lines += more
            ok = ok and fine
        elif isinstance(v, (int, float)) and v is not None:
            d = abs(got[k] - v)
            lines.append(f"  {path}{k}: card {v:.6f}, now {got[k]:.6f} (|diff| {d:.1e})")
            ok = ok and d <= tolerance
    return lines, ok

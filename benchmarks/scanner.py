# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
"""Scanner benchmark: simulated scans (benchmarks/scanner_scenes.py), every filter at its defaults.

    .venv/bin/python benchmarks/scanner.py            (about 6 minutes on 2 cores of the machine of 2026-12-24)
    .venv/bin/python benchmarks/scanner.py --runs tuning

Rewrites the scanner section of benchmarks/RESULTS.md and the pictures benchmarks/scanner_*.png.
Runs are (scene, setting, seed). The method was tuned on the TUNING runs only; every other run of seeds
1-3 (the facade and airborne scenes, the coarse setting, seeds 2 and 3) was held out while tuning, except
for the small groups' attachment, chosen on all of them; of seeds 4-6 only the SEEN runs were looked at
one by one (for the veil-sheet test, the scanner position's estimate and the structure rules), and all
of seeds 1-6 once in per-scene means (for the structure rules); of the FRESH seeds 7-9 only the summary of
their first run and SEEN_FRESH, and after the among-strays rule's first full run SEEN_STRAYS, and the list of
their objects losing more than 2 % that chose pco::kMinSeekingGroup; SEEN_GRAPH (seeds 1 and 2, facade fine 3)
with the reference only, trying neighbour graphs that were not kept. The NEWEST seeds 10-12 were first run after
that choice; the list of their objects losing more than 2 % (and of seeds 7-9's) chose pco::kLineEndMembers, and
the LATEST seeds 13-15 were first run after that.
Needs the benchmark extras: pip install -r benchmarks/requirements.txt, and Debian's pcl-tools.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import anchors  # noqa: E402
import scanner_scenes as ss  # noqa: E402
from pymeshlab_ext import reference as ref  # noqa: E402
from results import replace_section  # noqa: E402

TUNING = [(scene, setting, 1) for scene in ("street", "objects") for setting in ("fine", "medium")]
ALL = [(scene, setting, seed) for scene in ss.SCENES for setting in ss.SETTINGS for seed in (1, 2, 3)]
# Seeds 4-6 were added when the small-group attachment was chosen on ALL; their per-scene means were looked at
# once while choosing the structure rules (pco::kLine…, kVolume…). FRESH: seeds no one looked at.
SEEDS_4_TO_6 = [(scene, setting, seed) for scene in ss.SCENES for setting in ss.SETTINGS for seed in (4, 5, 6)]
FRESH = [(scene, setting, seed) for scene in ss.SCENES for setting in ss.SETTINGS for seed in (7, 8, 9)]
# Seeds 10-12, added when pairs and triples were let attach (pco::kMinSeekingGroup, chosen on the list of seeds
# 7-9's objects losing more than 2 %): never run before that change.
NEWEST = [(scene, setting, seed) for scene in ss.SCENES for setting in ss.SETTINGS for seed in (10, 11, 12)]
# Seeds 13-15, added with the kept line behind a line's last point (pco::kLineEndMembers, chosen on runs of seeds 1,
# 2 and 4 after the list of seeds 7-12's objects losing more than 2 %): never run before it.
LATEST = [(scene, setting, seed) for scene in ss.SCENES for setting in ss.SETTINGS for seed in (13, 14, 15)]
# Runs looked at besides TUNING, left out of the held-out and fresh summaries: while choosing the veil-sheet test
# (pco::kVeilSheet…), and while building the scanner position's estimate (F1 with it against the true position).
SEEN_VEIL = [("facade", "medium", 1), ("facade", "fine", 4), ("facade", "medium", 5), ("facade", "coarse", 4),
             ("street", "medium", 4), ("street", "medium", 5), ("street", "coarse", 6), ("street", "fine", 6),
             ("objects", "coarse", 4)]
SEEN_ESTIMATE = [("street", "fine", 4), ("facade", "coarse", 5), ("objects", "fine", 6), ("street", "coarse", 5)]
# Looked at one by one while choosing the structure rules, besides TUNING and SEEN_VEIL's facade medium 1 and fine 4.
SEEN_STRUCTURE = [("street", "coarse", 1), ("objects", "coarse", 1), ("airborne", "medium", 1)]
# Seeds 7-9 looked at one by one after their first run: a crown lost there led to kAttachOutsideCandidates.
SEEN_FRESH = [("airborne", "fine", 9)]
# Looked at one by one after a full run of the among-strays rule (pco::kStrayCompany…): a small bunny lost there
# led to sparing small groups on a line or a sheet.
SEEN_STRAYS = [("objects", "coarse", 2), ("objects", "coarse", 6), ("objects", "coarse", 8)]
# Looked at one by one, with the reference's stage 1 only, while trying neighbour graphs over the dense points
# (none kept; the seventeenth session's closing note): every run of seeds 1 and 2, and facade fine 3.
SEEN_GRAPH = [(scene, setting, seed) for scene in ss.SCENES for setting in ss.SETTINGS for seed in (1, 2)] + [
    ("facade", "fine", 3)]
# Looked at one by one after the lone pairs' first full run (pco::kVeilPairSteps): a sphere seen between rail bars
# lost two points there, which led to the farther return the rule now asks for.
SEEN_PAIRS = [("objects", "medium", 3)]
SEEN = SEEN_VEIL + SEEN_ESTIMATE + SEEN_STRUCTURE + SEEN_FRESH + SEEN_STRAYS + SEEN_GRAPH + SEEN_PAIRS
LOST = 0.5  # an object counts as lost when at least half its points are removed


# name -> function(scan) -> (removed, seconds), each at the settings users start from; None where a
# method does not apply (one scanner position for an airborne pass).
METHODS = {
    "ours": lambda scan: anchors.ours_with_result(scan.points),
    "ours + viewpoint": lambda scan: None if scan.airborne else anchors.ours(
        scan.points, use_viewpoint=True, viewpoint=list(map(float, scan.viewpoint))),
    "pcl_sor (50, 1.0)": lambda scan: anchors.pcl_sor(scan.points, 50, 1.0),
    "open3d_sor (20, 2.0)": lambda scan: anchors.open3d_sor(scan.points, 20, 2.0),
    "meshlab_loop (32, 0.8)": lambda scan: anchors.meshlab_loop(scan.points, 32, 0.8),
}


def among_leaves(scan: ss.Scan) -> np.ndarray:
    """The mixed pixels whose nearest surface return is a leaf of a tree canopy: inside the canopy's volume,
    between leaves at random ranges, as leaves themselves are (a canopy is kept, so those stay)."""
    from scipy.spatial import cKDTree

    surface = np.flatnonzero(scan.labels == ss.SURFACE)
    mixed = scan.labels == ss.MIXED
    leaves = [oid for oid, name in scan.object_names.items() if name == "tree canopy"]
    out = np.zeros(len(scan.points), bool)
    if mixed.any() and leaves:
        nearest = surface[cKDTree(scan.points[surface]).query(scan.points[mixed])[1]]
        out[mixed] = np.isin(scan.objects[nearest], leaves)
    return out


def ceiling(scan: ss.Scan, leaf_mixed: np.ndarray) -> dict:
    """The best a filter can score that keeps the canopy whole: every outlier removed but the mixed pixels among
    its leaves (which lie in its volume, between leaves at random ranges, as leaves do), no surface point."""
    outlier = scan.labels != ss.SURFACE
    recall = 1.0 - np.count_nonzero(leaf_mixed) / max(np.count_nonzero(outlier), 1)
    mixed = scan.labels == ss.MIXED
    return {"ceiling_f1": 2 * recall / (1 + recall), "ceiling_recall": recall,
            "ceiling_mixed": 1.0 - np.count_nonzero(leaf_mixed) / max(np.count_nonzero(mixed), 1)}


def scores(removed: np.ndarray, scan: ss.Scan, leaf_mixed: np.ndarray) -> dict:
    outlier = scan.labels != ss.SURFACE
    tp = np.count_nonzero(removed & outlier)
    precision = tp / max(np.count_nonzero(removed), 1)
    recall = tp / max(np.count_nonzero(outlier), 1)
    out = {"precision": precision, "recall": recall,
           "f1": 2 * precision * recall / (precision + recall) if precision + recall else 0.0,
           "surface_loss": removed[~outlier].mean()}
    for label, name in ss.CLASS_NAMES.items():
        if label != ss.SURFACE:
            chosen = scan.labels == label
            out[f"recall {name}"] = removed[chosen].mean() if chosen.any() else np.nan
    off_leaves = (scan.labels == ss.MIXED) & ~leaf_mixed
    out["recall mixed pixel off leaves"] = removed[off_leaves].mean() if off_leaves.any() else np.nan
    losses = {}
    for oid, name in scan.object_names.items():
        mine = scan.objects == oid
        if mine.sum() >= 10:  # objects the scanner barely saw are not judged
            losses[name] = removed[mine].mean()
    out["object_loss"] = losses
    out["max_object_loss"] = max(losses.values())
    out["objects_over_2pct"] = sum(v > 0.02 for v in losses.values())
    out["objects_lost"] = sum(v >= LOST for v in losses.values())
    thin = [removed[scan.objects == oid].mean() for oid in scan.thin if (scan.objects == oid).sum() >= 10]
    out["thin_loss"] = max(thin) if thin else 0.0
    return out


def estimate(result, scan) -> dict:
    """Whether the filter estimated the scanner position (where its result says), how far off it was, and
    the fit's spread and range ratio (pymeshlab_ext.reference.estimate_viewpoint, which the filter matches)."""
    if not result or "viewpoint_estimated" not in result[0]:
        return {}
    found = bool(result[0]["viewpoint_estimated"])
    off = np.linalg.norm(np.asarray(result[0]["estimated_viewpoint"]) - scan.viewpoint) if found else np.nan
    fit = ref.estimate_viewpoint(scan.points)
    return {"estimated": found, "estimate_error": off, "estimate_spread": fit["spread"],
            "estimate_range_ratio": fit["range_ratio"]}


def estimates(rows) -> str:
    """Per scene: how often `ours` estimated the station, how far off, and F1 against the true position."""
    lines = ["| scene | runs | station estimated | off by (m) | spread | range ratio | F1 estimated | F1 true position |",
             "|" + "---|" * 8]
    for scene in dict.fromkeys(r["scene"] for r in rows):
        mine = [r for r in rows if r["scene"] == scene and r["method"] == "ours"]
        true = [r for r in rows if r["scene"] == scene and r["method"] == "ours + viewpoint"]
        off = [r["estimate_error"] for r in mine if r["estimated"]]
        spreads = [100 * r["estimate_spread"] for r in mine if np.isfinite(r["estimate_spread"])]
        unfitted = len(mine) - len(spreads)
        ratios = [r["estimate_range_ratio"] for r in mine if np.isfinite(r["estimate_spread"])]
        fitted = (f"{min(spreads):.1f}–{max(spreads):.1f} % | {min(ratios):.2f}–{max(ratios):.2f}" if spreads
                  else "— | —") + (f" ({unfitted} without a fit)" if unfitted else "")
        lines.append(f"| {scene} | {len(mine)} | {len(off)} | "
                     + (f"{min(off):.2f}–{max(off):.2f}" if off else "—") + f" | {fitted}"
                     + f" | {np.mean([r['f1'] for r in mine]):.3f} | "
                     + (f"{np.mean([r['f1'] for r in true]):.3f}" if true else "—") + " |")
    return "\n".join(lines)


def run(runs, names=None):
    rows = []
    for scene, setting, seed in runs:
        scan = ss.scan(scene, ss.SETTINGS[setting], seed)
        leaf_mixed = among_leaves(scan)
        for name, method in METHODS.items():
            if names and name not in names:
                continue
            outcome = method(scan)
            if outcome is None:
                continue
            removed, seconds, *result = outcome
            s = scores(removed, scan, leaf_mixed)
            rows.append({"scene": scene, "setting": setting, "seed": seed, "method": name, "n": len(scan.points),
                         "seconds": seconds, "held_out": (scene, setting, seed) not in TUNING + SEEN,
                         "fresh": (scene, setting, seed) in FRESH, "newest": (scene, setting, seed) in NEWEST,
                         "latest": (scene, setting, seed) in LATEST,
                         **s, **estimate(result, scan), **ceiling(scan, leaf_mixed)})
            print(f"{scene:9s} {setting:7s} {seed} {name:24s} n={len(scan.points):7d} F1={s['f1']:.3f} "
                  f"surface loss={100 * s['surface_loss']:.2f}% max object={100 * s['max_object_loss']:.1f}% "
                  f"lost={s['objects_lost']} >2%={s['objects_over_2pct']} thin={100 * s['thin_loss']:.1f}%",
                  flush=True)
            if s["max_object_loss"] > 0.02 and name.startswith("ours"):
                worst = sorted(s["object_loss"].items(), key=lambda kv: -kv[1])[:3]
                print("    worst:", ", ".join(f"{k} {100 * v:.1f}%" for k, v in worst), flush=True)
    return rows


def table(rows, chosen) -> str:
    """The summary over the rows \p chosen(row) picks."""
    keys = ["f1", "precision", "recall", "recall mixed pixel", "recall mixed pixel off leaves", "recall dust/rain",
            "recall sky", "recall blob", "surface_loss", "max_object_loss"]
    head = ("| method | runs | F1 | precision | recall | mixed | mixed off leaves | dust | sky | blob | surface loss "
            "| worst object | objects > 2 % | objects lost | worst thin |")
    lines = [head, "|" + "---|" * 15]
    for method in dict.fromkeys(r["method"] for r in rows):
        mine = [r for r in rows if r["method"] == method and chosen(r)]
        if not mine:
            continue
        mean = {k: np.nanmean([r[k] for r in mine]) for k in keys}
        pct = lambda v: f"{100 * v:.2f} %"  # noqa: E731
        lines.append(f"| {method} | {len(mine)} | {mean['f1']:.3f} | {mean['precision']:.3f} | {mean['recall']:.3f} "
                     f"| {mean['recall mixed pixel']:.2f} | {mean['recall mixed pixel off leaves']:.2f} "
                     f"| {mean['recall dust/rain']:.2f} | {mean['recall sky']:.2f} "
                     f"| {mean['recall blob']:.2f} | {pct(mean['surface_loss'])} "
                     f"| {pct(max(r['max_object_loss'] for r in mine))} "
                     f"| {sum(r['objects_over_2pct'] for r in mine)} | {sum(r['objects_lost'] for r in mine)} "
                     f"| {pct(max(r['thin_loss'] for r in mine))} |")
    # The runs the scanner position applies to: the target with it (F1 0.9) against what keeping the canopy allows.
    terrestrial = [r for r in rows if r["method"] == "ours + viewpoint" and chosen(r)]
    if terrestrial:
        mean = {k: np.mean([r[k] for r in terrestrial]) for k in ("ceiling_f1", "ceiling_recall", "ceiling_mixed")}
        lines.append(f"| ceiling: all but the mixed pixels among leaves removed | {len(terrestrial)} "
                     f"| {mean['ceiling_f1']:.3f} | 1.000 | {mean['ceiling_recall']:.3f} | {mean['ceiling_mixed']:.2f} "
                     "| 1.00 | 1.00 | 1.00 | 1.00 | 0.00 % | 0.00 % | 0 | 0 | 0.00 % |")
    return "\n".join(lines)


def per_scene(rows) -> str:
    methods = list(dict.fromkeys(r["method"] for r in rows))
    lines = ["| scene | setting | seed | held out | n | " + " | ".join(methods) + " |", "|" + "---|" * (5 + len(methods))]
    for key in dict.fromkeys((r["scene"], r["setting"], r["seed"]) for r in rows):
        mine = {r["method"]: r for r in rows if (r["scene"], r["setting"], r["seed"]) == key}
        # A method that does not apply to a scene (the viewpoint from the air) leaves its cell empty.
        cells = [f"{mine[m]['f1']:.2f} / {100 * mine[m]['surface_loss']:.2f} % / {100 * mine[m]['max_object_loss']:.1f} %"
                 if m in mine else "—" for m in methods]
        first = next(iter(mine.values()))
        lines.append(f"| {key[0]} | {key[1]} | {key[2]} | {'yes' if first['held_out'] else 'no'} | {first['n']} | "
                     + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", choices=["all", "tuning", "fresh", "newest", "latest"], default="all",
                        help="all: seeds 1-6, the fresh seeds 7-9, the newest seeds 10-12 and the latest 13-15")
    parser.add_argument("--method", action="append", help="only these methods (repeatable)")
    args = parser.parse_args()
    rows = run({"all": ALL + SEEDS_4_TO_6 + FRESH + NEWEST + LATEST, "tuning": TUNING, "fresh": FRESH,
                "newest": NEWEST, "latest": LATEST}[args.runs], args.method)
    if args.runs != "all" or args.method:
        return
    seeds_1_to_3 = [r for r in rows if r["seed"] <= 3]
    body = ("Simulated scans (`benchmarks/scanner_scenes.py`): scenes street (ground, objects at 6–70 m, poles, a "
            "wire, a tree), objects (no ground: every object its own component, 4–78 m, a railing), facade (a "
            "facade with framed windows at 18 m, a railing, a tree, a building at 60 m) and airborne (the street "
            "seen from 120 m along a flight line); settings fine (0.12°, σ = 2 mm + 0.1 mm/m), medium (0.2°, "
            "4 mm + 0.2 mm/m), coarse (0.3°, 6 mm + 0.4 mm/m); seeds 1–3. Outliers: mixed pixels at depth "
            "edges (a return between the two surfaces; one that lands within 3 σ of a surface, as between two rows "
            "of the far ground at grazing incidence, is that surface's return), dust/rain in front of surfaces, "
            "sky returns, blobs of 5–30 points in the air. \"Mixed off leaves\": the mixed pixels whose nearest "
            "surface return is not a leaf of a tree canopy (those that are lie in the canopy's volume, between "
            "leaves at random ranges, like the leaves; the canopy counts as a thin structure to keep; looked at "
            "on street fine 1 and facade medium 1, where most of the mixed pixels `ours + "
            "viewpoint` kept). "
            "Every method at its documented defaults; `ours` estimates the scanner position from the sampling "
            "(pco::kViewpointSamplePoints) and judges veil points from it where one station explains the "
            "sampling; `ours + viewpoint` is given the true position (terrestrial scenes only). "
            f"An object is lost when ≥ {int(100 * LOST)} % of its points are removed; objects with fewer than 10 "
            "points are not judged. The ceiling row is what a filter scores on the runs `ours + viewpoint` covers "
            "if it removes every outlier but the mixed pixels among a canopy's leaves and no surface point.\n\n"
            "Tuning runs (looked at while choosing the method): street and objects, fine and medium, seed 1. "
            "All other runs of seeds 1–3 were held out, except for the small groups' attachment "
            "(kGroupAttachFactor), chosen looking at all of them; seeds 4–6 were added then, and looked at only as "
            "follows; seeds 7–9 were added with the structure rules, and looked at only as follows; seeds 10–12 "
            "were added when pairs and triples were let attach to a kept part (pco::kMinSeekingGroup, chosen on "
            "the list of seeds 7–9's objects losing more than 2 %), and never run before it; seeds 13–15 were added when "
            "a line's last point was let stay on the kept line behind a neighbour (pco::kLineEndMembers, chosen "
            "after the list of seeds 7–12's objects losing more than 2 %, on runs already named), and never run "
            "before it.\n\n"
            "The veil-sheet test (with the viewpoint) was chosen on the tuning runs and on "
            + ", ".join(f"{a} {b} {c}" for a, b, c in SEEN_VEIL) + "; the scanner position's estimate was checked "
            "on " + ", ".join(f"{a} {b} {c}" for a, b, c in SEEN_ESTIMATE) + " (F1; its error on every run); "
            "the structure rules (pco::kLine…, kVolume…: what lies on a line or, for veil points, in a volume of "
            "kept points, stays) on the tuning runs, facade medium 1, facade fine 4 and "
            + ", ".join(f"{a} {b} {c}" for a, b, c in SEEN_STRUCTURE) + ", and once on the per-scene means of "
            "`ours` over seeds 1–6 (which set kLineSideMembers to 2); of seeds 7–9, after their first run, "
            + ", ".join(f"{a} {b} {c}" for a, b, c in SEEN_FRESH) + " (a crown lost: the attachment now looks "
            "past strays, kAttachOutsideCandidates). The adjacent rays' test (pco::kVeilContinuation…, "
            "kVeilUncontinued…) was chosen on runs already named: the tuning runs, facade medium 1, street coarse 1, "
            "objects coarse 1, facade coarse 4, street medium 4, facade medium 5. The nearest rays' test "
            "(pco::kVeilRay…: a point whose range no adjacent ray continues, flat or in a straight line, is a veil "
            "point where its surroundings are flat) was chosen on runs already named: street fine, medium and coarse 1, "
            "objects fine, medium and coarse 1, facade medium 1. The among-strays rule "
            "(pco::kStrayCompany…) was chosen on the labelled benchmark and on runs already named (the tuning runs, "
            "facade medium 1, street coarse 1, facade fine 4, objects coarse 1, airborne medium 1); after its first "
            "full run, in which a small bunny went, on "
            + ", ".join(f"{a} {b} {c}" for a, b, c in SEEN_STRAYS) + " and objects coarse 4 (small groups on a line "
            "or a sheet are now spared). The small groups' flatness by their size (pco::flatGroupBound) and the "
            "line ends (kept with their line) were checked on runs already named (the tuning runs, street coarse 1, "
            "objects coarse 1 and 2, airborne medium 1, facade medium 1). The inside-a-volume rule "
            "(pco::kInsideVolume…: a point or small group inside a volume of kept points stays) was chosen on facade "
            "fine 1 and checked on the tuning runs and airborne medium 1, runs already named. The near side of "
            "kept volumes (pco::kNearSide…: with a scanner position, a point nothing lies before on the adjacent "
            "rays, on the near side of its kept neighbours, stays) was chosen on facade fine 1 and checked run by "
            "run, with a numpy model of it, on every terrestrial run of seeds 2–6: the summary of seeds 1–6 below is "
            "not held out for it; seeds 7–12 were not looked at for it. The lone pairs (pco::kVeilPairSteps: two "
            "returns on adjacent rays that continue only each other are no continuation) were chosen on every "
            "terrestrial run of seed 1 with a numpy model (3 steps lost silhouette points of objects medium 1's "
            "sphere, 4 none) and checked with the reference on the street runs of seeds 2 and 3 and every terrestrial "
            "run of seeds 4–6; after their first full run, on " + ", ".join(f"{a} {b} {c}" for a, b, c in SEEN_PAIRS)
            + " (a sphere seen between rail bars lost two points: a lone pair must now have a farther return "
            "beside it); seeds 7–12 were not looked at for them. The veil behind a canopy "
            "(pco::kVeilVolumeContinuedShare: a point no neighbour continues, among neighbours fewer than 15 % of "
            "which are continued, is a veil point in a volume too) was chosen with a numpy model over the reference "
            "on runs already named (the tuning runs, street coarse 1, facade medium 1, facade fine 1, facade fine 4, "
            "facade coarse 4, street medium 4), and the street's tree moved to 45 and 60 m (medium and coarse, seed "
            "1). The kept line behind a line's last point (pco::kLineEndMembers) was chosen on street coarse 1 and street "
            "medium 4 (the wire's last point went) and checked with a numpy model over the reference on every street "
            "and objects run of seeds 1 and 2 and on facade fine 1 and 2 and medium 1, runs already named. "
            "Neighbour graphs over the dense points "
            "(not kept) were tried with the reference's stage 1 on every run of seeds 1 and 2 and on facade fine 3. "
            "The runs named are left out of the held-out summaries that follow.\n\n"
            "### Latest seeds 13–15, first run with the rule they hold out (the kept line behind a line's last "
            "point)\n\n" + table(rows, lambda r: r["latest"])
            + "\n\n### Newest seeds 10–12, held out but for the list of their objects losing more than 2 % (which "
            "chose pco::kLineEndMembers)\n\n"
            + table(rows, lambda r: r["newest"])
            + "\n\n### Fresh seeds 7–9, never looked at but in the summaries of their first run and of the "
            "among-strays rule's first run, and in three lists of their objects losing more than 2 % (the second "
            "chose pco::kMinSeekingGroup, the third pco::kLineEndMembers)\n\n"
            + table(rows, lambda r: r["fresh"] and r["held_out"])
            + "\n\n### Held-out runs of seeds 1–6 (seen in per-scene means once; the groups' attachment was "
            "chosen on seeds 1–3; the near side of kept volumes and the lone pairs checked on their terrestrial "
            "runs)\n\n" + table(rows, lambda r: r["held_out"] and not (r["fresh"] or r["newest"] or r["latest"]))
            + "\n\n### All runs of seeds 1–3\n\n" + table(seeds_1_to_3, lambda r: True)
            + "\n\n### The scanner position estimated, all runs of seeds 1–15\n\n" + estimates(rows)
            + "\n\n### Per run of seeds 1–3: F1 / surface loss / worst object's loss\n\n" + per_scene(seeds_1_to_3))
    replace_section(HERE / "RESULTS.md", "scanner", body, "`.venv/bin/python benchmarks/scanner.py`.")


if __name__ == "__main__":
    main()

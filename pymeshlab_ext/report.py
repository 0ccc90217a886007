# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
"""Per-run reports: JSON for scripts, a Markdown page with pictures for people."""
from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

import numpy as np

from .files import write_atomically
from ._plugin import TWO_STAGE
from .pipelines import REASON_NAMES, StepReport


def _plain(value):
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    return value


def write_report(base: Path, source: Path, output: Path, steps: list[StepReport], pro: np.ndarray | None,
                 delta: float | None, before: np.ndarray, after: np.ndarray, reasons: np.ndarray | None = None) -> dict:
    """Writes ``<base>.json``, ``<base>.md``, ``<base>_pro.png`` and ``<base>_views.png``; returns the
    JSON dict.

    ``pro`` and ``delta`` are stage 1's outlier probabilities and threshold (None if it did not run);
    ``before`` and ``after`` the points in and out, for the pictures; ``reasons`` stage 1's reason per
    input point (0 kept, see ``pipelines.REASON_NAMES``), drawn in red on the input.
    """
    summary = {
        "input": str(source), "output": str(output),
        "points_in": int(len(before)), "points_out": int(len(after)),
        "removed_percentage": 100.0 * (len(before) - len(after)) / max(len(before), 1) if len(after) <= len(before) else None,
        "prob_threshold": delta,
        "removed_by_reason": None if reasons is None else
        {name: int(np.count_nonzero(reasons == code)) for code, name in REASON_NAMES.items()},
        "seconds": sum(s.seconds for s in steps),
        "steps": [{k: _plain(v) if not isinstance(v, dict) else {a: _plain(b) for a, b in v.items()}
                   for k, v in asdict(s).items()} for s in steps],
    }
    stage1 = next((s.result for s in steps if s.filter == TWO_STAGE), {})
    if stage1.get("viewpoint_estimated"):
        summary["estimated_viewpoint"] = _plain(np.asarray(stage1["estimated_viewpoint"], dtype=float))
    coverage = steps[-1].result if steps else {}
    for key in ("cloud_off_mesh_share", "cloud_to_mesh_p99_spacings"):  # reconstructions: holes cut
        if key in coverage:
            summary[key] = coverage[key]
    write_atomically(Path(f"{base}.json"), lambda p: Path(p).write_text(json.dumps(summary, indent=2)),
                     overwrite=True)
    pictures = _pictures(base, pro, delta, before, after, reasons)
    rows = "\n".join(f"| {s.label} | `{s.filter}` | {s.vertices_before} → {s.vertices_after} | "
                     f"{s.faces_before} → {s.faces_after} | {s.seconds:.3f} |{' skipped' if s.skipped else ''}"
                     for s in steps)
    page = [f"# {source.name} → {output.name}", "",
            f"{summary['points_in']} points in, {summary['points_out']} vertices out"
            + (f", δ = {delta:.4f}" if delta is not None else "") + f", {summary['seconds']:.2f} s.", "",
            "| step | filter | vertices | faces | seconds |", "|---|---|---|---|---|", rows, ""]
    if "cloud_off_mesh_share" in coverage:
        page += [f"{100 * coverage['cloud_off_mesh_share']:.2f} % of the cleaned points lie more than 3 local spacings "
                 f"from the mesh (99th percentile {coverage['cloud_to_mesh_p99_spacings']:.2f} spacings): where this is "
                 "large, the mesh has a hole where the scan had samples.", ""]
    if summary["removed_by_reason"] is not None:
        page += ["Removed by stage 1, per reason: "
                 + ", ".join(f"{name} {count}" for name, count in summary["removed_by_reason"].items()) + ".", ""]
    if "estimated_viewpoint" in summary:
        page += ["Scanner position estimated from the sampling at ("
                 + ", ".join(f"{c:.6g}" for c in summary["estimated_viewpoint"]) + "): veil points were judged from "
                 "there (`--no-estimate-viewpoint` turns this off, `--viewpoint X Y Z` gives the position).", ""]
    page += [f"![{name}]({png.name})" for name, png in pictures.items()]
    write_atomically(Path(f"{base}.md"), lambda p: Path(p).write_text("\n".join(page) + "\n"), overwrite=True)
    return summary


def _pictures(base: Path, pro, delta, before, after, reasons) -> dict[str, Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pictures = {}
    if pro is not None and len(pro):
        fig, ax = plt.subplots(figsize=(6, 3.5))
        ax.hist(pro, bins=np.linspace(0, 1, 101), log=True, color="tab:blue")
        if delta is not None:
            ax.axvline(delta, color="k", linestyle="--", label=f"δ = {delta:.4f}")
            ax.legend()
        ax.set_xlabel("pro = 1 − LD")
        ax.set_ylabel("points")
        ax.set_title("Outlier probability (stage 1)")
        fig.tight_layout()
        pictures["pro histogram"] = _save(fig, base.parent / f"{base.name}_pro.png")
    fig, axes = plt.subplots(2, 3, figsize=(12, 7.5))
    lo, hi = before.min(axis=0), before.max(axis=0)
    removed = np.zeros(len(before), dtype=bool) if reasons is None else reasons > 0
    rows = (("input: kept grey, removed red", before[~removed], len(before)), ("output", after, len(after)))
    for row, (title, pts, count) in enumerate(rows):
        shown = pts[np.random.default_rng(0).permutation(len(pts))[:200000]]
        for col, (a, b) in enumerate(((0, 1), (0, 2), (1, 2))):
            ax = axes[row, col]
            ax.scatter(shown[:, a], shown[:, b], s=0.2, c="0.45", alpha=0.4, linewidths=0)
            if row == 0:
                ax.scatter(before[removed, a], before[removed, b], s=2, c="red", linewidths=0)
            ax.set_xlim(lo[a], hi[a])
            ax.set_ylim(lo[b], hi[b])
            ax.set_aspect("equal")
            ax.set_title(f"{title}: {'xyz'[a]}{'xyz'[b]} ({count} points)", fontsize=9)
            ax.tick_params(labelsize=7)
    fig.tight_layout()
    pictures["before and after"] = _save(fig, base.parent / f"{base.name}_views.png")
    return pictures


def _save(fig, path: Path) -> Path:
    import matplotlib.pyplot as plt

    write_atomically(path, lambda p: fig.savefig(p, dpi=100, format="png"), overwrite=True)
    plt.close(fig)
    return path

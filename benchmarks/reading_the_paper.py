# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
"""Measures each reading of the paper's loose points on labelled clouds; prints Markdown tables.

    .venv/bin/python benchmarks/reading_the_paper.py > benchmarks/reading_the_paper.md

Uses the NumPy reference (pymeshlab_ext.reference), which the tests hold equal to the plugin.
"""
from __future__ import annotations

import sys
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
warnings.filterwarnings("ignore", message="the MeshLab plugin")
import labelled_clouds as lc  # noqa: E402
from pymeshlab_ext import reference as ref  # noqa: E402
from scores import removal_scores, source_meshes  # noqa: E402

DENSITY_RATIOS = (1, 10, 30)
PAPER_DELTAS = (0.0015, 0.1)
SIGMAS = (3, 4, 5)


def clouds():
    for name, (v, f) in source_meshes().items():
        for ratio in DENSITY_RATIOS:
            spec = lc.CloudSpec(n_surface=30000, density_ratio=float(ratio), seed=ratio)
            points, labels, _ = lc.labelled_cloud(v, f, spec)
            yield f"{name} ×{ratio}", points, labels


def percentiles(values):
    return " / ".join(f"{v:.3f}" for v in np.percentile(values, [1, 50, 99]))


def main() -> None:
    data = list(clouds())
    print("### pro per label (1st / 50th / 99th percentile), k = 50\n")
    print("| cloud | scale | inliers | sparse | clusters | non-isolated |")
    print("|---|---|---|---|---|---|")
    for name, points, labels in data:
        for scale in ref.DENSITY_SCALES:
            pro, _ = ref.local_density(points, 50, scale, min_component_size=0)
            cells = [percentiles(pro[labels == label]) for label in lc.LABEL_NAMES]
            print(f"| {name} | {scale} | " + " | ".join(cells) + " |")

    print("\n### Share of points selected at the paper's δ values (literal reading, k = 50)\n")
    print("| cloud | " + " | ".join(f"δ = {d}" for d in PAPER_DELTAS) + " |")
    print("|---|" + "---|" * len(PAPER_DELTAS))
    for name, points, labels in data:
        pro, _ = ref.local_density(points, 50, "point", min_component_size=0)
        print(f"| {name} | " + " | ".join(f"{(pro >= d).mean():.1%}" for d in PAPER_DELTAS) + " |")

    print("\n### Removal of sparse + cluster outliers with the automatic δ, k = 50\n")
    print("| cloud | scale | smallest kept group | δ | F1 | sparse recall | cluster recall | inlier loss |")
    print("|---|---|---|---|---|---|---|---|")
    for name, points, labels in data:
        for scale in ref.DENSITY_SCALES:
            for min_size in (0, 30, 100):
                chosen = ref.select_outliers(points, 50, scale, min_component_size=min_size)
                delta = chosen["threshold"]
                s = removal_scores(chosen["selected"], labels)
                print(f"| {name} | {scale} | {min_size or 'off'} | {delta:.3f} | {s['f1']:.3f} | "
                      f"{s['recall_sparse']:.3f} | {s['recall_cluster']:.3f} | {s['inlier_loss']:.2%} |")
    threshold_choices(data)


def threshold_choices(data) -> None:
    """The automatic δ's multiplier c in median + c · 1.4826 · MAD, and its floor, measured."""
    import pymeshlab

    print("\n### Automatic δ = median + c robust σ (Neighborhood scale, components on, no floor)\n")
    print("| cloud | " + " | ".join(f"c = {c}: F1 / inlier loss" for c in SIGMAS) + " |")
    print("|---|" + "---|" * len(SIGMAS))
    for name, points, labels in data:
        pro, detached = ref.local_density(points, 50, "neighborhood")
        center = np.median(pro)
        sigma = 1.4826 * np.median(np.abs(pro - center))
        cells = []
        for c in SIGMAS:
            s = removal_scores(ref.outlier_mask(pro, detached, center + c * sigma), labels)
            cells.append(f"{s['f1']:.3f} / {s['inlier_loss']:.2%}")
        print(f"| {name} | " + " | ".join(cells) + " |")
    print("\n### The floor: a clean icosphere (MeshLab's, 4 subdivisions, 2562 vertices), no outliers, "
          "Neighborhood scale\n")
    print("| k | pro 1st / 50th / 99th percentile | removed at 4 σ without floor | with the 0.05 floor |")
    print("|---|---|---|---|")
    ms = pymeshlab.MeshSet()
    ms.create_sphere(subdiv=4)
    sphere = ms.current_mesh().vertex_matrix()
    for k in (20, 50):
        pro, detached = ref.local_density(sphere, k, "neighborhood")
        center = np.median(pro)
        unfloored = center + 4 * 1.4826 * np.median(np.abs(pro - center))
        print(f"| {k} | {percentiles(pro)} | {ref.outlier_mask(pro, detached, unfloored).mean():.1%} | "
              f"{ref.outlier_mask(pro, detached, ref.automatic_threshold(pro, 'neighborhood')).mean():.1%} |")


if __name__ == "__main__":
    main()

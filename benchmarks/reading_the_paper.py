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
    print("| cloud | scale | components | δ | F1 | sparse recall | cluster recall | inlier loss |")
    print("|---|---|---|---|---|---|---|---|")
    for name, points, labels in data:
        for scale in ref.DENSITY_SCALES:
            for min_size in (0, 100):
                pro, detached = ref.local_density(points, 50, scale, min_component_size=min_size)
                delta = ref.automatic_threshold(pro)
                s = removal_scores(ref.outlier_mask(pro, detached, delta), labels)
                print(f"| {name} | {scale} | {'on' if min_size else 'off'} | {delta:.3f} | {s['f1']:.3f} | "
                      f"{s['recall_sparse']:.3f} | {s['recall_cluster']:.3f} | {s['inlier_loss']:.2%} |")


if __name__ == "__main__":
    main()

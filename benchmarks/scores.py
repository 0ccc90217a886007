# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
"""Scores of an outlier removal against labels, and the meshes the benchmark clouds come from."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pymeshlab

import labelled_clouds as lc

PYMESHLAB_SAMPLES = Path(pymeshlab.__file__).parent / "tests" / "sample_meshes"


def source_meshes() -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """The surfaces sampled: the Stanford bunny (pymeshlab's sample) and a sharp-edged box."""
    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(str(PYMESHLAB_SAMPLES / "bunny.obj"))
    return {"bunny": (ms.current_mesh().vertex_matrix(), ms.current_mesh().face_matrix()),
            "box": lc.box_mesh()}


def removal_scores(removed: np.ndarray, labels: np.ndarray) -> dict[str, float]:
    """Precision, recall and F1 of removing the detached outliers (sparse + cluster), the recall of
    each outlier type and the share of inliers removed. Non-isolated outliers count as neither:
    stage 2 is what fixes them."""
    removed = np.asarray(removed, dtype=bool)
    target = (labels == lc.SPARSE) | (labels == lc.CLUSTER)
    judged = labels != lc.NON_ISOLATED
    true_pos = np.count_nonzero(removed & target)
    precision = true_pos / max(np.count_nonzero(removed & judged), 1)
    recall = true_pos / max(np.count_nonzero(target), 1)
    f1 = 2 * precision * recall / (precision + recall) if precision + recall else 0.0
    return {"precision": precision, "recall": recall, "f1": f1,
            "recall_sparse": removed[labels == lc.SPARSE].mean(),
            "recall_cluster": removed[labels == lc.CLUSTER].mean(),
            "removed_non_isolated": removed[labels == lc.NON_ISOLATED].mean(),
            "inlier_loss": removed[labels == lc.INLIER].mean()}

# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
"""Scores of an outlier removal against labels, and the meshes the benchmark clouds come from."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pymeshlab

import labelled_clouds as lc

PYMESHLAB_SAMPLES = Path(pymeshlab.__file__).parent / "tests" / "sample_meshes"


def pymeshlab_samples(*names) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """pymeshlab's sample meshes by stem (vertices, faces): the bunny; the cow (detailed), the
    airplane (thin wings and tail), the bone (smooth)."""
    meshes = {}
    for name in names:
        ms = pymeshlab.MeshSet()
        ms.load_new_mesh(str(PYMESHLAB_SAMPLES / name))
        meshes[Path(name).stem] = (ms.current_mesh().vertex_matrix(), ms.current_mesh().face_matrix())
    return meshes


def source_meshes() -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """The surfaces sampled: the Stanford bunny (pymeshlab's sample) and a sharp-edged box."""
    return {**pymeshlab_samples("bunny.obj"), "box": lc.box_mesh()}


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


def distance_to_surface(points, vertices, faces) -> np.ndarray:
    """Unsigned distance of each point to the triangle mesh, with MeshLab's exact point-to-face
    distance (``compute_scalar_by_distance_from_another_mesh_per_vertex``)."""
    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(vertex_matrix=np.asarray(vertices, dtype=np.float64),
                               face_matrix=np.asarray(faces, dtype=np.int32)))
    ms.add_mesh(pymeshlab.Mesh(vertex_matrix=np.asarray(points, dtype=np.float64)))
    diagonal = ms.mesh(0).bounding_box().diagonal()
    ms.compute_scalar_by_distance_from_another_mesh_per_vertex(
        measuremesh=1, refmesh=0, signeddist=False, maxdist=pymeshlab.PureValue(10 * diagonal))
    return ms.mesh(1).vertex_scalar_array().copy()


def surface_sample(vertices, faces, n: int, seed: int = 0) -> np.ndarray:
    """n points uniform on the true surface, for completeness and Chamfer distance."""
    spec = lc.CloudSpec(n_surface=n, sparse_share=0, cluster_share=0, non_isolated_share=0, noise_sigma=0,
                        seed=seed)
    points, _, _ = lc.labelled_cloud(vertices, faces, spec)
    return points


def reconstruction_measures(output, vertices, faces, truth_sample, threshold) -> dict[str, float]:
    """The paper's Table 2 measures (Seitz et al. 2006) and the Chamfer distance.

    accuracy: distance within which 90 % of the output lies from the true surface;
    completeness: share of the true surface (``truth_sample``) within ``threshold`` of the output;
    chamfer: mean output-to-surface distance plus mean surface-to-output distance.
    """
    from scipy.spatial import cKDTree

    to_surface = distance_to_surface(output, vertices, faces)
    from_surface = cKDTree(output).query(truth_sample)[0]
    return {"accuracy": float(np.percentile(to_surface, 90)),
            "completeness": float(np.mean(from_surface <= threshold)),
            "chamfer": float(to_surface.mean() + from_surface.mean())}

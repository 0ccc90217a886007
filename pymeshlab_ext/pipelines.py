# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
"""Chains of pymeshlab filter calls around the two-stage outlier removal. No maths here."""
from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import pymeshlab

from ._plugin import TWO_STAGE, load

DENSITY_SCALE_NAMES = ("Neighborhood", "Global", "Point")
"""The plugin's ``density_scale`` choices, in the order of :data:`reference.DENSITY_SCALES`."""


@dataclass
class CleanReport:
    """What each step of :func:`clean_point_cloud` did; ``two_stage`` is the filter's own result."""

    input_vertex_number: int
    duplicates_removed: int
    two_stage: dict = field(default_factory=dict)
    output_vertex_number: int = 0


def clean_point_cloud(ms: pymeshlab.MeshSet, k_neighbors: int = 50, prob_threshold: float = 0.0,
                      density_scale: str = "Neighborhood", min_component_size: int = 100,
                      plane_k_neighbors: int = 10, project: bool = True) -> CleanReport:
    """Cleans the current mesh of ``ms`` in place: duplicate vertices, then the two-stage removal.

    Parameters are those of the MeshLab filter ``meshing_remove_point_cloud_outliers_two_stage``.
    """
    load()
    if density_scale not in DENSITY_SCALE_NAMES:
        raise ValueError(f"density_scale must be one of {DENSITY_SCALE_NAMES}, got {density_scale!r}")
    if ms.mesh_number() == 0 or ms.current_mesh().vertex_number() == 0:
        raise ValueError("the mesh has no vertices")
    before = ms.current_mesh().vertex_number()
    ms.meshing_remove_duplicate_vertices()
    after_duplicates = ms.current_mesh().vertex_number()
    result = ms.apply_filter(TWO_STAGE, k_neighbors=k_neighbors, prob_threshold=prob_threshold,
                             density_scale=density_scale, min_component_size=min_component_size,
                             plane_k_neighbors=plane_k_neighbors, project=project)
    return CleanReport(input_vertex_number=before, duplicates_removed=before - after_duplicates,
                       two_stage=dict(result or {}), output_vertex_number=ms.current_mesh().vertex_number())


def save_atomically(ms: pymeshlab.MeshSet, path: str | os.PathLike, overwrite: bool = False) -> Path:
    """Saves the current mesh to ``path`` through a temporary file in the same folder, so that a
    failure never leaves a half-written file; refuses to replace an existing file unless asked."""
    target = Path(path)
    if target.exists() and not overwrite:
        raise FileExistsError(f"{target} exists; refusing to overwrite it")
    if not target.parent.is_dir():
        raise FileNotFoundError(f"output folder {target.parent} does not exist")
    handle, temporary = tempfile.mkstemp(prefix=f".{target.stem}.", suffix=target.suffix, dir=target.parent)
    os.close(handle)
    try:
        ms.save_current_mesh(temporary)
        os.replace(temporary, target)
    finally:
        if os.path.exists(temporary):
            os.remove(temporary)
    return target

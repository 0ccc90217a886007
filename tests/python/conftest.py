# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
from __future__ import annotations

from pathlib import Path

import numpy as np
import pymeshlab
import pytest

REPO = Path(__file__).resolve().parents[2]
SAMPLES = REPO / "sample_meshes"
SAMPLE_NAMES = ("bunny_noisy", "bunny_uneven10", "box_noisy")


@pytest.fixture(scope="session")
def plugin():
    """The package with its plugin loaded. A missing plugin is a failure, not a skip: build first."""
    import pymeshlab_ext

    pymeshlab_ext.load()
    return pymeshlab_ext


def mesh_set(points) -> pymeshlab.MeshSet:
    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(vertex_matrix=np.asarray(points, dtype=np.float64)))
    return ms


def load_sample(name: str) -> tuple[pymeshlab.MeshSet, np.ndarray, np.ndarray]:
    """A sample cloud as (MeshSet, points as loaded, labels)."""
    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(str(SAMPLES / f"{name}.ply"))
    labels = np.load(SAMPLES / f"{name}.labels.npy")
    points = ms.current_mesh().vertex_matrix()
    assert len(points) == len(labels)
    return ms, points, labels

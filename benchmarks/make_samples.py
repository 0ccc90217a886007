# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
"""Regenerates the labelled noisy clouds of sample_meshes/ from pymeshlab's sample meshes, and the
simulated terrestrial scan street_scan.ply.

    python benchmarks/make_samples.py      (the scan needs the benchmark extras: open3d)

Each ``NAME.ply`` (binary, vertices only) has ``NAME.labels.npy`` beside it: one int8 per vertex,
0 inlier, 1 sparse outlier, 2 isolated-cluster outlier, 3 non-isolated outlier (see
labelled_clouds.py). The scan (benchmarks/scanner_scenes.py: the street scene, coarse setting, seed 7,
one station at (0, 0, 1.5)) has ``street_scan.classes.npy``: 0 surface, 1 mixed pixel, 2 dust, 3 sky,
4 blob. Seeded: the same files every run.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pymeshlab

import labelled_clouds as lc
from scores import pymeshlab_samples

SAMPLES = Path(__file__).resolve().parent.parent / "sample_meshes"

CLOUDS = {
    "bunny_noisy": ("bunny.obj", lc.CloudSpec(n_surface=30000, seed=1)),
    "bunny_uneven10": ("bunny.obj", lc.CloudSpec(n_surface=30000, density_ratio=10.0, seed=2)),
    "box_noisy": ("box", lc.CloudSpec(n_surface=20000, seed=3)),
}


def source_mesh(name: str) -> tuple[np.ndarray, np.ndarray]:
    return lc.box_mesh() if name == "box" else pymeshlab_samples(name)[Path(name).stem]


def main() -> None:
    for name, (source, spec) in CLOUDS.items():
        points, labels, _ = lc.labelled_cloud(*source_mesh(source), spec)
        ms = pymeshlab.MeshSet()
        ms.add_mesh(pymeshlab.Mesh(vertex_matrix=points))
        ms.save_current_mesh(str(SAMPLES / f"{name}.ply"), binary=True, save_vertex_normal=False,
                             save_vertex_color=False, save_vertex_quality=False)
        np.save(SAMPLES / f"{name}.labels.npy", labels)
        counts = {lc.LABEL_NAMES[k]: int((labels == k).sum()) for k in lc.LABEL_NAMES}
        print(f"{name}: {len(points)} points {counts}")
    write_scan()


def write_scan() -> None:
    import scanner_scenes as ss

    scan = ss.scan("street", ss.SETTINGS["coarse"], 7)
    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(vertex_matrix=scan.points))
    ms.save_current_mesh(str(SAMPLES / "street_scan.ply"), binary=True, save_vertex_normal=False,
                         save_vertex_color=False, save_vertex_quality=False)
    np.save(SAMPLES / "street_scan.classes.npy", scan.labels.astype(np.int8))
    counts = {name: int((scan.labels == k).sum()) for k, name in ss.CLASS_NAMES.items()}
    print(f"street_scan: {len(scan.points)} points {counts}")


if __name__ == "__main__":
    main()

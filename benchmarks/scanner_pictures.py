# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
"""What each filter removes, in red on grey, seen from the scanner (azimuth × elevation).

    .venv/bin/python benchmarks/scanner_pictures.py

Writes benchmarks/scanner_<scene>.png for held-out simulated scans, and benchmarks/scanner_face000.png
for the real structured-light range map that pymeshlab ships.
"""
from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pymeshlab  # noqa: E402

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import anchors  # noqa: E402
import scanner_scenes as ss  # noqa: E402
from scanner import METHODS as ALL_METHODS  # noqa: E402

METHODS = {name: ALL_METHODS[name] for name in ("ours", "ours + viewpoint", "pcl_sor (50, 1.0)", "open3d_sor (20, 2.0)")}


def angles(points, viewpoint):
    d = points - viewpoint
    return np.degrees(np.arctan2(d[:, 1], d[:, 0])), np.degrees(np.arctan2(d[:, 2], np.hypot(d[:, 0], d[:, 1])))


def panel(ax, x, y, removed, title, truth=None):
    ax.scatter(x[~removed], y[~removed], s=0.05, c="0.55", linewidths=0, rasterized=True)
    ax.scatter(x[removed], y[removed], s=1.5, c="red", linewidths=0, rasterized=True)
    text = f"{title}: {removed.sum()} removed"
    if truth is not None:
        text += f", {np.count_nonzero(removed & truth)} of them surface"
    ax.set_title(text, fontsize=9)
    ax.set_xticks([])
    ax.set_yticks([])


def simulated(scene, setting, seed):
    scan = ss.scan(scene, ss.SETTINGS[setting], seed)
    x, y = angles(scan.points, scan.viewpoint) if scene != "airborne" else (scan.points[:, 0], scan.points[:, 1])
    surface = scan.labels == ss.SURFACE
    removed = {name: method(scan) for name, method in METHODS.items()}
    removed = {name: outcome[0] for name, outcome in removed.items() if outcome is not None}
    fig, axes = plt.subplots(len(removed) + 1, 1, figsize=(12, 3.2 * (len(removed) + 1)))
    panel(axes[0], x, y, ~surface, f"{scene}, {setting}, seed {seed} — the labelled outliers")
    for ax, (name, mask) in zip(axes[1:], removed.items()):
        panel(ax, x, y, mask, name, surface)
    fig.tight_layout()
    fig.savefig(HERE / f"scanner_{scene}.png", dpi=90)
    plt.close(fig)


def real_range_map():
    """face000 carries its camera, so our filter uses it by default; the anchors see the points only."""
    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(str(Path(pymeshlab.__file__).parent / "tests" / "sample_meshes" / "rangemaps" / "face000.ply"))
    points = ms.current_mesh().vertex_matrix()
    ms.compute_selection_point_cloud_outliers_by_density()
    ours_with_camera = ms.current_mesh().vertex_selection_array().astype(bool)
    removed = {"ours (defaults: its camera)": ours_with_camera,
               "ours without the camera": anchors.ours(points)[0],
               "PCL SOR (50, 1.0)": anchors.pcl_sor(points, 50, 1.0)[0],
               "Open3D SOR (20, 2.0)": anchors.open3d_sor(points, 20, 2.0)[0]}
    fig, axes = plt.subplots(2, len(removed), figsize=(5 * len(removed), 9))
    for col, (name, mask) in enumerate(removed.items()):
        for row, (a, b) in enumerate(((0, 1), (0, 2))):  # front view, and seen from above
            panel(axes[row, col], points[:, a], points[:, b], mask, f"face000 (real), {name}")
            axes[row, col].set_aspect("equal")
    fig.tight_layout()
    fig.savefig(HERE / "scanner_face000.png", dpi=90)
    plt.close(fig)


if __name__ == "__main__":
    simulated("street", "fine", 2)
    simulated("facade", "medium", 3)
    simulated("airborne", "fine", 2)
    real_range_map()

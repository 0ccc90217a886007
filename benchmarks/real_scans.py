# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
"""Real scans without labels: what each filter removes, counted and drawn in red on grey.

    .venv/bin/python benchmarks/real_scans.py

The scans are CGAL's demo point sets (Debian's libcgal-demo, data.tar.gz, data/points_3/: an
airborne tile, a building facade, a pole, a radar scan, two objects) and pymeshlab's range map
face000; the package is downloaded with apt-get into ~/.cache/pymeshlab_ext (never committed).
Rewrites the real-scans section of benchmarks/RESULTS.md and the pictures benchmarks/real_<name>.png.
"""
from __future__ import annotations

import subprocess
import sys
import tarfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pymeshlab  # noqa: E402

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import anchors  # noqa: E402
from pymeshlab_ext import reference as ref  # noqa: E402
from results import replace_section  # noqa: E402

CACHE = Path.home() / ".cache" / "pymeshlab_ext" / "cgal-demo"
CGAL_SCANS = ("b9_training.ply", "building.ply", "poste_france.xyz", "radar.xyz", "hippo1.ply", "oni.ply")
RANGE_MAP = Path(pymeshlab.__file__).parent / "tests" / "sample_meshes" / "rangemaps" / "face000.ply"
METHODS = {"ours": lambda p: anchors.ours(p)[0],
           "PCL SOR (50, 1.0)": lambda p: anchors.pcl_sor(p, 50, 1.0)[0],
           "Open3D SOR (20, 2.0)": lambda p: anchors.open3d_sor(p, 20, 2.0)[0]}


def cgal_scans() -> dict[str, Path]:
    """The CGAL demo scans, downloaded and unpacked once."""
    folder = CACHE / "data" / "points_3"
    if not all((folder / name).exists() for name in CGAL_SCANS):
        CACHE.mkdir(parents=True, exist_ok=True)
        subprocess.run(["apt-get", "download", "libcgal-demo"], cwd=CACHE, check=True, capture_output=True)
        deb = next(CACHE.glob("libcgal-demo_*.deb"))
        inner = "./usr/share/doc/libcgal-dev/data.tar.gz"
        subprocess.run(f"dpkg-deb --fsys-tarfile {deb.name} | tar -x {inner}", shell=True, cwd=CACHE, check=True)
        with tarfile.open(CACHE / inner) as archive:
            archive.extractall(CACHE, members=[m for m in archive.getmembers()
                                               if m.name in {f"data/points_3/{n}" for n in CGAL_SCANS}])
    return {name: folder / name for name in CGAL_SCANS}


def load(path: Path) -> np.ndarray:
    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(str(path))
    return ms.current_mesh().vertex_matrix().copy()


def picture(name: str, points: np.ndarray, removed: dict[str, np.ndarray], verb: str = "removed") -> Path:
    # The view spans the central 99 % of the points on each axis, so that a few far strays do not
    # shrink the scan to a dot; the two widest axes of that box.
    lo, hi = np.percentile(points, [0.5, 99.5], axis=0)
    pad = 0.05 * (hi - lo)
    lo, hi = lo - pad, hi + pad
    a, b = np.argsort(hi - lo)[::-1][:2]
    fig, axes = plt.subplots(1, len(removed), figsize=(5.5 * len(removed), 5.5))
    for ax, (method, mask) in zip(axes, removed.items()):
        ax.scatter(points[~mask, a], points[~mask, b], s=0.1, c="0.6", linewidths=0, rasterized=True)
        ax.scatter(points[mask, a], points[mask, b], s=2, c="red", linewidths=0, rasterized=True)
        ax.set_title(f"{name}, {method}: {mask.sum()} {verb} ({100 * mask.mean():.2f} %)", fontsize=9)
        ax.set_xlim(lo[a], hi[a])
        ax.set_ylim(lo[b], hi[b])
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])
    fig.tight_layout()
    path = HERE / f"real_{Path(name).stem}.png"
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path


def stage2_moves(points: np.ndarray) -> dict:
    """Both stages with the outliers left in place, with the previous stage 2 (planes alone,
    pipelines.PLANES) and the default (quadrics over them): the guard used and each point's displacement,
    in the scan's median spacing."""
    from pymeshlab_ext import pipelines

    spacing = float(np.median(pipelines.local_spacing(points)))
    out = {}
    for label, params in (("planes", pipelines.PLANES), ("default", {})):
        ms = pymeshlab.MeshSet()
        ms.add_mesh(pymeshlab.Mesh(vertex_matrix=points))
        result = ms.meshing_remove_point_cloud_outliers_two_stage(delete_outliers=False, **params)
        moved = np.linalg.norm(ms.current_mesh().vertex_matrix() - points, axis=1) / spacing
        out[label] = (result["surface_variation_guard"], moved)
    return out


def stage2_picture(name: str, points: np.ndarray, moves: dict) -> Path:
    """Points moved by more than one median spacing in red, for each guard."""
    return picture(f"{name}_stage2", points, {f"{label} {guard:.3f}, moved > 1 spacing": moved > 1.0
                                              for label, (guard, moved) in moves.items()}, verb="moved")


def main() -> None:
    scans = {**cgal_scans(), "face000.ply (without its camera)": RANGE_MAP}
    lines = ["| scan | points | " + " | ".join(METHODS) + " |", "|---|---|" + "---|" * len(METHODS)]
    moves = ["| scan | guard: planes → default | moved > 1 spacing: planes → default | 99th pct move (spacings) |",
             "|---|---|---|---|"]
    stations = ["| scan | station estimated | spread | range ratio |", "|---|---|---|---|"]
    for name, path in scans.items():
        points = load(path)
        removed = {method: run(points) for method, run in METHODS.items()}
        picture(name.split(" ")[0], points, removed)
        lines.append(f"| {name} | {len(points)} | "
                     + " | ".join(f"{mask.sum()} ({100 * mask.mean():.2f} %)" for mask in removed.values()) + " |")
        print(lines[-1], flush=True)
        estimate = ref.estimate_viewpoint(points)
        stations.append(f"| {name} | {'yes' if estimate['found'] else 'no'} | "
                        + (f"{100 * estimate['spread']:.1f} %" if np.isfinite(estimate["spread"]) else "no fit")
                        + f" | {estimate['range_ratio']:.2f} |")
        stage2 = stage2_moves(points)
        (previous, previous_moved), (default, default_moved) = stage2.values()
        if max(np.mean(previous_moved > 1), np.mean(default_moved > 1)) >= 0.001:
            stage2_picture(Path(name.split(" ")[0]).stem, points, stage2)
        moves.append(f"| {name} | {previous:.3f} → {default:.3f} | {100 * np.mean(previous_moved > 1):.2f} % → "
                     f"{100 * np.mean(default_moved > 1):.2f} % | {np.percentile(previous_moved, 99):.2f} → "
                     f"{np.percentile(default_moved, 99):.2f} |")
    body = ("No labels: the share each filter removes at its defaults, and pictures of where "
            "(`benchmarks/real_<scan>.png`, the two widest axes of the box holding the central 99 % of the points, removed points in red). The CGAL scans were not "
            "looked at while choosing the method, except poste_france and radar, which chose the density-gradient "
            "rule; face000 was, while building the viewpoint mode.\n\n" + "\n".join(lines)
            + "\n\nThe scanner position each scan's sampling gives (pymeshlab_ext.reference.estimate_viewpoint, "
            "which the filter matches): the spread of log(nearest gap / range) from the fitted station and the "
            "90th over the 10th percentile of the ranges. A station is used when the spread is at most 5 % and "
            "the ratio at least 2.\n\n" + "\n".join(stations)
            + "\n\nStage 2 with the outliers left in place, the previous setting (planes alone, the flattest of "
            "10, 20 and 30 neighbours, the guard at least 0.02) against the default (a quadric over that plane, "
            "points off both by two sigmas move, the guard at least 0.002): the guard each way and how far points "
            "move, in the scan's "
            "median local spacing; where either moves 0.1 % of the points by more than one spacing, "
            "`benchmarks/real_<scan>_stage2.png` shows those points in red.\n\n" + "\n".join(moves))
    replace_section(HERE / "RESULTS.md", "real scans", body, "`.venv/bin/python benchmarks/real_scans.py`.")


if __name__ == "__main__":
    main()

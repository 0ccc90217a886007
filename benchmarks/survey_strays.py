# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
"""The tiled benchmark's generated survey as labelled data: how many of its strays each filter removes,
and how much of its ground, walls and canopy, with default parameters.

    .venv/bin/python benchmarks/survey_strays.py > benchmarks/survey_strays.md

Each sample is 2 × 2 survey tiles of ``--tile-points`` (benchmarks/tiled.py: wavy ground, two walls, a
canopy volume 4 m across, and 0.2 % strays spread evenly 1–30 m above the ground), for each of ``--seeds``.
Ours is stage 1 (``compute_selection_point_cloud_outliers_by_density``) with its defaults; the anchors are
PCL's and Open3D's statistical outlier removal at the paper's (50, 1.0) and at Open3D's defaults (20, 2.0).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import anchors  # noqa: E402
from tiled import PARTS, grid_positions, ground_z, part_sizes, survey_tile  # noqa: E402

METHODS = {
    "ours (stage 1, defaults)": anchors.ours,
    "PCL SOR (50, 1.0)": lambda xyz: anchors.pcl_sor(xyz, 50, 1.0),
    "Open3D SOR (50, 1.0)": lambda xyz: anchors.open3d_sor(xyz, 50, 1.0),
    "Open3D SOR (20, 2.0)": lambda xyz: anchors.open3d_sor(xyz, 20, 2.0),
}
HIGH_STRAYS = 20.0
"""Strays at least this high above the ground (m) are also counted apart."""


def survey(tile_points: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """2 × 2 generated tiles: points, each one's part (an index into PARTS) and its height above the ground."""
    xyz, part = [], []
    for ix, iy in grid_positions(4):
        xyz.append(survey_tile(ix, iy, tile_points, seed))
        part.append(np.repeat(np.arange(len(PARTS)), part_sizes(tile_points)))
    xyz = np.vstack(xyz)
    return xyz, np.concatenate(part), xyz[:, 2] - ground_z(xyz[:, 0], xyz[:, 1])


PICTURED = ("ours (stage 1, defaults)", "PCL SOR (50, 1.0)")


def side_views(path: Path, xyz: np.ndarray, height: np.ndarray, removed: dict[str, np.ndarray]) -> None:
    """x against the height above the ground, removed points in red on the kept ones (a tenth of them) in grey."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from scanner_pictures import panel

    shown = np.random.default_rng(0).random(len(xyz)) < 0.1
    fig, axes = plt.subplots(len(removed), 1, figsize=(10, 3 * len(removed)))
    for ax, (name, mask) in zip(np.atleast_1d(axes), removed.items()):
        chosen = shown | mask
        panel(ax, xyz[chosen, 0], height[chosen], mask[chosen], name)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--tile-points", type=int, default=1_000_000)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    parser.add_argument("--picture", type=Path, default=HERE / "survey_strays.png",
                        help="side views of what ours and PCL SOR remove from the first seed's sample (red)")
    args = parser.parse_args()
    stray = list(PARTS).index("strays")
    print(f"| seed | method | strays removed | strays {HIGH_STRAYS:.0f} m up removed | ground removed | walls removed "
          "| canopy removed | stray F1 | seconds |")
    print("|---|---|---|---|---|---|---|---|---|")
    for seed in args.seeds:
        xyz, part, height = survey(args.tile_points, seed)
        is_stray = part == stray
        pictured = {}
        for name, method in METHODS.items():
            removed, seconds = method(xyz)
            if seed == args.seeds[0] and name in PICTURED:
                pictured[name] = removed
            hits = np.count_nonzero(removed & is_stray)
            f1 = 2 * hits / (np.count_nonzero(removed) + np.count_nonzero(is_stray))
            lost = [np.count_nonzero(removed & (part == p)) for p in range(len(PARTS)) if p != stray]
            print(f"| {seed} | {name} | {hits / is_stray.sum():.2f} | {removed[is_stray & (height >= HIGH_STRAYS)].mean():.2f} | "
                  + " | ".join(str(n) for n in lost) + f" | {f1:.2f} | {seconds:.1f} |", flush=True)
        if pictured:
            side_views(args.picture, xyz, height, pictured)
    print()
    print(f"{len(xyz):,} points a sample ({is_stray.sum():,} strays). Command: "
          f"`{' '.join(['.venv/bin/python', *sys.argv])}`.")
    return 0


if __name__ == "__main__":
    sys.exit(main())

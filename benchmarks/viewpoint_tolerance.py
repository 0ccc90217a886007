# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
"""How far off the scanner position may be: the veil test from the true station moved by 0–2 m.

    .venv/bin/python benchmarks/viewpoint_tolerance.py      (about a minute)

Three held-out runs of the scanner benchmark (benchmarks/scanner.py), stage 1 at its defaults with the
station given, moved by each distance in a seeded random direction. Rewrites the viewpoint-tolerance
section of benchmarks/RESULTS.md.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import anchors  # noqa: E402
import scanner  # noqa: E402
import scanner_scenes as ss  # noqa: E402
from results import replace_section  # noqa: E402

RUNS = [("street", "medium", 2), ("facade", "fine", 2), ("objects", "medium", 2)]
ERRORS_M = (0.0, 0.2, 0.5, 1.0, 2.0)


def main() -> None:
    lines = ["| run | station moved by (m) | F1 | mixed-pixel recall | mixed off leaves | surface loss | worst object |",
             "|---|---|---|---|---|---|---|"]
    for scene, setting, seed in RUNS:
        scan = ss.scan(scene, ss.SETTINGS[setting], seed)
        leaf_mixed = scanner.among_leaves(scan)
        rng = np.random.default_rng(seed)
        for error in ERRORS_M:
            direction = rng.normal(size=3)
            station = scan.viewpoint + error * direction / np.linalg.norm(direction)
            removed, _ = anchors.ours(scan.points, use_viewpoint=True, viewpoint=[float(c) for c in station])
            s = scanner.scores(removed, scan, leaf_mixed)
            lines.append(f"| {scene} {setting} {seed} | {error:.1f} | {s['f1']:.3f} | {s['recall mixed pixel']:.2f} | "
                         f"{s['recall mixed pixel off leaves']:.2f} | "
                         f"{100 * s['surface_loss']:.3f} % | {100 * s['max_object_loss']:.1f} % |")
            print(lines[-1], flush=True)
    body = ("The veil test judges range differences between neighbours and adjacent rays, and the sheet neighbours lie "
            "on against the line of sight; all change slowly with the station. How far the estimate lies from the station: the scanner "
            "section, table \"The scanner position estimated\".\n\n" + "\n".join(lines))
    replace_section(HERE / "RESULTS.md", "viewpoint tolerance", body,
                    "`.venv/bin/python benchmarks/viewpoint_tolerance.py`.")


if __name__ == "__main__":
    main()

# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
"""One timed run in a fresh process, so that its peak memory is its own.

    python perf_worker.py METHOD POINTS.f64 K  ->  one JSON line {"seconds", "peak_rss_kb", ...}
"""
from __future__ import annotations

import json
import resource
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
CORE_BENCH = HERE.parent / "build" / "plugin" / "benchmarks" / "core" / "pco_core_bench"


def peak_rss_kb(who=resource.RUSAGE_SELF) -> int:
    return resource.getrusage(who).ru_maxrss


def _status_kb(field: str) -> int:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith(field + ":"):
            return int(line.split()[1])
    raise RuntimeError(f"no {field} in /proc/self/status")


def reset_peak() -> int:
    """Resets the process's peak RSS (Linux: VmHWM) to its current RSS and returns that, so that the
    filter's own peak is measured, not that of loading the cloud."""
    import gc

    gc.collect()
    Path("/proc/self/clear_refs").write_text("5")
    return _status_kb("VmRSS")


def filter_peak_kb() -> int:
    return _status_kb("VmHWM")


def main() -> None:
    method, path, k = sys.argv[1], sys.argv[2], int(sys.argv[3])
    threads = len(__import__("os").sched_getaffinity(0))
    if method in ("floor", "floor_sorted", "core"):
        run = subprocess.run([str(CORE_BENCH), path, str(k), str(threads), method], capture_output=True, text=True,
                             check=True)
        print(run.stdout.strip())
        return
    if method == "pcl_sor":
        sys.path.insert(0, str(HERE))
        import anchors

        points = np.fromfile(path).reshape(-1, 3)
        _, seconds = anchors._pcl(points, ["-method", "statistical", "-mean_k", k, "-std_dev_mul", 1.0],
                                  need_mask=False)
        print(json.dumps({"what": method, "n": len(points), "seconds": seconds,
                          "peak_rss_kb": peak_rss_kb(resource.RUSAGE_CHILDREN)}))
        return
    points = np.fromfile(path).reshape(-1, 3)
    if method == "open3d_sor":
        import open3d as o3d

        cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
        del points
        base_rss = reset_peak()
        start = time.perf_counter()
        cloud.remove_statistical_outlier(nb_neighbors=k, std_ratio=1.0)
        seconds = time.perf_counter() - start
        n = len(cloud.points)
    else:
        import pymeshlab

        warnings.filterwarnings("ignore", message="the MeshLab plugin")
        import pymeshlab_ext  # noqa: F401

        ms = pymeshlab.MeshSet()
        ms.add_mesh(pymeshlab.Mesh(vertex_matrix=points))
        n = len(points)
        del points
        base_rss = reset_peak()
        start = time.perf_counter()
        if method == "ours":
            ms.meshing_remove_point_cloud_outliers_two_stage(k_neighbors=k)
        elif method == "meshlab_loop":
            ms.compute_selection_point_cloud_outliers(knearest=k)
        else:
            raise SystemExit(f"unknown method {method}")
        seconds = time.perf_counter() - start
    print(json.dumps({"what": method, "n": n, "seconds": seconds, "peak_rss_kb": filter_peak_kb(),
                      "rss_before_kb": base_rss}))


if __name__ == "__main__":
    main()

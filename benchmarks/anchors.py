# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
"""Every outlier filter of the benchmark behind one signature: ``method(points, **params)``
returns ``(removed, seconds)``, a boolean mask over the input points and the filtering time.

- ours: this project's stage 1, through pymeshlab (``compute_selection_point_cloud_outliers_by_density``)
- meshlab_loop: MeshLab's Select Outliers (LoOP), through pymeshlab
- pcl_sor / pcl_ror: PCL 1.13's ``pcl_outlier_removal`` (Debian pcl-tools); the time is the one it prints
- open3d_sor / open3d_ror: Open3D 0.20 (``remove_statistical_outlier`` / ``remove_radius_outlier``)
"""
from __future__ import annotations

import re
import subprocess
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np
import pymeshlab

warnings.filterwarnings("ignore", message="the MeshLab plugin")
import pymeshlab_ext  # noqa: E402,F401  (binds our filters)


def _mesh_set(points) -> pymeshlab.MeshSet:
    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(vertex_matrix=np.asarray(points, dtype=np.float64)))
    return ms


def ours(points, **params):
    return ours_with_result(points, **params)[:2]


def ours_with_result(points, **params):
    """``(removed, seconds, the filter's result dict)``."""
    ms = _mesh_set(points)
    start = time.perf_counter()
    result = ms.compute_selection_point_cloud_outliers_by_density(**params)
    seconds = time.perf_counter() - start
    return ms.current_mesh().vertex_selection_array().astype(bool), seconds, result


def meshlab_loop(points, knearest=32, propthreshold=0.8):
    ms = _mesh_set(points)
    start = time.perf_counter()
    ms.compute_selection_point_cloud_outliers(knearest=knearest, propthreshold=propthreshold)
    seconds = time.perf_counter() - start
    return ms.current_mesh().vertex_selection_array().astype(bool), seconds


def write_pcd(path: Path, points) -> None:
    """Binary PCD with float32 x y z, the format pcl_outlier_removal reads."""
    pts = np.ascontiguousarray(points, dtype=np.float32)
    header = (f"# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n"
              f"WIDTH {len(pts)}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {len(pts)}\nDATA binary\n")
    with open(path, "wb") as f:
        f.write(header.encode())
        f.write(pts.tobytes())


def _kept_in_order(points32: np.ndarray, kept: np.ndarray) -> np.ndarray:
    """PCL keeps the input order: walk both lists to find which inputs survived."""
    removed = np.ones(len(points32), dtype=bool)
    j = 0
    for i in range(len(points32)):
        if j < len(kept) and np.array_equal(points32[i], kept[j]):
            removed[i] = False
            j += 1
    if j != len(kept):
        raise RuntimeError("PCL output is not an ordered subset of its input")
    return removed


def _pcl(points, args, need_mask=True):
    with tempfile.TemporaryDirectory() as tmp:
        source, target, ascii_out = Path(tmp, "in.pcd"), Path(tmp, "out.pcd"), Path(tmp, "out_ascii.pcd")
        write_pcd(source, points)
        run = subprocess.run(["pcl_outlier_removal", str(source), str(target), *map(str, args)],
                             capture_output=True, text=True)
        printed = run.stdout + run.stderr
        if run.returncode != 0 and "has no data" in printed:
            # PCL aborts writing an empty cloud (losing its buffered timing): everything was removed.
            return np.ones(len(points), dtype=bool), float("nan")
        match = re.search(r"Computing filtered cloud.*?\[done, ([0-9.]+) ms : (\d+) points", printed, re.S)
        if not match:
            raise RuntimeError(f"pcl_outlier_removal failed:\n{printed}")
        seconds = float(match.group(1)) / 1000.0
        if not need_mask:
            return None, seconds
        if run.returncode != 0:
            raise RuntimeError(f"pcl_outlier_removal failed:\n{printed}")
        subprocess.run(["pcl_convert_pcd_ascii_binary", str(target), str(ascii_out), "0", "12"],
                       capture_output=True, check=True)
        lines = ascii_out.read_text().splitlines()
        start = lines.index("DATA ascii") + 1
        kept = np.array([line.split() for line in lines[start:]], dtype=np.float32).reshape(-1, 3)
        return _kept_in_order(np.asarray(points, dtype=np.float32), kept), seconds


def pcl_sor(points, mean_k=50, std_dev_mul=1.0):
    return _pcl(points, ["-method", "statistical", "-mean_k", mean_k, "-std_dev_mul", std_dev_mul])


def pcl_ror(points, radius, min_pts=2):
    return _pcl(points, ["-method", "radius", "-radius", radius, "-min_pts", min_pts])


def _open3d(points, remove):
    import open3d as o3d

    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.asarray(points, dtype=np.float64)))
    start = time.perf_counter()
    _, kept = remove(cloud)
    seconds = time.perf_counter() - start
    removed = np.ones(len(points), dtype=bool)
    removed[np.asarray(kept, dtype=np.int64)] = False
    return removed, seconds


def open3d_sor(points, nb_neighbors=20, std_ratio=2.0):
    return _open3d(points, lambda c: c.remove_statistical_outlier(nb_neighbors=nb_neighbors, std_ratio=std_ratio))


def open3d_ror(points, radius, nb_points=16):
    return _open3d(points, lambda c: c.remove_radius_outlier(nb_points=nb_points, radius=radius))


METHODS = {"ours": ours, "meshlab_loop": meshlab_loop, "pcl_sor": pcl_sor, "pcl_ror": pcl_ror,
           "open3d_sor": open3d_sor, "open3d_ror": open3d_ror}

# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
"""LAS/LAZ through laspy, keeping the file's scales, offsets and per-point attributes.

Coordinates travel as float64 (what pymeshlab's double build stores), so georeferenced clouds keep
their precision; on writing, laspy quantizes them back with the input's own scale and offset.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

LAS_SUFFIXES = (".las", ".laz")


def is_las(path: str | Path) -> bool:
    return Path(path).suffix.lower() in LAS_SUFFIXES


def read_las(path: str | Path):
    """``(las, xyz)``: the laspy LasData and its coordinates as an (n, 3) float64 array."""
    import laspy

    try:
        las = laspy.read(str(path))
    except Exception as error:  # laspy raises several types for truncated or foreign files
        raise ValueError(f"{path}: not a readable LAS/LAZ file ({error})") from error
    xyz = np.column_stack([np.asarray(las.x, dtype=np.float64), np.asarray(las.y, dtype=np.float64),
                           np.asarray(las.z, dtype=np.float64)])
    return las, xyz


def write_las(path: str | Path, las, kept: np.ndarray, xyz: np.ndarray) -> None:
    """Writes the points ``kept`` (indices into ``las``) with coordinates ``xyz``, every other
    attribute and the header's scales and offsets unchanged. The suffix picks LAS or LAZ."""
    import laspy

    out = laspy.LasData(las.header, points=las.points[np.asarray(kept, dtype=np.int64)].copy())
    out.x, out.y, out.z = xyz[:, 0], xyz[:, 1], xyz[:, 2]
    out.write(str(path))

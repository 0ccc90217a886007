# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
"""E57 through pye57: every scan with its pose, so that each is cleaned from its own station.

A scan's points are read in its own frame, where a terrestrial scanner stands at the origin; its
pose (a rotation quaternion w, x, y, z and a translation) maps them to the file's frame. Written
back, each scan keeps its name, pose and per-point fields (intensity, colours, row and column),
with cartesian coordinates (pye57 writes them in single precision, in the scan's own frame);
spherical coordinates, which the projection would make stale, points marked invalid (no
coordinates) and scans left with no point are left out.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

E57_SUFFIX = ".e57"
_COORDINATES = ("cartesianX", "cartesianY", "cartesianZ")
_DROPPED = ("sphericalRange", "sphericalAzimuth", "sphericalElevation", "cartesianInvalidState",
            "sphericalInvalidState")


def is_e57(path: str | Path) -> bool:
    return Path(path).suffix.lower() == E57_SUFFIX


@dataclass
class Scan:
    name: str
    xyz: np.ndarray                 # (n, 3) float64, in the scan's own frame
    fields: dict[str, np.ndarray]   # the other per-point fields, row for row
    rotation: np.ndarray            # unit quaternion w, x, y, z
    translation: np.ndarray

    def _turn(self):
        from scipy.spatial.transform import Rotation

        w, x, y, z = self.rotation
        return Rotation.from_quat([x, y, z, w])

    def to_file_frame(self, xyz: np.ndarray) -> np.ndarray:
        return self._turn().apply(xyz) + self.translation

    def to_scan_frame(self, xyz: np.ndarray) -> np.ndarray:
        return self._turn().inv().apply(np.asarray(xyz, dtype=np.float64) - self.translation)


def read_e57(path: str | Path) -> list[Scan]:
    import pye57

    try:
        file = pye57.E57(str(path))
    except Exception as error:  # libE57Format raises its own types for foreign or truncated files
        raise ValueError(f"{path}: not a readable E57 file ({error})") from error
    scans = []
    for index in range(file.scan_count):
        header = file.get_header(index)
        raw = file.read_scan_raw(index, ignore_unsupported_fields=True)
        if all(name in raw for name in _COORDINATES):
            xyz = np.column_stack([np.asarray(raw[name], dtype=np.float64) for name in _COORDINATES])
            valid = raw.get("cartesianInvalidState", np.zeros(len(xyz))) != 2
        elif "sphericalRange" in raw:
            r, azimuth, elevation = (np.asarray(raw[name], dtype=np.float64) for name in _DROPPED[:3])
            xyz = np.column_stack([r * np.cos(elevation) * np.cos(azimuth), r * np.cos(elevation) * np.sin(azimuth),
                                   r * np.sin(elevation)])
            valid = raw.get("sphericalInvalidState", np.zeros(len(xyz))) == 0
        else:
            raise ValueError(f"{path}: scan {index} has neither cartesian nor spherical coordinates")
        fields = {name: values[valid] for name, values in raw.items() if name not in (*_COORDINATES, *_DROPPED)}
        name = header["name"].value() if header.node.isDefined("name") else f"scan {index + 1}"
        posed = header.has_pose()
        rotation = np.asarray(header.rotation if posed else [1.0, 0.0, 0.0, 0.0], dtype=np.float64)
        translation = np.asarray(header.translation if posed else [0.0, 0.0, 0.0], dtype=np.float64)
        scans.append(Scan(name, xyz[valid], fields, rotation, translation))
    file.close()
    if not scans:
        raise ValueError(f"{path}: the E57 file holds no scan")
    return scans


def write_e57(path: str | Path, scans: list[Scan], kept: list[np.ndarray], xyz: list[np.ndarray]) -> None:
    """Writes each scan's points ``kept[i]`` (row indices) with coordinates ``xyz[i]`` (its own frame),
    its other fields, name and pose."""
    import pye57

    file = pye57.E57(str(path), mode="w")
    try:
        for scan, rows, coordinates in zip(scans, kept, xyz):
            if len(rows) == 0:
                continue  # pye57 cannot write an empty scan
            data = {name: np.ascontiguousarray(coordinates[:, axis]) for axis, name in enumerate(_COORDINATES)}
            data.update({name: np.ascontiguousarray(values[rows]) for name, values in scan.fields.items()})
            file.write_scan_raw(data, name=scan.name, rotation=scan.rotation, translation=scan.translation)
    finally:
        file.close()

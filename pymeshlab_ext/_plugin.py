# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
"""Finds the built MeshLab plugin, loads it into pymeshlab once and binds its filters to MeshSet."""
from __future__ import annotations

import os
from pathlib import Path

import pymeshlab

PLUGIN_FILE = "libfilter_pc_outlier.so"
PLUGIN_ENV = "PYMESHLAB_EXT_PLUGIN"

SELECT_BY_DENSITY = "compute_selection_point_cloud_outliers_by_density"
PLANE_PROJECTION = "apply_coord_point_cloud_plane_projection"
TWO_STAGE = "meshing_remove_point_cloud_outliers_two_stage"
REMOVE_VERTEX_ATTRIBUTES = "meshing_remove_custom_vertex_attributes"
FILTER_NAMES = (SELECT_BY_DENSITY, PLANE_PROJECTION, TWO_STAGE, REMOVE_VERTEX_ATTRIBUTES)

_PACKAGE_DIR = Path(__file__).resolve().parent
_loaded_from: Path | None = None


def candidate_paths() -> list[Path]:
    """Where the plugin is looked for, in order: $PYMESHLAB_EXT_PLUGIN, the package, the repo build."""
    paths = []
    if os.environ.get(PLUGIN_ENV):
        paths.append(Path(os.environ[PLUGIN_ENV]))
    paths.append(_PACKAGE_DIR / "lib" / PLUGIN_FILE)
    paths.append(_PACKAGE_DIR.parent / "build" / "plugin" / PLUGIN_FILE)
    return paths


def plugin_path() -> Path:
    """The plugin file that would be loaded; FileNotFoundError listing the places searched."""
    for path in candidate_paths():
        if path.is_file():
            return path
    searched = "\n  ".join(str(p) for p in candidate_paths())
    raise FileNotFoundError(
        f"the MeshLab plugin {PLUGIN_FILE} was not found; build it with `make build` or set "
        f"{PLUGIN_ENV}. Searched:\n  {searched}")


def load() -> Path:
    """Loads the plugin into pymeshlab (once per process) and binds its filters as MeshSet methods."""
    global _loaded_from
    if _loaded_from is None:
        path = plugin_path()
        if not all(name in pymeshlab.filter_list() for name in FILTER_NAMES):
            pymeshlab.load_plugin(str(path))
        for name in FILTER_NAMES:
            setattr(pymeshlab.MeshSet, name, pymeshlab.bind_function(name))
        _loaded_from = path
    return _loaded_from

# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
"""Two-stage point-cloud outlier removal (Ning et al., PLOS ONE 2018) for PyMeshLab.

Importing the package loads the MeshLab plugin into pymeshlab and binds its filters::

    import pymeshlab, pymeshlab_ext
    ms = pymeshlab.MeshSet()
    ms.load_new_mesh("scan.ply")
    ms.meshing_remove_point_cloud_outliers_two_stage(k_neighbors=50)

Without a built plugin the import warns instead of failing, so that :mod:`pymeshlab_ext.reference`
(pure NumPy/SciPy) stays usable; the filters and pipelines then raise FileNotFoundError.
"""
import warnings

from ._plugin import FILTER_NAMES, PLANE_PROJECTION, SELECT_BY_DENSITY, TWO_STAGE, load, plugin_path
from .pipelines import Pipeline, Step, clean_pipeline, clean_point_cloud, reconstruct_pipeline, save_atomically

__version__ = "0.1.0"

try:
    load()
except FileNotFoundError as missing:
    warnings.warn(str(missing), RuntimeWarning, stacklevel=2)

__all__ = ["FILTER_NAMES", "PLANE_PROJECTION", "SELECT_BY_DENSITY", "TWO_STAGE", "Pipeline", "Step",
           "clean_pipeline", "clean_point_cloud", "reconstruct_pipeline",
           "load", "plugin_path", "save_atomically", "__version__"]

# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
"""Chains of plain pymeshlab filter calls around the outlier removal. No maths here.

A :class:`Pipeline` is a list of :class:`Step` s, each one pymeshlab filter with its parameters in
view; any parameter can be overridden by filter name (:meth:`Pipeline.with_params`). Values that
depend on the cloud (Poisson depth, the density cut) are functions of the MeshSet, resolved when
the step runs. After :meth:`Pipeline.run`, ``ms.save_filter_script(path)`` writes the same chain as
a MeshLab ``.mlx`` script (see :func:`save_filter_script`).
"""
from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Callable

import numpy as np
import pymeshlab

from ._plugin import TWO_STAGE, load
from .reference import DENSITY_SCALES
from .files import write_atomically

DENSITY_SCALE_NAMES = tuple(name.capitalize() for name in DENSITY_SCALES)
"""The plugin's ``density_scale`` choices by name (the core's ``densityScaleName``), in its order."""

MESH_DEPENDENT = ("use_viewpoint", "viewpoint")
"""Parameters whose default comes from the mesh (its camera)."""

OUTLIER_REASON = "outlier_reason"
"""Custom vertex attribute the filters write when they select outliers: why each one is (0 kept)."""
REASON_NAMES = {1: "sparse", 2: "small group", 3: "veil"}

ORIGINAL_INDEX = "original_index"
"""Custom vertex attribute the pipelines add, so that kept points can be traced to the input."""


@dataclass(frozen=True)
class Step:
    """One pymeshlab filter call. ``params`` values may be callables ``f(ms) -> value``; ``when``
    (if given) decides at run time whether the step applies."""

    filter: str
    params: dict[str, Any] = field(default_factory=dict)
    label: str = ""
    when: Callable[[pymeshlab.MeshSet], bool] | None = None

    def resolved(self, ms: pymeshlab.MeshSet) -> dict[str, Any]:
        return {k: (v(ms) if callable(v) else v) for k, v in self.params.items()}


@dataclass
class StepReport:
    """What one step did."""

    label: str
    filter: str
    params: dict[str, Any]
    seconds: float
    vertices_before: int
    vertices_after: int
    faces_before: int
    faces_after: int
    result: dict[str, Any] = field(default_factory=dict)
    skipped: bool = False


@dataclass
class Pipeline:
    name: str
    steps: list[Step]

    def with_params(self, filter_name: str, **overrides) -> "Pipeline":
        """A copy whose steps calling ``filter_name`` get ``overrides``; unknown filters raise."""
        if not any(step.filter == filter_name for step in self.steps):
            raise ValueError(f"pipeline {self.name!r} has no step {filter_name!r}")
        steps = [replace(s, params={**s.params, **overrides}) if s.filter == filter_name else s for s in self.steps]
        return Pipeline(self.name, steps)

    def run(self, ms: pymeshlab.MeshSet, progress: Callable[[int, int, str], None] | None = None,
            after_step: Callable[[Step, pymeshlab.MeshSet], None] | None = None) -> list[StepReport]:
        """Applies every step to the current mesh of ``ms``. ``progress(done, total, label)`` is
        called before each step, ``after_step(step, ms)`` after each applied one."""
        load()
        if ms.mesh_number() == 0 or ms.current_mesh().vertex_number() == 0:
            raise ValueError("the mesh has no vertices")
        reports = []
        for done, step in enumerate(self.steps):
            label = step.label or step.filter
            if progress:
                progress(done, len(self.steps), label)
            mesh = ms.current_mesh()
            before = (mesh.vertex_number(), mesh.face_number())
            if step.when is not None and not step.when(ms):
                reports.append(StepReport(label, step.filter, {}, 0.0, before[0], before[0], before[1], before[1],
                                          skipped=True))
                continue
            params = step.resolved(ms)
            start = time.perf_counter()
            result = ms.apply_filter(step.filter, **params)
            seconds = time.perf_counter() - start
            mesh = ms.current_mesh()
            reports.append(StepReport(label, step.filter, params, seconds, before[0], mesh.vertex_number(),
                                      before[1], mesh.face_number(), dict(result or {})))
            if after_step:
                after_step(step, ms)
        if progress:
            progress(len(self.steps), len(self.steps), "done")
        return reports


def has_faces(ms: pymeshlab.MeshSet) -> bool:
    return ms.current_mesh().face_number() > 0


def poisson_depth(ms: pymeshlab.MeshSet) -> int:
    """An octree depth that fits the cloud: about one cell per point spacing, in [6, 11]."""
    return int(min(11, max(6, math.ceil(math.log2(math.sqrt(ms.current_mesh().vertex_number()))))))


def density_cut(quantile: float) -> Callable[[pymeshlab.MeshSet], float]:
    """The vertex quality (Screened Poisson's sample density) below which ``quantile`` of the
    vertices lie."""
    def cut(ms: pymeshlab.MeshSet) -> float:
        return float(np.quantile(ms.current_mesh().vertex_scalar_array(), quantile))
    return cut


def lowest_quality(ms: pymeshlab.MeshSet) -> float:
    return float(ms.current_mesh().vertex_scalar_array().min())


def two_stage_defaults() -> dict:
    """The two-stage filter's parameters and defaults as the plugin reports them (its C++ core defines
    them once), with ``density_scale`` by name, for a mesh without a camera (with one, ``use_viewpoint``
    and ``viewpoint`` default to it)."""
    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(vertex_matrix=np.zeros((1, 3))))
    values = dict(ms.filter_parameter_values(TWO_STAGE))
    values["density_scale"] = DENSITY_SCALE_NAMES[values["density_scale"]]
    return values


def clean_pipeline(**params) -> Pipeline:
    """Duplicates, both stages in one filter call (one kNN pass; the outliers left selected with pro
    as quality and their reason as the :data:`OUTLIER_REASON` attribute), their deletion, then (on
    meshes) unreferenced vertices. Parameters are those of the two-stage MeshLab filter (see
    :func:`two_stage_defaults`); those not given take the filter's defaults, written into the step,
    except the scanner position, which is passed on only when given so that a mesh with a camera
    keeps its own."""
    known = two_stage_defaults()
    unknown = set(params) - set(known)
    if unknown:
        raise TypeError(f"clean_pipeline: unknown parameters {sorted(unknown)}; known: {sorted(known)}")
    if params.get("density_scale", DENSITY_SCALE_NAMES[0]) not in DENSITY_SCALE_NAMES:
        raise ValueError(f"density_scale must be one of {DENSITY_SCALE_NAMES}, got {params['density_scale']!r}")
    if params.get("delete_outliers") is False:
        raise ValueError("clean_pipeline deletes the outliers; for a first look, run the two-stage filter with "
                         "delete_outliers=False")
    values = {**{k: v for k, v in known.items() if k not in MESH_DEPENDENT}, **params, "delete_outliers": False}
    return Pipeline("clean", [
        Step("meshing_remove_duplicate_vertices", label="remove duplicate vertices"),
        Step(TWO_STAGE, values, label="stages 1 and 2: select outliers, project the rest"),
        Step("meshing_remove_selected_vertices", label="delete the outliers"),
        Step("meshing_remove_unreferenced_vertices", label="remove unreferenced vertices", when=has_faces),
    ])


def reconstruct_pipeline(method: str = "poisson", normal_k: int = 10, density_quantile: float = 0.05,
                         **clean_params) -> Pipeline:
    """clean, normals for point sets (orientation propagated over the neighbour graph), then
    Screened Poisson (depth fitted to the cloud) with its lowest-density vertices removed, or ball
    pivoting."""
    if method not in ("poisson", "ball_pivoting"):
        raise ValueError(f"method must be 'poisson' or 'ball_pivoting', got {method!r}")
    if not 0.0 <= density_quantile < 1.0:
        raise ValueError(f"density_quantile must be in [0, 1), got {density_quantile}")
    steps = list(clean_pipeline(**clean_params).steps)
    steps.append(Step("compute_normal_for_point_clouds", {"k": normal_k, "smoothiter": 0},
                      label="normals for point sets"))
    if method == "poisson":
        steps += [
            Step("generate_surface_reconstruction_screened_poisson", {"depth": poisson_depth, "preclean": True},
                 label="Screened Poisson"),
            Step("compute_selection_by_scalar_per_vertex",
                 {"minq": lowest_quality, "maxq": density_cut(density_quantile), "inclusive": False},
                 label="select low-density Poisson vertices", when=lambda ms: density_quantile > 0),
            Step("meshing_remove_selected_vertices", label="remove low-density Poisson vertices",
                 when=lambda ms: density_quantile > 0),
        ]
    else:
        steps.append(Step("generate_surface_reconstruction_ball_pivoting", {}, label="ball pivoting"))
    return Pipeline(f"reconstruct ({method})", steps)


def clean_point_cloud(ms: pymeshlab.MeshSet, **params) -> list[StepReport]:
    """Runs :func:`clean_pipeline` (with ``params``) on the current mesh of ``ms``."""
    return clean_pipeline(**params).run(ms)


def tag_original_indices(ms: pymeshlab.MeshSet) -> None:
    """Adds the :data:`ORIGINAL_INDEX` vertex attribute, which the filters carry along."""
    mesh = ms.current_mesh()
    mesh.add_vertex_custom_scalar_attribute(np.arange(mesh.vertex_number(), dtype=np.float64), ORIGINAL_INDEX)


def original_indices(ms: pymeshlab.MeshSet) -> np.ndarray:
    return ms.current_mesh().vertex_custom_scalar_attribute_array(ORIGINAL_INDEX).astype(np.int64)


def save_atomically(ms: pymeshlab.MeshSet, path: str | os.PathLike, overwrite: bool = False) -> Path:
    """Saves the current mesh of ``ms`` to ``path`` through :func:`write_atomically`."""
    return write_atomically(path, ms.save_current_mesh, overwrite)


def save_filter_script(ms: pymeshlab.MeshSet, path: str | os.PathLike, overwrite: bool = False) -> Path:
    """Writes the filters applied to ``ms`` as a MeshLab ``.mlx`` script (Filters › Show current
    filter script › Open in the GUI, or :func:`apply_filter_script`)."""
    return write_atomically(path, ms.save_filter_script, overwrite)


def apply_filter_script(ms: pymeshlab.MeshSet, path: str | os.PathLike) -> None:
    """Loads a ``.mlx`` script and applies it to ``ms``."""
    load()
    ms.load_filter_script(str(path))
    ms.apply_filter_script()

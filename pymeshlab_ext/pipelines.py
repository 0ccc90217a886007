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

import hashlib
import math
import os
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Callable

import numpy as np
import pymeshlab

from ._plugin import REMOVE_VERTEX_ATTRIBUTES, TWO_STAGE, load
from .reference import DENSITY_SCALES
from .files import write_atomically
from .orientation import consistent_signs

DENSITY_SCALE_NAMES = tuple(name.capitalize() for name in DENSITY_SCALES)
"""The plugin's ``density_scale`` choices by name (the core's ``densityScaleName``), in its order."""

MESH_DEPENDENT = ("use_viewpoint", "viewpoint")
"""Parameters whose default comes from the mesh (its camera)."""
QUADRIC_GUARD_ONLY = {"plane_guard_factor": 0.0}
"""Stage 2 without the plane guard: under a quadric, the quadric's guard alone decides (the default before it)."""
OWN_FITS_ONLY = {**QUADRIC_GUARD_ONLY, "neighbour_surfaces": False}
"""Stage 2 without the check against the neighbours' surfaces either: each point's own fit decides (the default before
it)."""
OWN_PLANES_ONLY = {**OWN_FITS_ONLY, "thin_parts": False}
"""Stage 2 without the second look either: a point whose own fit fails the guard stays (the default before it)."""
PLANES = {**OWN_PLANES_ONLY, "fit_quadrics": False, "max_surface_variation": 0.02}
"""Stage 2 on planes alone, the guard's bound at 0.02 (the default before quadrics)."""
ONE_PLANE_EVERY_POINT = {**PLANES, "plane_scales": 1, "min_deviation_sigmas": 0.0}
"""Stage 2 on one plane of k neighbours, moving every point the edge guard lets through (before the scales)."""
PAPER_PROJECTION = {**ONE_PLANE_EVERY_POINT, "max_surface_variation": 1.0}
"""Stage 2 as the paper has it: every point onto the plane of its k neighbours (Eq 5–7)."""

OUTLIER_REASON = "outlier_reason"
"""Custom vertex attribute the filters write when they select outliers: why each one is (0 kept)."""
REASON_NAMES = {1: "sparse", 2: "small group", 3: "veil", 4: "among strays"}

ORIGINAL_INDEX = "original_index"
"""Custom vertex attribute the pipelines add, so that kept points can be traced to the input."""


@dataclass(frozen=True)
class Step:
    """One pymeshlab filter call. ``params`` values may be callables ``f(ms) -> value``; ``when``
    (if given) decides at run time whether the step applies; ``prepare`` (if given) runs first."""

    filter: str
    params: dict[str, Any] = field(default_factory=dict)
    label: str = ""
    when: Callable[[pymeshlab.MeshSet], bool] | None = None
    prepare: Callable[[pymeshlab.MeshSet], None] | None = None
    """Called before the filter, to add what it reads that no MeshLab filter computes (a custom
    vertex attribute); a MeshLab script of the chain cannot replay that part."""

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
            start = time.perf_counter()
            if step.prepare is not None:
                step.prepare(ms)
            params = step.resolved(ms)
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


POISSON_DEPTHS = (6, 12)
"""The range of Screened Poisson's octree depth; 12 cells of 1/4096 of the diagonal."""


def poisson_depth(ms: pymeshlab.MeshSet) -> int:
    """An octree depth with about one cell per median local spacing along the cloud's bounding-box
    diagonal, in :data:`POISSON_DEPTHS`. A scan, dense near the scanner and spread over tens of metres,
    gets the depth its near field needs; ⌈log2 √N⌉, the rule before, gave it 8–10 (a third of a
    street scan's points ended farther than 3 noise σ from the mesh)."""
    mesh = ms.current_mesh()
    diagonal = mesh.bounding_box().diagonal()
    lowest, highest = POISSON_DEPTHS
    if not diagonal > 0 or mesh.vertex_number() <= SPACING_NEIGHBORS:
        return lowest
    spacing = max(float(np.median(current_spacing(ms))), diagonal * 2.0 ** -highest)
    return int(min(highest, max(lowest, math.ceil(math.log2(diagonal / spacing)))))


POISSON = "generate_surface_reconstruction_screened_poisson"
"""MeshLab's Screened Poisson, the step :meth:`Pipeline.with_params` names to change its parameters."""
POISSON_POINT_WEIGHT = 40.0
"""Screened Poisson's screening weight (MeshLab's ``pointweight``, 4 by default there): how closely the
surface follows the samples against the smoothness of the indicator function. At 4 the surface rounds off
where the cloud is sampled sparsely (on the box sampled 10× sparser across it, 1 % of the true surface
lay more than 8 noise σ from the mesh; at 40, 6 σ); chosen among 4–80 on the tuning clouds of
benchmarks/reconstruction.py (``--tuning``), where 80 let the mesh follow the noise more."""


SUPPORT = "support_gap"
"""Vertex attribute of a reconstructed mesh: how far the cloud it was made from is, in the cloud's
own local spacings (see :func:`support_gap`)."""
MIN_PIECE_POINTS = 100
"""A separate piece of a reconstruction nearest to fewer cloud points than this is a bubble around
strays, not a surface (the cleaning's first group-size default)."""
SPACING_NEIGHBORS = 6
"""A point's local spacing is its mean distance to this many nearest neighbours of the cloud; a
vertex is supported by this many cloud points."""


def _spacing_and_tree(points: np.ndarray):
    """Each point's local spacing (mean distance to its SPACING_NEIGHBORS nearest) and the kd-tree
    that found it, for further queries on the same cloud."""
    from scipy.spatial import cKDTree

    tree = cKDTree(points)
    return tree.query(points, k=SPACING_NEIGHBORS + 1)[0][:, 1:].mean(axis=1), tree


def local_spacing(points: np.ndarray) -> np.ndarray:
    return _spacing_and_tree(points)[0]


def support_gap(points: np.ndarray, vertices: np.ndarray) -> np.ndarray:
    """For each vertex, the distance to its SPACING_NEIGHBORS-th nearest of ``points`` over the
    smallest local spacing among those points: about 2 where the surface passes through the samples,
    whatever their density; large where it bridges a hole, closes an unseen side or wraps a lone
    stray (one point near, the others at the surface's spacing far away)."""
    spacing, tree = _spacing_and_tree(points)
    distance, nearest = tree.query(vertices, k=SPACING_NEIGHBORS)
    return distance[:, -1] / np.maximum(spacing[nearest].min(axis=1), np.finfo(float).tiny)


def supported_gap(points: np.ndarray, vertices: np.ndarray, faces: np.ndarray, max_gap: float,
                  min_piece_points: int) -> np.ndarray:
    """:func:`support_gap`, made infinite for the vertices that would be left in no face, or in a
    separate piece of the trimmed mesh that fewer than ``min_piece_points`` cloud points are nearest
    to: the bubble Screened Poisson wraps around a small group of strays the cleaning kept."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    gap = support_gap(points, vertices)
    faces = faces[(gap[faces] <= max_gap).all(axis=1)]
    in_face = np.zeros(len(vertices), dtype=bool)
    in_face[faces.ravel()] = True
    gap[~in_face] = np.inf
    if min_piece_points > 0 and len(faces):
        edges = np.vstack([faces[:, [0, 1]], faces[:, [1, 2]]])
        graph = coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(len(vertices),) * 2)
        piece = connected_components(graph, directed=False)[1]
        kept = np.flatnonzero(in_face)
        nearest = kept[cKDTree(vertices[kept]).query(points)[1]]
        support = np.bincount(piece[nearest], minlength=piece.max() + 1)
        gap[support[piece] < min_piece_points] = np.inf
    return gap


def add_support_gap(ms: pymeshlab.MeshSet, max_gap: float, min_piece_points: int,
                    from_own_points: bool = False) -> None:
    """Adds :data:`SUPPORT` (:func:`supported_gap`) to the current mesh, just reconstructed from a
    cloud: the mesh before it in ``ms`` (Screened Poisson makes a new mesh), or its own vertices
    (ball pivoting joins the cloud's points)."""
    mesh = ms.current_mesh()
    if from_own_points:
        cloud = mesh.vertex_matrix()
    else:
        before = [i for i in range(ms.current_mesh_id()) if ms.mesh_id_exists(i)]
        if not before:
            raise ValueError("the reconstructed mesh has no cloud before it in the MeshSet to be measured against")
        cloud = ms.mesh(before[-1]).vertex_matrix()
    gap = supported_gap(cloud, mesh.vertex_matrix(), mesh.face_matrix(), max_gap, min_piece_points)
    mesh.add_vertex_custom_scalar_attribute(np.minimum(gap, np.finfo(np.float64).max), SUPPORT)


NORMAL_SIGN = "normal_sign"
"""Vertex attribute of a cloud with normals: ±1, the flip that orients its normal consistently with
its neighbours' across thin parts (see :func:`.orientation.consistent_signs`)."""


def add_normal_signs(ms: pymeshlab.MeshSet, k: int) -> None:
    """Adds :data:`NORMAL_SIGN` to the current mesh, a cloud with normals."""
    mesh = ms.current_mesh()
    signs = consistent_signs(mesh.vertex_matrix(), mesh.vertex_normal_matrix(), k)
    mesh.add_vertex_custom_scalar_attribute(signs, NORMAL_SIGN)


def cloud_coverage(points: np.ndarray, vertices: np.ndarray, faces: np.ndarray, far: float = 3.0) -> dict:
    """What a reconstruction leaves out, measured without a truth: the share of the cloud's points
    farther than ``far`` local spacings from the mesh (a hole cut or not closed where there were
    samples) and the 99th percentile of that distance, in local spacings."""
    if len(faces) == 0:
        return {"cloud_off_mesh_share": 1.0, "cloud_to_mesh_p99_spacings": float("inf")}
    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(vertex_matrix=vertices, face_matrix=faces))
    ms.add_mesh(pymeshlab.Mesh(vertex_matrix=points))
    ms.compute_scalar_by_distance_from_another_mesh_per_vertex(
        measuremesh=1, refmesh=0, signeddist=False, maxdist=pymeshlab.PureValue(10 * ms.mesh(0).bounding_box().diagonal()))
    gap = ms.mesh(1).vertex_scalar_array() / np.maximum(local_spacing(points), np.finfo(float).tiny)
    return {"cloud_off_mesh_share": float(np.mean(gap > far)), "cloud_to_mesh_p99_spacings": float(np.percentile(gap, 99))}


BALL_SPACING_PERCENTILES = (50, 90)


def current_spacing(ms: pymeshlab.MeshSet) -> np.ndarray:
    """:func:`local_spacing` of the current mesh's vertices, computed once per cloud (ball pivoting's
    passes read the same one). Keyed by the coordinates themselves, so another cloud of the same size,
    in a MeshSet that reuses a freed one's id, never reads a stale spacing."""
    points = ms.current_mesh().vertex_matrix()
    key = hashlib.blake2b(np.ascontiguousarray(points).tobytes(), digest_size=16).digest()
    if _last_spacing.get("key") != key:
        _last_spacing.update(key=key, spacing=local_spacing(points))
    return _last_spacing["spacing"]


_last_spacing: dict = {}


def ball_radius(percentile: float) -> Callable[[pymeshlab.MeshSet], pymeshlab.PureValue]:
    """Twice the ``percentile`` of the current cloud's local spacings, as ball pivoting's radius."""
    def radius(ms: pymeshlab.MeshSet) -> pymeshlab.PureValue:
        return pymeshlab.PureValue(float(2.0 * np.percentile(current_spacing(ms), percentile)))
    return radius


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
        Step(TWO_STAGE, values, label="select outliers, project the rest"),
        Step("meshing_remove_selected_vertices", label="delete the outliers"),
        Step("meshing_remove_unreferenced_vertices", label="remove unreferenced vertices", when=has_faces),
    ])


def reconstruct_pipeline(method: str = "poisson", normal_k: int = 10, max_gap: float = 4.0,
                         min_piece_points: int = MIN_PIECE_POINTS, orient_sheets: bool = True,
                         point_weight: float = POISSON_POINT_WEIGHT, **clean_params) -> Pipeline:
    """clean, normals for point sets (orientation propagated over the neighbour graph), their
    orientation made consistent across thin parts (``orient_sheets``, :mod:`.orientation`), then
    Screened Poisson (depth fitted to the cloud, screening weight ``point_weight``: 0 turns the
    screening off) or ball pivoting, then the removal of what the data
    do not support, whatever the sampling density (:func:`supported_gap`): the mesh's vertices
    farther than ``max_gap`` local spacings from the cleaned cloud, and separate pieces fewer than
    ``min_piece_points`` cloud points are nearest to (``max_gap`` 0 keeps everything)."""
    if method not in ("poisson", "ball_pivoting"):
        raise ValueError(f"method must be 'poisson' or 'ball_pivoting', got {method!r}")
    if not max_gap >= 0.0:
        raise ValueError(f"max_gap must be >= 0 (local spacings; 0 = no trim), got {max_gap}")
    if min_piece_points < 0:
        raise ValueError(f"min_piece_points must be >= 0, got {min_piece_points}")
    if not point_weight >= 0.0:
        raise ValueError(f"point_weight must be >= 0 (Screened Poisson's screening weight), got {point_weight}")
    steps = list(clean_pipeline(**clean_params).steps)
    steps.append(Step("compute_normal_for_point_clouds", {"k": normal_k, "smoothiter": 0},
                      label="normals for point sets"))
    if orient_sheets:
        steps.append(Step("compute_normal_by_function_per_vertex",
                          {axis: f"n{axis}*{NORMAL_SIGN}" for axis in "xyz"},
                          label="orient the normals along each sheet",
                          prepare=lambda ms: add_normal_signs(ms, normal_k)))
    if method == "poisson":
        steps.append(Step(POISSON, {"depth": poisson_depth, "pointweight": point_weight, "preclean": True},
                          label="Screened Poisson"))
    else:
        # Balls of twice the cloud's local spacing at its median and 90th percentile, the second pass
        # growing the faces of the first: sparse parts get closed too (a 99th-percentile pass bridged
        # strays on the ×30 box of benchmarks/reconstruction.py).
        for percentile in BALL_SPACING_PERCENTILES:
            steps.append(Step("generate_surface_reconstruction_ball_pivoting",
                              {"ballradius": ball_radius(percentile), "deletefaces": False},
                              label=f"ball pivoting (2 × p{percentile} spacing)"))
    trimming = lambda ms: max_gap > 0  # noqa: E731
    steps += [
        Step("compute_selection_by_condition_per_vertex", {"condselect": f"{SUPPORT} > {max_gap:g}"},
             label="select what the cloud does not support", when=trimming,
             prepare=lambda ms: add_support_gap(ms, max_gap, min_piece_points,
                                                from_own_points=method == "ball_pivoting")),
        Step("meshing_remove_selected_vertices", label="remove it", when=trimming),
    ]
    return Pipeline(f"reconstruct ({method})", steps)


def clean_point_cloud(ms: pymeshlab.MeshSet, **params) -> list[StepReport]:
    """Runs :func:`clean_pipeline` (with ``params``) on the current mesh of ``ms``."""
    return clean_pipeline(**params).run(ms)


def tag_original_indices(ms: pymeshlab.MeshSet) -> None:
    """Adds the :data:`ORIGINAL_INDEX` vertex attribute, which the filters carry along."""
    mesh = ms.current_mesh()
    mesh.add_vertex_custom_scalar_attribute(np.arange(mesh.vertex_number(), dtype=np.float64), ORIGINAL_INDEX)


def free_custom_attributes(ms: pymeshlab.MeshSet) -> None:
    """Deletes the current mesh's custom per-vertex attributes (:data:`ORIGINAL_INDEX`,
    :data:`OUTLIER_REASON`, the tiled runner's) once they are read: MeshLab 2025.07 (VCG) never frees a
    mesh's attributes, not even with the mesh, so a process that cleans many clouds would keep them all."""
    ms.apply_filter(REMOVE_VERTEX_ATTRIBUTES)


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

# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
"""Clouds larger than one process: cleaned in tiles with halos, on Dask, with the one-process result.

The cloud (one file or many, LAS/LAZ read in chunks) is cut into square tiles of ``tile_size`` in x
and y, written to a work folder. Each tile is then cleaned together with a halo of its neighbours'
points, and only its own points are kept:

1. stage 1 (duplicates, then ``compute_selection_point_cloud_outliers_by_density``) on the tile and
   its halo. Each point carries its distance to the edge of what was loaded (the ``tile_margin``
   attribute); the filter says which points' results are the whole cloud's (``tile_exact``: their
   neighbours, their neighbours' neighbours and their small group all lie nearer). The halo starts at
   a few k-th neighbour distances of the tile's own points and doubles until every own point is exact,
   but for a few strays far from everything (``LATE_SHARE``): those are judged late, once every tile is
   cleaned, in one window around those of a block of tiles (``BLOCK``), each run loading only their
   neighbourhoods and scoring the neighbours their decisions read.
2. stage 2 (``apply_coord_point_cloud_plane_projection``) on the points every tile kept, the tile's
   and its halo's, with the guard open, the same check on the planes' neighbours and halo doubling;
   the planes that read beyond the halo are fitted late, a block of tiles at a time.
3. the guard: the whole cloud's median surface variation, and that of the planes under quadrics for the
   plane guard, selected exactly from all tiles (radix selection on the values' bits, 16 bits a round),
   then each tile's points move where their plane is flat enough, and the tile is written.

What is not local in the method is combined so: small groups are judged in the window that holds
them whole (a window never spares its largest component, which the whole cloud would spare only if
it were smaller than ``min_component_size``: checked, the run refuses such a cloud); the automatic δ
of the Surroundings scale is the same for every cloud; the guard's median is selected across tiles.
Scales whose δ or d̄ is a median or mean over the cloud (Global; automatic δ with the others) and the
viewpoint test (its angular step is a median) are refused: give δ, or run in one process. The scanner
position is not estimated either (a fit over the whole cloud): a tiled run equals the one-process run
with ``estimate_viewpoint=False``.

Every file is written through a temporary one and renamed; a rerun with the same inputs and
parameters skips what is already done; a task lost with its worker is recomputed by Dask.
"""
from __future__ import annotations

import hashlib
import json
import math
import os
import resource
import shutil
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable, Iterable, Iterator

import numpy as np

from . import las_io, memory
from ._plugin import TWO_STAGE
from .pipelines import REASON_NAMES

LAS_CHUNK_POINTS = 2_000_000
"""LAS/LAZ inputs are read this many points at a time, so no process holds a whole input."""
HALO_NEIGHBOR_DISTANCES = 3.0
"""The first halo is this many times the largest k-th neighbour distance of a sample of the tile's points
(a point's pro reads its k neighbours and the nearest few of theirs)."""
HALO_SAMPLE = 2000
COMPANY_BAND_DISTANCES = 1.5
"""The band stage 1 scores reaches at least this many times the largest k-th neighbour distance of the sample:
a point that may lie among strays reads whether its k neighbours are kept."""
HALO_THINNED = 200_000
LATE_SHARE = 0.01
"""When at most this share of a tile's points reached beyond its halo (strays far from everything), they are
judged in windows of their own rather than the tile again with a wider halo."""
LATE_WINDOW_REACHES = 2.2
"""A late window holds the points within this many times the widest reach of its late points' searches: since a
point inside a volume of kept points stays (pco::kInsideVolume…), a stray's decision reads its neighbours'
verdicts, each of which reads as far again (two reaches and a tenth). On an interior tile of the benchmark's survey
its 1 529 late points take 8.7 s on one thread with 2.2, 14.5 s with 1.6 and 18.8 s with 1.2, where more of them
need a window twice as wide (a throwaway sweep over _late_stage1 on tile 55 of benchmarks/tiled.py's survey)."""
BLOCK = 2
"""The passes after the clean (BLOCK_PASSES: late points, late planes, second looks) run for blocks of this many
tiles by this many at a time: a window reaches as far around each block as around one tile, so that it loads fewer
points per point it is for."""
BLOCK_PASSES = ("late", "planes", "second looks")
REFIT_WINDOW_POINTS = 3_000_000
"""A late planes' window of more points than this is cut into one per tile of the planes: the projection keeps some
400 bytes per point of its window (planes of tiles 54, 55, 66 and 67 of benchmarks/tiled.py's survey in one window
of 6.0 M points: a 3.69 GB peak, against 1.95 GB for tile 55's widest, of 3.1 M points)."""
LATE_FIRST_LAYERS = 2
"""A late window's first run scores its late points' neighbours and theirs (this many layers) and loads only their
neighbourhoods (_Neighbourhoods.balls). On the interior tile above it judged 1 477 of the 1 529 late points over
0.20 M of the window's 4.47 M points (1.2 s), and one more layer around the 52 left judged them (0.25 M points):
8.7 s for all. Three layers from the start took 9.5 s; the whole window with two layers scored, 13.1 s."""
LATE_LAYERS = 2
"""After its first run (LATE_FIRST_LAYERS), a late window scores one layer more around the late points left inexact,
up to this many times; then it loads all it holds around those left, as many layers scored, then all of it scored
(those left go to a wider window): a small group's search for a part to attach to can read beyond its neighbourhoods
(2 of tile 1's 1 193 late points on the benchmark's survey, which widened their window to the whole survey when the
runs stopped at the neighbourhoods), and the pro a stray's decision reads can spread through its whole window."""
NEAR_CELLS = 32
"""Windows around scattered points measure distances from cells of their radius over this, not from each point:
one search a cell, for margins at most two half diagonals (5 % of the radius) short of the exact ones, within
the tenth a late window is given beyond the reach it needs."""
MARGIN_ATTRIBUTE, HALO_ATTRIBUTE = "tile_margin", "tile_halo"
EXACT_ATTRIBUTE, REACH_ATTRIBUTE = "tile_exact", "tile_reach"
PLANE_EXACT_ATTRIBUTE = "tile_plane_exact"
SHEET_EXACT_ATTRIBUTE = "tile_sheet_exact"
VARIATION_ATTRIBUTE = "plane_variation"
PLANE_VARIATION_ATTRIBUTE = "plane_guard_variation"
SHEET_ATTRIBUTES = ("thin_part_x", "thin_part_y", "thin_part_z")
"""Where the filters' second look at thin parts sends each vertex whose plane fails the whole cloud's guard."""
LOADED_INDEX = "loaded_index"
WORK_LAYOUT = 2
"""The work folder's files as this version writes them (2: the late points' reasons in late patches of their own, a
pass after the clean): a folder of another layout starts over."""


@dataclass(frozen=True)
class Grid:
    """Square tiles of ``size`` over the cloud's x–y bounds ``low`` to ``high``."""

    low: tuple[float, float]
    high: tuple[float, float]
    size: float

    @property
    def shape(self) -> tuple[int, int]:
        return tuple(max(1, math.ceil((h - l) / self.size)) for l, h in zip(self.low, self.high))

    def tile_of(self, xy: np.ndarray) -> np.ndarray:
        """Each point's tile as one number, ix * ny + iy."""
        nx, ny = self.shape
        ix = np.clip(((xy[:, 0] - self.low[0]) // self.size).astype(np.int64), 0, nx - 1)
        iy = np.clip(((xy[:, 1] - self.low[1]) // self.size).astype(np.int64), 0, ny - 1)
        return ix * ny + iy

    def box(self, tile: int) -> tuple[float, float, float, float]:
        """x0, x1, y0, y1 of a tile; the last row and column reach the cloud's bounds."""
        nx, ny = self.shape
        ix, iy = divmod(tile, ny)
        x0, y0 = self.low[0] + ix * self.size, self.low[1] + iy * self.size
        x1 = self.high[0] if ix == nx - 1 else x0 + self.size
        y1 = self.high[1] if iy == ny - 1 else y0 + self.size
        return x0, x1, y0, y1

    def block_of(self, tile: int, side: int) -> int:
        """The block of ``side`` × ``side`` tiles that holds ``tile``, as one number."""
        ix, iy = divmod(tile, self.shape[1])
        return ix // side * math.ceil(self.shape[1] / side) + iy // side

    def tiles_near(self, tile: int, halo: float) -> list[int]:
        """The tiles that hold points within ``halo`` of ``tile`` (itself included)."""
        nx, ny = self.shape
        ix, iy = divmod(tile, ny)
        reach = math.ceil(halo / self.size)
        return [jx * ny + jy for jx in range(max(0, ix - reach), min(nx, ix + reach + 1))
                for jy in range(max(0, iy - reach), min(ny, iy + reach + 1))]

    def margins(self, tile: int, halo: float, xy: np.ndarray) -> np.ndarray:
        """Each point's distance to the edge of the tile's box grown by ``halo``, where the cloud goes on
        beyond it (infinity on the sides where the grown box holds the cloud's bounds)."""
        x0, x1, y0, y1 = self.box(tile)
        margin = np.full(len(xy), np.inf)
        for value, edge, inward, open_side in ((xy[:, 0], x0 - halo, 1, x0 - halo <= self.low[0]),
                                               (xy[:, 0], x1 + halo, -1, x1 + halo >= self.high[0]),
                                               (xy[:, 1], y0 - halo, 1, y0 - halo <= self.low[1]),
                                               (xy[:, 1], y1 + halo, -1, y1 + halo >= self.high[1])):
            if not open_side:
                np.minimum(margin, inward * (value - edge), out=margin)
        return margin

    def within(self, tile: int, halo: float, xy: np.ndarray) -> np.ndarray:
        x0, x1, y0, y1 = self.box(tile)
        return ((xy[:, 0] >= x0 - halo) & (xy[:, 0] <= x1 + halo) & (xy[:, 1] >= y0 - halo)
                & (xy[:, 1] <= y1 + halo))


@dataclass
class TiledRun:
    """What a tiled run did, for the report."""

    inputs: list[str]
    output: str
    work: str
    tile_size: float
    tiles: int
    points: int
    kept: int
    reasons: dict[str, int]
    duplicates: int
    projected: int
    guard: float | None
    plane_guard: float | None  # the plane guard's bound (infinite without it)
    halos: list[float]
    bands: list[float]
    reruns: int
    late_points: int  # points whose stage 1 reached beyond their tile's halo, judged in windows of their own
    late_planes: int  # kept points whose plane reached beyond their tile's band, fitted after every tile's stage 1
    late_sheets: int  # kept points failing the guard whose second look read a plane beyond the band: looked at last
    seconds: dict[str, float]
    peak_worker_bytes: int
    worker_processes: int
    outputs: list[str] = field(default_factory=list)

    @property
    def points_per_second(self) -> float:
        return self.points / max(sum(self.seconds.values()), 1e-9)


# -- files -------------------------------------------------------------------------------------------


def _save(path: Path, **arrays) -> None:
    """np.savez through a temporary file in the same folder, renamed when complete."""
    path.parent.mkdir(parents=True, exist_ok=True)
    temporary = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(temporary, "wb") as handle:
        np.savez(handle, **arrays)
    os.replace(temporary, path)


def _tile_name(tile: int) -> str:
    return f"tile{tile:06d}"


def _own_points(work: Path, tile: int, fields=("xyz", "ids")) -> dict[str, np.ndarray]:
    """A tile's points from all the fragments the split wrote, in the cloud's order."""
    parts = sorted((work / "points" / _tile_name(tile)).glob("*.npz"))
    loaded = [np.load(part) for part in parts]
    out = {name: np.concatenate([part[name] for part in loaded]) if loaded else None for name in fields}
    if out["ids"] is None:
        return {"xyz": np.empty((0, 3)), "ids": np.empty(0, np.int64), **{n: None for n in fields[2:]}}
    if np.any(np.diff(out["ids"]) < 0):  # the parts are written in the cloud's order: rarely needed
        order = np.argsort(out["ids"], kind="stable")
        out = {name: values[order] for name, values in out.items()}
    return out


# -- the split ---------------------------------------------------------------------------------------


def _read_parts(path: Path) -> list[tuple[int, int]]:
    """(start, count) chunks of one input: LAS/LAZ in chunks, other formats whole."""
    if las_io.is_las(path):
        import laspy

        with laspy.open(str(path)) as reader:
            n = reader.header.point_count
        return [(start, min(LAS_CHUNK_POINTS, n - start)) for start in range(0, n, LAS_CHUNK_POINTS)] or [(0, 0)]
    return [(0, -1)]


def _read_chunk(path: Path, start: int, count: int):
    """xyz (and the LAS records) of one chunk."""
    if las_io.is_las(path):
        import laspy

        with laspy.open(str(path)) as reader:
            reader.seek(start)
            chunk = reader.read_points(count)
        xyz = np.column_stack([np.asarray(chunk.x, dtype=np.float64), np.asarray(chunk.y, dtype=np.float64),
                               np.asarray(chunk.z, dtype=np.float64)])
        return xyz, chunk.array
    import pymeshlab

    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(str(path))
    return ms.current_mesh().vertex_matrix(), None


def _bounds_task(path: str, start: int, count: int) -> tuple[int, list[float], list[float]]:
    xyz, _ = _read_chunk(Path(path), start, count)
    if len(xyz) == 0:
        return 0, [np.inf, np.inf], [-np.inf, -np.inf]
    if not np.isfinite(xyz).all():
        raise ValueError(f"{path}: non-finite coordinates")
    return len(xyz), xyz[:, :2].min(axis=0).tolist(), xyz[:, :2].max(axis=0).tolist()


def _split_task(path: str, start: int, count: int, first_id: int, part: int, grid: Grid, work: str) -> None:
    xyz, records = _read_chunk(Path(path), start, count)
    tiles = grid.tile_of(xyz)
    ids = first_id + np.arange(len(xyz), dtype=np.int64)
    order = np.argsort(tiles, kind="stable")
    bounds = np.searchsorted(tiles[order], np.arange(grid.shape[0] * grid.shape[1] + 1))
    for tile in np.flatnonzero(np.diff(bounds)):
        rows = order[bounds[tile]:bounds[tile + 1]]
        arrays = {"xyz": xyz[rows], "ids": ids[rows]}
        if records is not None:
            arrays["records"] = records[rows]
        _save(Path(work) / "points" / _tile_name(int(tile)) / f"part{part:06d}.npz", **arrays)


# -- the tile passes ---------------------------------------------------------------------------------


def _peak_bytes() -> int:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def _window(grid: Grid, tile: int, halo: float, load: Callable[[int], dict]) -> dict[str, np.ndarray]:
    """The tile's points and those of its neighbours within ``halo``, in the cloud's order, with their
    margins and which are the tile's own."""
    xyz, ids, own = [], [], []
    for other in grid.tiles_near(tile, halo):
        points = load(other)
        if points["ids"] is None or len(points["ids"]) == 0:
            continue
        inside = np.ones(len(points["ids"]), bool) if other == tile else grid.within(tile, halo, points["xyz"])
        xyz.append(points["xyz"][inside])
        ids.append(points["ids"][inside])
        own.append(np.full(int(inside.sum()), other == tile))
    xyz, ids, own = (np.concatenate(a) for a in (xyz, ids, own)) if xyz else (np.empty((0, 3)), np.empty(0, np.int64),
                                                                             np.empty(0, bool))
    order = np.argsort(ids, kind="stable")
    xyz, ids, own = xyz[order], ids[order], own[order]
    return {"xyz": xyz, "ids": ids, "own": own, "margin": grid.margins(tile, halo, xyz)}


def _first_halos(xyz: np.ndarray, k: int, plane_neighbours: int, grid: Grid) -> tuple[float, float]:
    """The first halo and band of a tile, estimated on a sample of its points: the halo HALO_NEIGHBOR_DISTANCES
    times the 99th percentile of their k-th neighbour distances (a point's pro reads its k neighbours and
    the nearest few of theirs; the strays beyond are judged late, ``_late_stage1``); the band, whose points stage 1
    scores so that stage 2 and the share of strays around a point know which are kept, as many times the 99.9th
    percentile of the distance to the neighbour the widest plane reads, and at least COMPANY_BAND_DISTANCES times
    that of the k-th. In a tile of more than
    HALO_THINNED points, the distances are those to the (k × share)-th neighbour among a random share of
    HALO_THINNED of them: about the same, at a fraction of the cost. Estimates only: each tile's run
    checks every point."""
    from scipy.spatial import cKDTree

    rng = np.random.default_rng(0)
    share = min(1.0, HALO_THINNED / max(len(xyz), 1))
    thinned = xyz[rng.random(len(xyz)) < share] if share < 1 else xyz
    ranks = [max(1, math.ceil(r * share)) for r in (k, plane_neighbours)]
    if len(thinned) <= max(ranks):
        return grid.size, grid.size
    sample = thinned[rng.choice(len(thinned), min(HALO_SAMPLE, len(thinned)), replace=False)]
    distance = cKDTree(thinned).query(sample, k=max(ranks) + 1)[0]
    halo = HALO_NEIGHBOR_DISTANCES * np.percentile(distance[:, ranks[0]], 99)
    band = HALO_NEIGHBOR_DISTANCES * np.percentile(distance[:, ranks[1]], 99.9) if plane_neighbours else 0.0
    band = max(band, COMPANY_BAND_DISTANCES * np.percentile(distance[:, ranks[0]], 99.9))
    return float(halo), float(min(halo, band))


def _wider_halo(grid: Grid, tile: int, halo: float, xyz: np.ndarray, reach: np.ndarray) -> float:
    """The halo that holds what the inexact points ``xyz`` looked at (``reach``, as far as this window
    let them see), at least a quarter wider."""
    needed = np.max(reach - grid.margins(tile, 0.0, xyz[:, :2]), initial=0.0)
    return float(max(1.1 * needed, 1.25 * halo))


def _remembered(load: Callable[[int], dict]) -> Callable[[int], dict]:
    """``load``, reading each tile once: windows widened again and again read the same tiles."""
    loaded: dict[int, dict] = {}

    def remembered(tile: int) -> dict:
        if tile not in loaded:
            loaded[tile] = load(tile)
        return loaded[tile]
    return remembered


def _mesh_set(window: dict, role: np.ndarray):
    import pymeshlab

    from ._plugin import load

    load()
    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(vertex_matrix=window["xyz"]))
    mesh = ms.current_mesh()
    mesh.add_vertex_custom_scalar_attribute(np.arange(len(window["xyz"]), dtype=np.float64), LOADED_INDEX)
    mesh.add_vertex_custom_scalar_attribute(np.minimum(window["margin"], np.finfo(np.float64).max), MARGIN_ATTRIBUTE)
    mesh.add_vertex_custom_scalar_attribute(role.astype(np.float64), HALO_ATTRIBUTE)
    return ms


def _free_attributes(ms) -> None:
    """A window mesh's attributes, once read (without, each window stays in the worker's memory: 0.1–0.2 GiB
    a tile)."""
    if ms is not None:
        from .pipelines import free_custom_attributes

        free_custom_attributes(ms)


def _whole_cloud(grid: Grid, halo: float) -> bool:
    return halo >= max(grid.high[0] - grid.low[0], grid.high[1] - grid.low[1])


OWN, SCORED, NEIGHBOUR = 0, 1, 2
"""What a window's point is for (the core's WindowRole): the tile's own; a halo point stage 1 scores
(stage 2 reads whether it is kept); a neighbour only."""


def _clean_tile_task(tile: int, grid: Grid, work: str, params: dict) -> dict:
    """Duplicates, then both stages (``meshing_remove_point_cloud_outliers_two_stage``, outliers kept
    selected, the guard left open) on the tile and a halo wide enough that every own point is exact.
    Writes each own point's reason, and for the kept ones the projected position, its plane's surface
    variation, which the guard compares once the whole cloud's median is known, and where it goes when its
    plane fails the guard (the second look at thin parts)."""
    memory.release_freed_memory()
    work_path = Path(work)
    own = _own_points(work_path, tile)
    k = params["k_neighbors"]
    plane_neighbours = params["plane_k_neighbors"] * params["plane_scales"] if params["project"] else 0
    halo, band = _first_halos(own["xyz"], k, plane_neighbours, grid)
    reruns = 0
    late = np.zeros(0, np.int64)  # own points whose stage 1 reached beyond the halo
    # The halo's points beyond the band serve as neighbours only (cheap), unless a small group of the
    # tile or a plane reaches into points that no own point had as a neighbour: then all are scored.
    all_scored = False
    ms = None
    load = _remembered(lambda t: own if t == tile else _own_points(work_path, t))
    while True:
        window = _window(grid, tile, halo, load)
        whole = _whole_cloud(grid, halo)
        role = np.where(window["own"], OWN, np.where(all_scored | grid.within(tile, band, window["xyz"]), SCORED,
                                                     NEIGHBOUR))
        if len(window["ids"]) > max(k, plane_neighbours) or whole:
            _free_attributes(ms)
            ms = _mesh_set(window, role)
            ms.apply_filter("meshing_remove_duplicate_vertices")
            mesh = ms.current_mesh()
            rows = mesh.vertex_custom_scalar_attribute_array(LOADED_INDEX).astype(np.int64)
            if len(rows) > max(k, plane_neighbours):
                result = ms.apply_filter(TWO_STAGE, **params, delete_outliers=False, use_viewpoint=False)
                mine = window["own"][rows]
                exact = mesh.vertex_custom_scalar_attribute_array(EXACT_ATTRIBUTE)[mine] > 0
                # Stage 2 reads fewer neighbours when fewer points are kept: only in the whole cloud.
                enough_kept = result["stage1_vertex_number"] > plane_neighbours
                if (exact.all() and (enough_kept or whole)) or (whole and all_scored):
                    break
                if not enough_kept:
                    halo *= 2.0
                    reruns += 1
                    continue
                reach = mesh.vertex_custom_scalar_attribute_array(REACH_ATTRIBUTE)[mine][~exact]
                if (~exact).sum() <= LATE_SHARE * len(exact):  # a few strays: judged in windows of their own
                    late = np.searchsorted(own["ids"], window["ids"][rows[mine]][~exact])
                    break
                if (reach >= window["margin"][rows[mine]][~exact]).any():  # stage 1 looked beyond the halo
                    halo = _wider_halo(grid, tile, halo, window["xyz"][rows[mine]][~exact], reach)
                elif not all_scored:  # a small group reaches into the neighbours-only points
                    all_scored = True
                else:
                    halo *= 1.5
                reruns += 1
                continue
            if whole:
                raise ValueError(f"the cloud has {len(rows)} distinct points, too few for k_neighbors = {k} "
                                 f"and {plane_neighbours} plane neighbours")
        halo *= 2.0
        reruns += 1
    mine = window["own"][rows]
    position = np.searchsorted(own["ids"], window["ids"][rows[mine]])
    duplicate = np.ones(len(own["ids"]), bool)
    duplicate[position] = False
    reason = np.zeros(len(own["ids"]), np.int8)
    reason[position] = mesh.vertex_custom_scalar_attribute_array("outlier_reason")[mine].astype(np.int8)
    moved = own["xyz"].copy()
    moved[position] = mesh.vertex_matrix()[mine]
    variation = np.full(len(own["ids"]), np.nan)
    plane_variation = np.full(len(own["ids"]), np.nan)
    sheet = own["xyz"].copy()
    pending = np.zeros(len(own["ids"]), bool)  # kept points whose plane reached beyond the band
    # Kept points whose own plane is exact but whose second look read a plane beyond the band: taken again, once the
    # guard is known, where the plane fails it (_sheets_task).
    sheet_pending = np.zeros(len(own["ids"]), bool)
    if params["project"]:
        variation[position] = mesh.vertex_custom_scalar_attribute_array(VARIATION_ATTRIBUTE)[mine]
        plane_variation[position] = mesh.vertex_custom_scalar_attribute_array(PLANE_VARIATION_ATTRIBUTE)[mine]
        sheet[position] = _sheet_targets(mesh, params)[mine]
        plane_exact = mesh.vertex_custom_scalar_attribute_array(PLANE_EXACT_ATTRIBUTE)[mine] > 0
        pending[position] = (reason[position] == 0) & ~plane_exact
        if params["thin_parts"]:
            sheet_exact = mesh.vertex_custom_scalar_attribute_array(SHEET_EXACT_ATTRIBUTE)[mine] > 0
            sheet_pending[position] = (reason[position] == 0) & plane_exact & ~sheet_exact
    _free_attributes(ms)
    # The late points' reasons come from the late pass (_late_task), their planes from the planes pass.
    reason[late], moved[late], variation[late], plane_variation[late], sheet[late] = 0, own["xyz"][late], np.nan, \
        np.nan, own["xyz"][late]
    pending[late], sheet_pending[late] = False, False
    late_mask = np.zeros(len(own["ids"]), bool)
    late_mask[late] = True
    _save(work_path / "tiles" / f"{_tile_name(tile)}.npz", ids=own["ids"], duplicate=duplicate, reason=reason,
          moved=moved, variation=variation, plane_variation=plane_variation, sheet=sheet, pending=pending,
          sheet_pending=sheet_pending, late=late_mask)
    return {"tile": tile, "halo": halo, "band": band, "reruns": reruns,
            "pending": int(pending.sum()), "sheet_pending": int(sheet_pending.sum()), "late": len(late),
            "late_reach": LATE_WINDOW_REACHES * float(reach.max()) if len(late) else 0.0,
            "points": len(own["ids"]), "largest_group": int(result["largest_group_number"]), "peak_bytes": _peak_bytes(),
            "pid": os.getpid()}


def _late_task(block: list[int], grid: Grid, work: str, params: dict, reach: float) -> dict:
    """Stage 1's reasons for the late points of the tiles of ``block`` (_late_stage1, within ``reach`` of them),
    written as each tile's late patch (its late rows, their reasons and which of them wait for a plane)."""
    memory.release_freed_memory()
    work_path = Path(work)
    load = _remembered(lambda t: _distinct_points(work_path, t))
    rows, ids, xyz = {}, [], []
    for t in block:
        stored = _stage1_result(work_path, t, ("ids", "late"))
        rows[t] = np.flatnonzero(stored["late"])
        ids.append(stored["ids"][rows[t]])  # late points are no duplicates: they are among the tile's distinct points
        xyz.append(load(t)["xyz"][np.searchsorted(load(t)["ids"], ids[-1])])
    ids = np.concatenate(ids)
    order = np.argsort(ids, kind="stable")
    late = {"xyz": np.concatenate(xyz)[order], "ids": ids[order]}
    reasons = np.empty(len(ids), np.int8)
    reasons[order] = _late_stage1(grid, block, load, late, np.arange(len(ids)), reach, params)
    summaries, start = [], 0
    for t in block:
        reason = reasons[start:start + len(rows[t])]
        start += len(rows[t])
        pending = (reason == 0) & bool(params["project"])
        _save(work_path / "late" / f"{_tile_name(t)}.npz", rows=rows[t], reason=reason, pending=pending)
        summaries.append({"tile": t, "pending": int(pending.sum())})
    return {"tiles": summaries, "points": len(ids), "peak_bytes": _peak_bytes()}


def _sheet_targets(mesh, params: dict) -> np.ndarray:
    """Where each vertex of a filtered window goes when its plane fails the guard: its position unless the
    filter took a second look at thin parts."""
    if not params["thin_parts"]:
        return mesh.vertex_matrix()
    return np.column_stack([mesh.vertex_custom_scalar_attribute_array(name) for name in SHEET_ATTRIBUTES])


def _until_exact(grid: Grid, tiles: list[int], centres: np.ndarray, ids: np.ndarray, radius: float,
                 load: Callable[[int], dict], judge: Callable[[dict, bool, np.ndarray], np.ndarray],
                 most_points: float = math.inf) -> tuple[float, int]:
    """Judges points of ``tiles`` (``centres``, ids ``ids`` ascending) in windows of the points within ``radius``
    of those not yet judged exactly (_near_points), twice as wide each round: ``judge(window, whole, here)``
    judges the window's own points (``here``: their indices into ``centres``) and says which are exact, whose
    results are then the whole cloud's whatever the others'. Where the box around the points holds more than
    ``most_points``, they are judged a tile at a time. Returns the last radius and the rounds after the first."""
    todo = np.ones(len(ids), bool)
    rounds = 0
    while True:
        here = np.flatnonzero(todo)
        groups = [(tiles, here)]
        if len(tiles) > 1 and _boxed_count(grid, tiles, centres[here], radius, load) > most_points:
            of_tile = grid.tile_of(centres[here])
            groups = [([int(tile)], here[of_tile == tile]) for tile in np.unique(of_tile)]
        for near_tiles, part in groups:
            window = _near_points(grid, near_tiles, centres[part], radius, load, ids[part])
            todo[part[judge(window, window["whole"], part)]] = False
        if not todo.any():
            return radius, rounds
        radius *= 2.0
        rounds += 1


def _late_stage1(grid: Grid, tiles: list[int], load: Callable[[int], dict], own: dict, late: np.ndarray,
                 reach: float, params: dict) -> np.ndarray:
    """Stage 1's reasons for the ``late`` points of ``tiles`` (indices into ``own``, their points, ids ascending;
    ``load`` reads a tile's distinct points), whose neighbourhoods reached beyond their tiles' halos: found among the
    points within ``reach`` of them, and judged in runs over their neighbourhoods alone
    (_Neighbourhoods), LATE_FIRST_LAYERS layers of neighbours scored, a layer deeper each run for those left inexact
    (LATE_LAYERS); the rest over all that the window holds around them, with as many layers scored, then all of it;
    those left in wider windows (_until_exact)."""
    from scipy.spatial import cKDTree

    from ._plugin import SELECT_BY_DENSITY

    k = params["k_neighbors"]
    stage1 = {name: params[name] for name in ("k_neighbors", "prob_threshold", "density_scale", "min_component_size")}
    ids, reasons = own["ids"][late], np.zeros(len(late), np.int8)

    def judge(window: dict, whole: bool, here: np.ndarray) -> np.ndarray:
        done = np.zeros(len(here), bool)
        if not whole and len(window["ids"]) <= k:
            return done
        late_positions = np.flatnonzero(window["own"])  # in the order of here
        assert np.array_equal(window["ids"][late_positions], ids[here])
        waiting = late_positions  # those not yet judged
        # A tree built fast, not balanced: it answers some tens of thousands of queries.
        near = _Neighbourhoods(cKDTree(window["xyz"], balanced_tree=False, compact_nodes=False), window["margin"], k)

        def run(part: np.ndarray, margin: np.ndarray, scored: np.ndarray, everything: bool = False) -> None:
            nonlocal waiting
            mine = np.isin(part, waiting, assume_unique=True)
            ms = _mesh_set({"xyz": window["xyz"][part], "margin": margin},
                           np.where(mine, OWN, np.where(scored[part], SCORED, NEIGHBOUR)))
            ms.apply_filter(SELECT_BY_DENSITY, **stage1)
            mesh = ms.current_mesh()
            # The whole cloud, all of it scored (everything), decides as the whole cloud does.
            exact = (mesh.vertex_custom_scalar_attribute_array(EXACT_ATTRIBUTE)[mine] > 0) | everything
            judged = np.searchsorted(late_positions, part[mine][exact])
            reasons[here[judged]] = mesh.vertex_custom_scalar_attribute_array("outlier_reason")[mine][exact]
            done[judged] = True
            _free_attributes(ms)
            waiting = part[mine][~exact]

        for layers in range(LATE_FIRST_LAYERS, LATE_FIRST_LAYERS + LATE_LAYERS + 1):
            scored = near.layers(waiting, layers)
            run(*near.balls(np.flatnonzero(scored)), scored)
            if not len(waiting):
                return done
        # A decision left looked beyond the neighbourhoods (a small group's search for a part to attach to): all that
        # the window holds around it, its neighbours as deep scored, then all of that scored.
        part, margin = near.around(waiting, np.flatnonzero(scored), whole)
        run(part, margin, scored)
        if len(waiting):
            run(part, margin, np.ones(len(window["ids"]), bool), everything=whole)
        return done

    _until_exact(grid, tiles, own["xyz"][late], ids, reach, load, judge)
    return reasons


class _Neighbourhoods:
    """The k + 1 nearest of a window's points (``tree``'s, with ``margin``s, each point first among its own), each
    found once, and the runs that read them: layers of neighbours, and the balls that hold each point's."""

    def __init__(self, tree, margin: np.ndarray, k: int):
        self.tree, self.margin, self.k = tree, margin, k
        self.count = min(k + 2, tree.n)  # the one after the k + 1 bounds the ball they lie in
        self.row = np.full(tree.n, -1, np.int64)
        self.index, self.distance = np.empty((0, self.count), np.int64), np.empty((0, self.count))

    def of(self, positions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The nearest points of ``positions`` (rows of ``count``, nearest first) and their distances."""
        new = np.unique(positions[self.row[positions] < 0])
        if len(new):
            distance, index = self.tree.query(self.tree.data[new], self.count)
            self.row[new] = len(self.index) + np.arange(len(new))
            self.index = np.concatenate([self.index, index.reshape(len(new), self.count)])
            self.distance = np.concatenate([self.distance, distance.reshape(len(new), self.count)])
        return self.index[self.row[positions]], self.distance[self.row[positions]]

    def layers(self, seeds: np.ndarray, count: int) -> np.ndarray:
        """A mask of ``seeds`` and their neighbours ``count`` layers deep (each point's k nearest)."""
        scored = np.zeros(self.tree.n, bool)
        scored[seeds] = True
        front = seeds
        for _ in range(count):
            reached = np.unique(self.of(front)[0][:, : self.k + 1])
            front = reached[~scored[reached]]
            scored[front] = True
        return scored

    def balls(self, centres: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The positions (ascending) of the points in the balls around ``centres`` that hold their k + 1 nearest,
        each ball as wide as the next point's distance (within its centre's margin, where the window is all there
        is), and each point's margin among them: how far from it every point lies in one of the balls."""
        index, distance = self.of(centres)
        wide = np.minimum(distance[:, -1] if self.count == self.k + 2 else np.inf, self.margin[centres])
        margin = np.full(self.tree.n, -np.inf)
        np.maximum.at(margin, index.ravel(), (wide[:, None] - distance).ravel())
        part = np.flatnonzero(margin > -np.inf)
        return part, np.maximum(margin[part], 0.0)

    def around(self, centres: np.ndarray, scored: np.ndarray, whole: bool) -> tuple[np.ndarray, np.ndarray]:
        """The balls around ``scored`` (balls) and all that the window holds within the narrowest margin of
        ``centres`` around them (in the whole cloud, all of it), each point's margin the widest either gives it."""
        if whole:
            return np.arange(self.tree.n), self.margin
        part, margin = self.balls(scored)
        widest = np.full(self.tree.n, -np.inf)
        widest[part] = margin
        reach = float(self.margin[centres].min())
        distance, half = _cell_distances(self.tree.data, self.tree.data[centres], reach)
        np.maximum(widest, np.where(distance <= reach + half, reach - half - distance, -np.inf), out=widest)
        part = np.flatnonzero(widest > -np.inf)
        return part, np.maximum(widest[part], 0.0)


def _near_points(grid: Grid, tiles: list[int], centres: np.ndarray, radius: float, load: Callable[[int], dict],
                 own_ids: np.ndarray) -> dict[str, np.ndarray]:
    """The points within ``radius`` of any of ``centres`` (points of ``tiles``, whose ids, ascending, are
    ``own_ids``) and a few more: those of the cells (cubes of ``radius`` / NEAR_CELLS) whose centre lies within
    ``radius`` and a half diagonal of one. In the cloud's order, each with a margin, within which all is loaded:
    ``radius`` less its cell centre's distance to the nearest centre and a half diagonal (a point left out lies
    farther than ``radius`` from every centre); infinite, and ``whole`` true, when every point was loaded."""
    xyz, ids, total = [], [], 0
    for points, boxed in _in_box(grid, tiles, centres, radius, load):
        total += len(points["ids"])
        xyz.append(points["xyz"][boxed])
        ids.append(points["ids"][boxed])
    xyz, ids = np.concatenate(xyz), np.concatenate(ids)
    distance, half = _cell_distances(xyz, centres, radius)
    near = distance <= radius + half
    order = np.argsort(ids[near], kind="stable")
    ids = ids[near][order]
    whole = len(_tiles_around(grid, tiles, radius)) == grid.shape[0] * grid.shape[1] and len(ids) == total
    margin = np.full(len(ids), np.inf) if whole else (radius - half - distance[near])[order]
    at = np.minimum(np.searchsorted(own_ids, ids), len(own_ids) - 1)
    return {"xyz": xyz[near][order], "ids": ids, "own": own_ids[at] == ids, "margin": margin, "whole": whole}


def _tiles_around(grid: Grid, tiles: list[int], radius: float) -> list[int]:
    """The tiles within ``radius`` of any of ``tiles`` (theirs included), ascending."""
    return sorted(set().union(*(grid.tiles_near(tile, radius) for tile in tiles)))


def _in_box(grid: Grid, tiles: list[int], centres: np.ndarray, radius: float, load: Callable[[int], dict]
            ) -> Iterator[tuple[dict, np.ndarray]]:
    """Each tile near ``tiles`` within ``radius`` that holds points (``load``ed), with a mask of those in the box
    around ``centres`` that _cells covers."""
    _, _, low, high = _cells(centres, radius)
    for other in _tiles_around(grid, tiles, radius):
        points = load(other)
        if points["ids"] is not None and len(points["ids"]):
            yield points, ((points["xyz"] >= low) & (points["xyz"] <= high)).all(axis=1)


def _boxed_count(grid: Grid, tiles: list[int], centres: np.ndarray, radius: float, load: Callable[[int], dict]) -> int:
    """How many points lie in the box _near_points reads (at least as many as it returns)."""
    return sum(int(boxed.sum()) for _, boxed in _in_box(grid, tiles, centres, radius, load))


def _cells(centres: np.ndarray, radius: float) -> tuple[float, float, np.ndarray, np.ndarray]:
    """The cells _cell_distances measures from: their side (``radius`` / NEAR_CELLS), half diagonal and the corners
    of the box they cover, which holds every point within ``radius`` and two half diagonals of ``centres``."""
    lowest, highest = centres.min(axis=0), centres.max(axis=0)
    cell = max(radius / NEAR_CELLS, float((highest - lowest).max() + 4.0 * radius) / 2**20)  # a cell's number fits
    half = cell * (math.sqrt(3.0) / 2.0 + 1e-6)  # a half diagonal, and a millionth of a cell for rounding
    return cell, half, lowest - radius - 2.0 * half, highest + radius + 2.0 * half


def _cell_distances(xyz: np.ndarray, centres: np.ndarray, radius: float) -> tuple[np.ndarray, float]:
    """For each of ``xyz``, the distance from the centre of its cell (_cells) to the nearest of ``centres``,
    infinite beyond ``radius`` and a half diagonal, and that half diagonal: a point lies within it of its cell's
    distance."""
    from scipy.spatial import cKDTree

    cell, half, low, high = _cells(centres, radius)
    distance = np.full(len(xyz), np.inf)
    boxed = np.flatnonzero(((xyz >= low) & (xyz <= high)).all(axis=1))
    corner = np.floor((xyz[boxed] - low) / cell).astype(np.int64)
    shape = corner.max(axis=0) + 1
    cells, of_cell = np.unique(np.ravel_multi_index(corner.T, shape), return_inverse=True)
    cell_centres = low + (np.column_stack(np.unravel_index(cells, shape)) + 0.5) * cell
    distance[boxed] = cKDTree(centres).query(cell_centres, distance_upper_bound=radius + half)[0][of_cell]
    return distance, half


def _stage1_result(work: Path, tile: int, fields: Iterable[str] | None = None) -> dict[str, np.ndarray]:
    """A tile's clean result (only ``fields`` of it read, when given) with its late points' reasons and pending planes
    (_late_task)."""
    stored = np.load(work / "tiles" / f"{_tile_name(tile)}.npz")
    result = {name: stored[name] for name in (stored.files if fields is None else fields)}
    late = work / "late" / f"{_tile_name(tile)}.npz"
    if late.exists():
        patch = np.load(late)
        for name in {"reason", "pending"} & set(result):
            result[name][patch["rows"]] = patch[name]
    return result


def _tile_result(work: Path, tile: int) -> dict[str, np.ndarray]:
    """A tile's clean result, with the planes of its pending points (``_planes_task``) and the second looks of
    its points pending for that alone (``_sheets_task``) when done."""
    result = _stage1_result(work, tile)
    planes = work / "planes" / f"{_tile_name(tile)}.npz"
    if planes.exists():
        patch = np.load(planes)
        result["moved"][result["pending"]] = patch["moved"]
        result["variation"][result["pending"]] = patch["variation"]
        result["plane_variation"][result["pending"]] = patch["plane_variation"]
        result["sheet"][result["pending"]] = patch["sheet"]
    sheets = work / "sheets" / f"{_tile_name(tile)}.npz"
    if sheets.exists():
        patch = np.load(sheets)
        result["sheet"][patch["rows"]] = patch["sheet"]
    return result


def _kept_mask(result) -> np.ndarray:
    """Which of a tile's points the clean keeps: neither a duplicate nor removed for a reason."""
    return ~result["duplicate"] & (result["reason"] == 0)


def _kept(work: Path, tile: int) -> dict[str, np.ndarray]:
    """A tile's points that the clean keeps."""
    points = _own_points(work, tile)
    if len(points["ids"]) == 0:  # a tile of the grid that holds no points
        return points
    kept = _kept_mask(_stage1_result(work, tile, ("duplicate", "reason")))
    return {"xyz": points["xyz"][kept], "ids": points["ids"][kept]}


def _distinct_points(work: Path, tile: int) -> dict[str, np.ndarray]:
    """A tile's points less the duplicates its clean found (MeshLab's meshing_remove_duplicate_vertices over the
    tile and its halo, in the cloud's order: equal points share a tile, and the first of them stays)."""
    points = _own_points(work, tile)
    if len(points["ids"]) == 0:
        return points
    distinct = ~_stage1_result(work, tile, ("duplicate",))["duplicate"]
    return {"xyz": points["xyz"][distinct], "ids": points["ids"][distinct]}


def _planes_task(block: list[int], grid: Grid, work: str, params: dict, halo: float) -> dict:
    """The planes of the pending points of the tiles of ``block`` (kept points whose plane reached beyond the band
    their clean scored), fitted once every tile's stage 1 is known (_refit), written as each tile's planes patch."""
    work_path = Path(work)
    chosen = {t: _stage1_result(work_path, t, ("pending",))["pending"] for t in block}
    fits, halo, reruns = _refit(block, grid, work_path, params, halo, chosen)
    for t, (moved, variation, plane_variation, sheet) in fits.items():
        _save(work_path / "planes" / f"{_tile_name(t)}.npz", moved=moved, variation=variation,
              plane_variation=plane_variation, sheet=sheet)
    return {"tiles": block, "halo": halo, "reruns": reruns, "peak_bytes": _peak_bytes()}


def _sheets_task(block: list[int], grid: Grid, work: str, params: dict, halo: float, guard: tuple[float, float]) -> dict:
    """The second look at thin parts of the points of the tiles of ``block`` whose own plane their clean fitted
    exactly but whose nearest kept neighbour's plane lay beyond the band, where the plane fails the whole cloud's
    ``guard`` (elsewhere the look is not used): once the guard is known (_refit)."""
    work_path = Path(work)
    chosen = {}
    for t in block:
        result = _tile_result(work_path, t)
        chosen[t] = result["sheet_pending"] & _fails_guard(result, guard)
    fits = _refit(block, grid, work_path, params, halo, chosen)[0] if any(c.any() for c in chosen.values()) else \
        {t: (None, None, None, np.zeros((0, 3))) for t in block}
    for t in block:
        _save(work_path / "sheets" / f"{_tile_name(t)}.npz", rows=np.flatnonzero(chosen[t]), sheet=fits[t][3])
    return {"tiles": [{"tile": t, "sheets": int(chosen[t].sum())} for t in block], "peak_bytes": _peak_bytes()}


def _refit(tiles: list[int], grid: Grid, work_path: Path, params: dict, halo: float, chosen: dict[int, np.ndarray]):
    """``({tile: (moved, variation, plane_variation, sheet)}, halo, rounds)`` of the ``chosen`` points of ``tiles``
    (a mask over each tile's own points): the standalone projection, guard open, on those points and the kept points
    within ``halo`` of them (neighbours only), and on those left inexact in wider windows (_until_exact)."""
    from ._plugin import PLANE_PROJECTION

    memory.release_freed_memory()
    own = {t: _own_points(work_path, t) for t in tiles}
    ids = np.concatenate([own[t]["ids"][chosen[t]] for t in tiles])
    order = np.argsort(ids, kind="stable")  # the tiles' points interleave in the cloud's order
    ids, xyz = ids[order], np.concatenate([own[t]["xyz"][chosen[t]] for t in tiles])[order]
    moved, variation, plane_variation, sheet = np.empty_like(xyz), np.empty(len(ids)), np.empty(len(ids)), \
        np.empty_like(xyz)

    def judge(window: dict, whole: bool, here: np.ndarray) -> np.ndarray:
        # Below this many points the filter would read fewer neighbours than the whole cloud gives.
        if not whole and len(window["ids"]) <= params["plane_k_neighbors"] * params["plane_scales"]:
            return np.zeros(len(here), bool)
        ms = _mesh_set(window, np.where(window["own"], OWN, NEIGHBOUR))
        ms.apply_filter(PLANE_PROJECTION, k_neighbors=params["plane_k_neighbors"], max_surface_variation=1.0,
                        noise_guard_factor=0.0, plane_guard_factor=0.0, plane_scales=params["plane_scales"],
                        min_deviation_sigmas=params["min_deviation_sigmas"], fit_quadrics=params["fit_quadrics"],
                        thin_parts=params["thin_parts"], neighbour_surfaces=params["neighbour_surfaces"])
        mesh = ms.current_mesh()
        assert np.array_equal(window["ids"][window["own"]], ids[here])
        exact = (mesh.vertex_custom_scalar_attribute_array(EXACT_ATTRIBUTE)[window["own"]] > 0) | whole
        moved[here[exact]] = mesh.vertex_matrix()[window["own"]][exact]
        variation[here[exact]] = mesh.vertex_custom_scalar_attribute_array(VARIATION_ATTRIBUTE)[window["own"]][exact]
        plane_variation[here[exact]] = \
            mesh.vertex_custom_scalar_attribute_array(PLANE_VARIATION_ATTRIBUTE)[window["own"]][exact]
        sheet[here[exact]] = _sheet_targets(mesh, params)[window["own"]][exact]
        _free_attributes(ms)
        return exact

    halo, rounds = _until_exact(grid, tiles, xyz, ids, halo, _remembered(lambda t: _kept(work_path, t)), judge,
                                REFIT_WINDOW_POINTS)
    in_order = np.empty_like(order)
    in_order[order] = np.arange(len(order))  # where each tile's chosen points came in the cloud's order
    fits, start = {}, 0
    for t in tiles:
        rows = in_order[start:start + int(chosen[t].sum())]
        start += len(rows)
        fits[t] = (moved[rows], variation[rows], plane_variation[rows], sheet[rows])
    return fits, halo, rounds


def _sortable(values: np.ndarray) -> np.ndarray:
    """float64 → uint64 in the same order (negative values' bits flipped, positive ones' sign bit set)."""
    bits = values.astype(np.float64).view(np.uint64)
    return np.where(bits >> np.uint64(63), ~bits, bits | np.uint64(1 << 63))


def _digit_counts_task(tile: int, work: str, prefixes: dict[str, int], shift: int) -> np.ndarray:
    """For each field of ``prefixes`` (a surface variation), how many of the tile's defined values fall in each of the
    65536 values of the 16 bits below ``shift``, among those whose bits above it equal its prefix: one row a field."""
    result = _tile_result(Path(work), tile)
    rows = []
    for field, prefix in prefixes.items():
        variation = result[field]  # NaN for the points stage 1 removes
        keys = _sortable(variation[~np.isnan(variation)])
        if shift < 48:
            keys = keys[(keys >> np.uint64(shift + 16)) == np.uint64(prefix)]
        rows.append(np.bincount(((keys >> np.uint64(shift)) & np.uint64(0xFFFF)).astype(np.int64), minlength=1 << 16))
    return np.array(rows)


def _kth_defined_variations(run_tasks, tiles: list[int], work: str, ranks: dict[str, int]) -> dict[str, float]:
    """For each field of ``ranks`` (a surface variation), its ``rank``-th smallest (from 0) defined value over all
    tiles, exactly; every round reads each tile once for all the fields."""
    ranks, prefixes = dict(ranks), dict.fromkeys(ranks, 0)
    for shift in (48, 32, 16, 0):
        counts = sum(run_tasks(_digit_counts_task, [(tile, work, prefixes, shift) for tile in tiles]))
        for field, field_counts in zip(ranks, counts):
            cumulative = np.cumsum(field_counts)
            digit = int(np.searchsorted(cumulative, ranks[field], side="right"))
            ranks[field] -= int(cumulative[digit - 1]) if digit else 0
            prefixes[field] = (prefixes[field] << 16) | digit
    values = {}
    for field, prefix in prefixes.items():
        key = np.uint64(prefix)
        bits = key & ~np.uint64(1 << 63) if key >> np.uint64(63) else ~key
        values[field] = float(np.array([bits], dtype=np.uint64).view(np.float64)[0])
    return values


def _fails_guard(result, guard: tuple[float, float], rows=slice(None)) -> np.ndarray:
    """Which of a tile's points (``rows`` of its clean ``result``) fail the whole cloud's ``guard`` (on the surface's
    variation and on the plane's under a quadric), as pco::detail::failsGuard; False where NaN."""
    surface, plane = guard
    return (result["variation"][rows] > surface) | (result["plane_variation"][rows] > plane)


def _final_task(tile: int, work: str, guard: tuple[float, float] | None, output: str, las_header: str | None,
                suffix: str) -> dict:
    """The tile's kept points, moved where their plane passes the guard (else where the second look at thin
    parts sends them), written to the output."""
    memory.release_freed_memory()
    work_path = Path(work)
    points = _own_points(work_path, tile, ("xyz", "ids", "records") if las_header else ("xyz", "ids"))
    result = _tile_result(work_path, tile)
    kept = _kept_mask(result)
    xyz, ids = points["xyz"][kept], points["ids"][kept]
    moved = 0
    if guard is not None and len(ids):
        flat = ~np.isnan(result["variation"][kept]) & ~_fails_guard(result, guard, kept)  # pco::detail::applyGuard
        placed = np.where(flat[:, None], result["moved"][kept], result["sheet"][kept])
        moved = int(np.any(placed != xyz, axis=1).sum())
        xyz = placed
    _save(work_path / "final" / f"{_tile_name(tile)}.npz", ids=ids, xyz=xyz)
    target = Path(output) / f"{_tile_name(tile)}{suffix}"
    if len(ids):
        from .files import write_atomically

        if las_header:
            write_atomically(target, lambda path: _write_las_tile(path, las_header, points["records"][kept], xyz),
                             overwrite=True)
        else:
            import pymeshlab

            ms = pymeshlab.MeshSet()
            ms.add_mesh(pymeshlab.Mesh(vertex_matrix=xyz))
            write_atomically(target, ms.save_current_mesh, overwrite=True)
    reasons = np.bincount(result["reason"][~result["duplicate"]].astype(np.int64), minlength=len(REASON_NAMES) + 1)
    return {"tile": tile, "kept": int(len(ids)), "moved": moved, "reasons": reasons.tolist(),
            "duplicates": int(result["duplicate"].sum()), "output": str(target) if len(ids) else None,
            "peak_bytes": _peak_bytes()}


def _write_las_tile(path: str, header_source: str, records: np.ndarray, xyz: np.ndarray) -> None:
    import laspy

    with laspy.open(header_source) as reader:
        header = reader.header
    out = laspy.LasData(header, points=laspy.PackedPointRecord(records.copy(), header.point_format))
    out.x, out.y, out.z = xyz[:, 0], xyz[:, 1], xyz[:, 2]
    out.write(path)


# -- running -----------------------------------------------------------------------------------------


def local_cluster(workers: int, memory_limit: str):
    """A ``distributed.LocalCluster`` of single-threaded worker processes for tiled runs. A worker is killed
    (and its task run again) above 95 % of ``memory_limit``; Dask's pausing and spilling at 80 % and 60 % are
    off, as the tasks hold their tiles themselves, not in Dask's memory (a paused worker would only wait). The
    workers reuse the memory they free (pymeshlab_ext.memory.WORKER_ENVIRONMENT, in place of Dask's own trim
    threshold: each task hands back what the last one freed as it starts)."""
    import logging

    import dask
    from distributed import LocalCluster

    environment = {**dask.config.get("distributed.nanny.pre-spawn-environ"), **memory.WORKER_ENVIRONMENT}
    settings = {"distributed.worker.memory.target": False, "distributed.worker.memory.spill": False,
                "distributed.worker.memory.pause": False, "distributed.nanny.pre-spawn-environ": environment}
    with dask.config.set(settings):
        return LocalCluster(n_workers=workers, threads_per_worker=1, memory_limit=memory_limit,
                            dashboard_address=None, silence_logs=logging.ERROR)


def _serial(function, argument_lists: Iterable[tuple]) -> Iterator:
    for arguments in argument_lists:
        yield function(*arguments)


def _on_dask(client) -> Callable:
    def run(function, argument_lists: Iterable[tuple]) -> Iterator:
        from distributed import as_completed

        futures = [client.submit(function, *arguments, pure=False, retries=2) for arguments in argument_lists]
        for future in as_completed(futures):
            yield future.result()
    return run


def _fingerprint(inputs: list[Path], tile_size: float, params: dict, project: bool) -> str:
    described = [(str(p.resolve()), p.stat().st_size, p.stat().st_mtime_ns) for p in inputs]
    text = json.dumps([WORK_LAYOUT, described, tile_size, sorted(params.items()), project], default=str)
    return hashlib.sha1(text.encode()).hexdigest()


def check_params(params: dict) -> None:
    """Refuses what a tiled run cannot combine across tiles (see the module's text)."""
    from .pipelines import DENSITY_SCALE_NAMES

    scale = params.get("density_scale", "Surroundings")
    if scale == "Global":
        raise ValueError("the Global density scale is a mean over the whole cloud: tiled runs need a local scale")
    if scale != "Surroundings" and params.get("prob_threshold", 0.0) == 0.0:
        raise ValueError(f"the automatic δ of the {scale} scale is a median over the whole cloud: give "
                         "prob_threshold, or use the Surroundings scale, in a tiled run")
    if params.get("use_viewpoint") or params.get("viewpoint") is not None or params.get("estimate_viewpoint"):
        raise ValueError("the viewpoint test's angular step is a median over the whole cloud: tiled runs take no "
                         "viewpoint and estimate none")
    if scale not in DENSITY_SCALE_NAMES:
        raise ValueError(f"density_scale must be one of {DENSITY_SCALE_NAMES}, got {scale!r}")


def _filter_params(values: dict) -> dict:
    """The two-stage filter's parameters for a tile's window, from the run's ``values`` (pipelines.two_stage_defaults
    and the caller's): no viewpoint, the outliers left in place, the density scale as the filter's index."""
    from .pipelines import DENSITY_SCALE_NAMES

    params = {name: value for name, value in values.items()
              if name not in ("use_viewpoint", "viewpoint", "delete_outliers")}
    params["estimate_viewpoint"] = False
    params["density_scale"] = DENSITY_SCALE_NAMES.index(values["density_scale"])
    return params


def _split(inputs: list[Path], work: Path, tile_size: float, timed: Callable[[str, Callable, list[tuple]], list]
          ) -> tuple[Grid, int]:
    """Splits the cloud made of ``inputs`` into tiles of ``tile_size`` under ``work`` (once: a rerun reads the
    layout it left), running the tasks through ``timed(pass, function, argument_lists)``; returns the grid and the
    number of points."""
    # The split: bounds and counts first (LAS headers hold them, but their bounds are rounded), then tiles.
    parts = [(path, part_start, count) for path in inputs for part_start, count in _read_parts(path)]
    layout_file = work / "layout.json"
    if layout_file.exists():
        layout = json.loads(layout_file.read_text())
    else:
        described = timed("bounds", _bounds_task, [(str(p), s, c) for p, s, c in parts])
        counts = [n for n, _, _ in described]
        low = np.min([lo for n, lo, _ in described if n], axis=0).tolist() if sum(counts) else [0.0, 0.0]
        high = np.max([hi for n, _, hi in described if n], axis=0).tolist() if sum(counts) else [0.0, 0.0]
        layout = {"counts": counts, "low": low, "high": high}
    counts = layout["counts"]
    total = int(sum(counts))
    if total == 0:
        raise ValueError("the inputs hold no points")
    grid = Grid(tuple(layout["low"]), tuple(layout["high"]), float(tile_size))
    if not layout_file.exists():
        first_ids = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)
        timed("split", _split_task, [(str(p), s, c, int(first_ids[i]), i, grid, str(work))
                                     for i, (p, s, c) in enumerate(parts)])
        layout_file.write_text(json.dumps(layout))
    return grid, total


def clean_tiled(inputs: list[str | os.PathLike], output: str | os.PathLike, tile_size: float, client=None,
                work: str | os.PathLike | None = None, keep_work: bool = False, project: bool = True,
                progress: Callable[[str, int, int, float], None] | None = None, **params) -> TiledRun:
    """Cleans the cloud made of ``inputs`` (one file, or tiles of one survey) in tiles of ``tile_size``,
    writing each tile's kept points to ``output`` (a folder) as LAS/LAZ (with their attributes) when the
    inputs are LAS/LAZ, else PLY. ``client``: a ``distributed.Client``, or None to run in this process.
    ``params``: the two-stage filter's (see :func:`pipelines.two_stage_defaults`). ``progress(pass, done,
    total, seconds, points)`` is called as tasks finish (points: those of the tiles done, where the pass
    counts them). The result equals :func:`pipelines.clean_pipeline` with ``estimate_viewpoint=False``
    on the whole cloud."""
    from .pipelines import two_stage_defaults

    start = time.perf_counter()
    inputs = [Path(p) for p in inputs]
    if not inputs:
        raise ValueError("no inputs")
    for path in inputs:
        if not path.is_file():
            raise FileNotFoundError(f"{path}: no such file")
    if not tile_size > 0:
        raise ValueError(f"tile_size must be > 0, got {tile_size}")
    las = [las_io.is_las(p) for p in inputs]
    if any(las) and not all(las):
        raise ValueError("the inputs of one tiled run are all LAS/LAZ or none")
    check_params(params)
    defaults = two_stage_defaults()
    unknown = set(params) - set(defaults)
    if unknown:
        raise TypeError(f"clean_tiled: unknown parameters {sorted(unknown)}")
    values = {**defaults, **params}
    values["project"] = project = bool(values["project"]) and project
    filter_params = _filter_params(values)

    output = Path(output)
    output.mkdir(parents=True, exist_ok=True)
    work = Path(work) if work is not None else output / ".tiles-work"
    fingerprint = _fingerprint(inputs, tile_size, values, project)
    stamp = work / "fingerprint"
    if work.exists() and any(work.iterdir()):
        if not stamp.exists():
            raise FileExistsError(f"{work} holds files that are not a tiled run's: give an empty or new work folder")
        if stamp.read_text() != fingerprint:  # another cloud or other parameters: start over
            shutil.rmtree(work)
    work.mkdir(parents=True, exist_ok=True)
    stamp.write_text(fingerprint)
    run_tasks = _on_dask(client) if client is not None else _serial
    seconds: dict[str, float] = {}

    def timed(name: str, function, argument_lists: list[tuple]) -> list:
        began = time.perf_counter()
        results = []
        points = 0
        for result in run_tasks(function, argument_lists):
            results.append(result)
            points += result.get("points", 0) if isinstance(result, dict) else 0
            if progress:
                progress(name, len(results), len(argument_lists), time.perf_counter() - began, points)
        seconds[name] = seconds.get(name, 0.0) + time.perf_counter() - began
        return results

    grid, total = _split(inputs, work, tile_size, timed)
    tiles = sorted(int(d.name[4:]) for d in (work / "points").iterdir() if d.is_dir())

    def pending(stage: str) -> list[int]:
        return [t for t in tiles if not (work / stage / f"{_tile_name(t)}.npz").exists()]

    results = timed("clean", _clean_tile_task, [(t, grid, str(work), filter_params) for t in pending("tiles")])
    summary = _add_summaries(work, "tiles", results)
    unjudged = set(pending("late"))
    late_runs = timed("late", _late_task, [(block, grid, str(work), filter_params,
                                            max(summary[str(t)]["late_reach"] for t in block))
                                           for block in _blocks(grid, [t for t in tiles if summary[str(t)]["late"]])
                                           if unjudged & set(block)])
    late_summary = _add_summaries(work, "late", [s for r in late_runs for s in r["tiles"]])
    for t, late in late_summary.items():
        summary[t] = {**summary[t], "pending": summary[t]["pending"] + late["pending"]}
    with_pending = [t for t in pending("planes") if summary[str(t)]["pending"]]
    plane_runs = timed("planes", _planes_task, [(block, grid, str(work), filter_params,
                                                max(2.0 * summary[str(t)]["band"] for t in block))
                                               for block in _blocks(grid, with_pending)])
    size = values["min_component_size"]
    if size > 0 and max(s["largest_group"] for s in summary.values()) < size:
        raise ValueError(f"no group of the cloud reaches min_component_size = {size}; the whole cloud would keep "
                         "its largest: clean it in one process")

    guard = None
    if project:
        # The whole cloud's guard, as pco::detail::guardFor: upper medians, in single precision as the core holds it.
        factors = {"variation": values["noise_guard_factor"], "plane_variation": values["plane_guard_factor"]}
        fields = [field for field, factor in factors.items() if factor > 0]
        defined = sum(run_tasks(_defined_count_task, [(t, str(work), fields) for t in tiles])) if fields else []
        ranks = {field: int(count) // 2 for field, count in zip(fields, defined) if count}
        medians = _kth_defined_variations(run_tasks, tiles, str(work), ranks) if ranks else {}
        surface, plane = values["max_surface_variation"], math.inf
        if "variation" in medians:
            surface = max(surface, factors["variation"] * medians["variation"])
        if "plane_variation" in medians:
            plane = max(values["max_surface_variation"], factors["plane_variation"] * medians["plane_variation"])
        guard = (float(np.float32(surface)), float(np.float32(plane)))

    late_sheets, looks = 0, []
    if guard is not None and values["thin_parts"]:
        looking = [t for t in pending("sheets") if summary[str(t)].get("sheet_pending")]
        looks = timed("second looks", _sheets_task, [(block, grid, str(work), filter_params,
                                                      max(2.0 * summary[str(t)]["band"] for t in block), guard)
                                                     for block in _blocks(grid, looking)])
        looked = _add_summaries(work, "sheets", [s for r in looks for s in r["tiles"]])
        late_sheets = sum(s["sheets"] for s in looked.values())

    suffix = inputs[0].suffix.lower() if all(las) else ".ply"
    finals = timed("write", _final_task, [(t, str(work), guard, str(output), str(inputs[0]) if all(las) else None,
                                           suffix) for t in tiles])
    finals.sort(key=lambda r: r["tile"])
    reasons = np.sum([r["reasons"] for r in finals], axis=0)
    run = TiledRun(
        inputs=[str(p) for p in inputs], output=str(output), work=str(work), tile_size=float(tile_size),
        tiles=len(tiles), points=total, kept=int(sum(r["kept"] for r in finals)),
        reasons={REASON_NAMES[i]: int(c) for i, c in enumerate(reasons) if i}, duplicates=int(sum(r["duplicates"] for r in finals)),
        projected=int(sum(r["moved"] for r in finals)), guard=guard[0] if guard else None,
        plane_guard=guard[1] if guard else None,
        halos=[s["halo"] for s in summary.values()], bands=[s["band"] for s in summary.values()],
        reruns=sum(s["reruns"] for s in summary.values()), late_points=sum(s["late"] for s in summary.values()),
        late_planes=sum(s["pending"] for s in summary.values()), late_sheets=late_sheets,
        seconds={**seconds, "total": time.perf_counter() - start},
        peak_worker_bytes=max([s["peak_bytes"] for s in summary.values()]
                              + [r["peak_bytes"] for r in late_runs + plane_runs + looks + finals]),
        worker_processes=len({s["pid"] for s in summary.values()}),
        outputs=[r["output"] for r in finals if r["output"]])
    run.seconds.pop("total")
    write_report(run)
    if not keep_work:
        shutil.rmtree(work)
    return run


def _blocks(grid: Grid, tiles: list[int]) -> list[list[int]]:
    """``tiles`` by their block of BLOCK × BLOCK tiles (BLOCK_PASSES run a block a task)."""
    blocks: dict[int, list[int]] = {}
    for t in tiles:
        blocks.setdefault(grid.block_of(t, BLOCK), []).append(t)
    return list(blocks.values())


def _defined_count_task(tile: int, work: str, fields: list[str]) -> np.ndarray:
    """How many of the tile's values of each of ``fields`` are defined."""
    result = _tile_result(Path(work), tile)
    return np.array([int((~np.isnan(result[field])).sum()) for field in fields])


def _add_summaries(work: Path, stage: str, results: list[dict]) -> dict:
    """The per-tile summaries of a pass, those of earlier runs (tiles skipped) and these, by tile name."""
    path = work / f"{stage}_summary.json"
    summaries = json.loads(path.read_text()) if path.exists() else {}
    summaries.update({str(r["tile"]): r for r in results})
    path.write_text(json.dumps(summaries))
    return summaries


def write_report(run: TiledRun) -> Path:
    """``tiles.report.json`` and ``tiles.report.md`` in the output folder."""
    from .files import write_atomically

    base = Path(run.output) / "tiles.report"
    data = {**asdict(run), "points_per_second": run.points_per_second}
    write_atomically(f"{base}.json", lambda p: Path(p).write_text(json.dumps(data, indent=1)), overwrite=True)
    lines = [
        f"# Tiled cleaning of {', '.join(Path(p).name for p in run.inputs)}", "",
        f"- {run.points} points in {run.tiles} tiles of {run.tile_size:g}; {run.kept} kept "
        f"({100 * (1 - run.kept / run.points):.2f} % removed: " + ", ".join(f"{n} {c}" for n, c in run.reasons.items())
        + f", {run.duplicates} duplicates)",
        f"- stage 2: {run.projected} points projected"
        + (f", guard {run.guard:.4f}, plane guard {run.plane_guard:.4f}" if run.guard is not None else ""),
        f"- halos {min(run.halos):.4g} to {max(run.halos):.4g}, of which stage 1 scored bands of {min(run.bands):.4g} to "
        f"{max(run.bands):.4g}; reruns with a wider halo or more of it scored: {run.reruns}; points judged after the "
        f"tiles, in windows of their own (they reached beyond the halo): {run.late_points}; planes fitted after the "
        f"tiles (they reached beyond the band): {run.late_planes}; second looks at thin parts taken after the guard "
        f"(their nearest neighbour's plane lay beyond the band): {run.late_sheets}",
        "- time: " + ", ".join(f"{n} {s:.1f} s" for n, s in run.seconds.items())
        + f"; {run.points_per_second:,.0f} points/s on {run.worker_processes} worker process(es); peak memory of "
        f"a worker {run.peak_worker_bytes / 2**30:.2f} GiB",
        f"- outputs: {len(run.outputs)} files in {run.output}", ""]
    write_atomically(f"{base}.md", lambda p: Path(p).write_text("\n".join(lines)), overwrite=True)
    return Path(f"{base}.md")


def print_progress(stage: str, done: int, total: int, seconds: float, points: int) -> None:
    """A line on stderr about every tenth of a pass: tasks done, time, and points per second where the
    pass counts points."""
    if done != total and done % max(1, total // 10):
        return
    rate = f", {points / max(seconds, 1e-9):,.0f} points/s" if points else ""
    tasks = "blocks of tiles" if stage in BLOCK_PASSES else "tiles"
    print(f"  {stage}: {done}/{total} {tasks}, {seconds:.1f} s{rate}", file=sys.stderr, flush=True)

# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
"""NumPy/SciPy twin of the C++ core: the same equations, parameter names and edge-case policies.

It is the tests' oracle and works where no compiler is at hand. Points are ``(n, 3)`` float arrays;
``k_neighbors`` never counts the point itself.
"""
from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix, csr_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

DENSITY_SCALES = ("neighborhood", "global", "point", "surroundings")
"""Choices for the scale d̄ of Eq 2, in the order of the plugin's ``density_scale`` enum."""

GRAPH_NEIGHBORS = 8
GRAPH_LINK_FACTOR = 2.0
GROUP_ATTACH_FACTOR = 4.0  # kGroupAttachFactor
MIN_ATTACHED_GROUP = 4  # kMinAttachedGroup
MIN_SEEKING_GROUP = 2  # kMinSeekingGroup
ATTACHED_SPACING_RATIO = 1.5  # kAttachedSpacingRatio
ATTACH_OUTSIDE_CANDIDATES = 8  # kAttachOutsideCandidates
SPACING_NEIGHBORS = 3
SURROUNDINGS_RANK_DIVISOR = 5
SURROUNDINGS_RATIO = 4.0
VEIL_RATIO = 3.0
VIEWPOINT_SAMPLE_POINTS = 10000  # kViewpointSamplePoints and the rest in pco/types.h
VIEWPOINT_MIN_FIT_POINTS = 100  # kViewpointMinFitPoints
VIEWPOINT_MAX_SPREAD = 0.05
VIEWPOINT_MIN_RANGE_RATIO = 2.0
_VIEWPOINT_LINEAR_ITERATIONS = 20
_VIEWPOINT_FIT_ITERATIONS = 30
_VIEWPOINT_MAX_DISTANCE = 10.0
VEIL_SHEET_NEIGHBORS, VEIL_SHEET_SPREAD, VEIL_SHEET_COSINE = 10, 0.2, 0.03  # kVeilSheet… in pco/types.h
VEIL_SHEET_RATIO, VEIL_LINE_DEGREES = 2.0, 150.0
VEIL_CONTINUATION_STEPS, VEIL_UNCONTINUED_RATIO, VEIL_UNCONTINUED_FLATNESS = 1.5, 1.0, 0.05  # kVeil… in pco/types.h
VEIL_RAY_NEIGHBORS, VEIL_RAY_RANGE_STEPS, VEIL_RAY_ALIGN_STEPS, VEIL_RAY_FLATNESS = 8, 1.0, 0.5, 0.02  # kVeilRay…
VEIL_PAIR_STEPS = 4.0  # kVeilPairSteps
VEIL_VOLUME_CONTINUED_SHARE = 0.15  # kVeilVolumeContinuedShare
_RAY_CHUNK = 20000  # points per chunk of the first-order test (its arrays hold 8 × 8 rays per point)
LINE_NEIGHBORS, LINE_DEGREES, LINE_SIDE_MEMBERS, LINE_SIGHT_DEGREES = 10, 5.0, 2, 20.0  # kLine… in pco/types.h
LINE_END_MEMBERS = 3  # kLineEndMembers
VOLUME_VARIATION, VOLUME_REMOVED_SHARE = 0.1, 0.1  # kVolume…
INSIDE_VOLUME_REMOVED_SHARE, INSIDE_VOLUME_SIGMAS, INSIDE_VOLUME_GAP_RATIO = 0.2, 1.0, 1.25  # kInsideVolume…
NEAR_SIDE_STEPS, NEAR_SIDE_SIGMAS = 3.0, 2.0  # kNearSide… in pco/types.h
NEAR_SIDE_REMOVED_SHARE, NEAR_SIDE_KEPT_GAP_RATIO = 0.4, 3.0
STRAY_COMPANY_SHARE, STRAY_COMPANY_VARIATION, STRAY_COMPANY_ROUNDS = 0.3, 0.05, 2  # kStrayCompany…
DENSE_SURFACE_CANDIDATE = 1.0 - np.exp(-2.0)  # see kDenseSurfaceCandidate and the rest in pco/types.h
DENSE_SURFACE_FLATNESS = 0.02
DENSE_SURFACE_SIGMAS = 3.0
DENSE_SURFACE_SLACK = 0.1
DENSE_SURFACE_MIN_WIDTH = 0.001
DENSE_SURFACE_CURVED_SHARE = 0.25
CLOSED_GROUP_SHARE = 0.9
MIN_GROUP_SCATTER = 0.1
BLOB_FLATNESS_SCALE = 0.3  # kBlobFlatnessScale
BLOB_FLATNESS_POINTS = 3.9
AUTOMATIC_THRESHOLD_SIGMAS = 4.0
_MIN_THRESHOLD_GAP = 0.05
_MIN_PLANARITY = 1e-6
_MAD_TO_SIGMA = 1.4826  # the median absolute deviation times this is σ for normal values (detail::kMadToSigma)
MIN_QUADRIC_PIVOT = 1e-10  # kMinQuadricPivot: below it the footprints do not determine a quadric
QUADRIC_REACH_SPANS = 2.0  # kQuadricReachSpans
NEIGHBOUR_SURFACE_SIGMAS = 3.0  # kNeighbourSurfaceSigmas
NEIGHBOUR_SURFACE_MAX_SIGMAS = 20.0  # kNeighbourSurfaceMaxSigmas
NEIGHBOUR_SURFACE_MIN_VOTERS = 3  # kNeighbourSurfaceMinVoters
# A thin part's two sheets (pco::detail::kSheet…): gap over spread, share and count of the neighbours each, cosine,
# and how far off the nearer sheet's centre the point's footprint may lie, in its in-plane spreads.
SHEET_GAP_SPREADS, SHEET_MIN_SHARE, SHEET_MIN_POINTS, SHEET_MIN_COSINE, SHEET_FOOTPRINT = 4.0, 0.2, 3, 0.966, 0.5
# A thin part's two faces around a point its fit moves (pco::detail::kFaces…): how many of their residual σ apart,
# how many times the neighbours change sides, and beyond how many robust σ a neighbour lies on neither.
FACES_APART_SIGMAS, FACES_REFITS, FACES_TRIM_SPREADS = 5.0, 3, 3.0


def _as_points(points) -> np.ndarray:
    pts = np.ascontiguousarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"points must have shape (n, 3), got {pts.shape}")
    bad = np.count_nonzero(~np.isfinite(pts))
    if bad:
        raise ValueError(f"{bad} coordinates are NaN or infinite; remove those points first")
    return pts


def _check_k(name: str, k: int, min_k: int, n: int) -> None:
    if not isinstance(k, (int, np.integer)) or isinstance(k, bool):
        raise TypeError(f"{name}: k_neighbors must be an int, got {type(k).__name__}")
    if k < min_k or k > n - 1:
        raise ValueError(f"{name}: k_neighbors must be in [{min_k}, {n - 1}] for {n} points, got {k}")


def neighbors(points, k_neighbors: int, rows=None) -> tuple[np.ndarray, np.ndarray]:
    """Distances and indices of the k nearest neighbours of every point (or of the points ``rows``), the point
    itself excluded.

    The point is dropped by index; when more than k duplicates hide it, the farthest entry goes.
    """
    pts = _as_points(points)
    rows = np.arange(len(pts)) if rows is None else np.asarray(rows)
    dist, idx = cKDTree(pts).query(pts[rows], k=k_neighbors + 1)
    is_self = idx == rows[:, None]
    has_self = is_self.any(axis=1)
    is_self[~has_self, -1] = True
    keep = ~is_self
    return dist[keep].reshape(len(rows), k_neighbors), idx[keep].reshape(len(rows), k_neighbors)


def _rays(pts, viewpoint, distance) -> np.ndarray:
    """Each point's ray, the unit vector from ``viewpoint`` (at ``distance``); 0 at the viewpoint itself."""
    seen = distance > 0
    return np.where(seen[:, None], (pts - viewpoint) / np.where(seen, distance, 1.0)[:, None], 0.0)


def local_density(points, k_neighbors: int = 50, density_scale: str = "surroundings",
                  min_component_size: int = 30, prob_threshold: float = 0.0,
                  viewpoint=None) -> tuple[np.ndarray, np.ndarray]:
    """Stage 1: ``(pro, detached)`` per point.

    ``pro`` = 1 − LD (Eq 1–3) with d̄ chosen by ``density_scale``: ``"surroundings"``, LD over the
    ``SPACING_NEIGHBORS`` nearest neighbours with d̄ the (k // ``SURROUNDINGS_RANK_DIVISOR``)-th smallest spacing (mean
    distance to the ``SPACING_NEIGHBORS`` nearest) among the k neighbours; ``"neighborhood"``, the mean
    of the neighbours' own d̄_j; ``"global"``, the mean d̄ of the cloud; ``"point"``, the point's own d̄_i
    (the paper read literally). A zero d̄ counts coincident neighbours as exp(0) = 1 and all others as 0.

    ``detached`` is True for the points of every connected component of the neighbour graph other
    than the largest that has fewer than ``min_component_size`` points, is closed (at least
    ``CLOSED_GROUP_SHARE`` of its points' first min(``GRAPH_NEIGHBORS``, size − 1) neighbours lie in it)
    and fills a volume (fewer than 4 points, or surface variation at least :func:`flat_group_bound`;
    coincident points count as 1/3), unless it lies near a kept part: a component of
    at least ``MIN_SEEKING_GROUP`` points whose point lies within ``GROUP_ATTACH_FACTOR`` times the smaller of
    its and an outside point's spacings of that point, the first of its ``ATTACH_OUTSIDE_CANDIDATES`` nearest
    outside points whose pro is below the δ ``prob_threshold`` (0: ``automatic_threshold``) and whose component
    has at least ``MIN_ATTACHED_GROUP`` points, within ``GROUP_ATTACH_FACTOR`` times its own spacing, when that
    point's spacing is at most ``ATTACHED_SPACING_RATIO`` times its own or its component is kept anyway (below),
    is joined to that point's component,
    and a set so joined is kept when it holds a component of at least ``min_component_size`` points or the
    largest. The graph links two points below the δ that are each
    among the other's first ``GRAPH_NEIGHBORS`` neighbours and lie within ``GRAPH_LINK_FACTOR`` times the
    smaller of their spacings (distance to the ``GRAPH_NEIGHBORS``-th neighbour, or d̄ where that is 0);
    coincident points below the δ are always linked; a point at or above it is linked to none (and detached by
    none of this: its density removes it). Under the surroundings scale, points that pro removes but that
    structure_points keeps (with the veil test and the line of sight from ``viewpoint`` when given) count as below
    the δ, and an apart group is kept when at least half its members lie inside a volume of kept points (their k
    nearest outside the group, what is not below the δ counting as removed; see structure_points; for a group of
    fewer than ``MIN_ATTACHED_GROUP`` points with the gap bound of a lone point), such a group also when at least
    half its members lie on the sheet of the first
    k // ``SURROUNDINGS_RANK_DIVISOR`` of those below the δ (:func:`_on_sheet`, their largest spacing the scale).
    ``min_component_size=0`` turns the test off.
    """
    pts = _checked(points, k_neighbors, density_scale, min_component_size)
    if len(pts) == 0:
        return np.empty(0), np.empty(0, dtype=bool)
    dist, idx, pro = _probabilities(pts, k_neighbors, density_scale)
    if min_component_size == 0:
        return pro, np.zeros(len(pts), dtype=bool)
    threshold = prob_threshold if prob_threshold > 0 else automatic_threshold(pro, density_scale)
    veil = veil_points(pts, k_neighbors, viewpoint)[0] if viewpoint is not None else None
    structure = _structure(pts, pro, threshold, k_neighbors, density_scale, veil, viewpoint)
    return pro, _detached_components(pts, dist, idx, min_component_size, (pro < threshold) | structure)


def _checked(points, k_neighbors: int, density_scale: str, min_component_size: int) -> np.ndarray:
    """The points as an n × 3 array, once stage 1's parameters are checked (an empty cloud needs none)."""
    pts = _as_points(points)
    if len(pts) == 0:
        return pts
    if density_scale not in DENSITY_SCALES:
        raise ValueError(f"density_scale must be one of {DENSITY_SCALES}, got {density_scale!r}")
    _check_k("local_density", k_neighbors, 1, len(pts))
    if min_component_size < 0:
        raise ValueError(f"local_density: min_component_size must be >= 0, got {min_component_size}")
    return pts


def _probabilities(pts, k_neighbors: int, density_scale: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(dist, idx, pro)``: each point's k nearest neighbours and its pro (local_density's Eq 1–3)."""
    dist, idx = neighbors(pts, k_neighbors)
    mean_dist = dist.mean(axis=1)
    if density_scale == "surroundings":
        nearest = min(k_neighbors, SPACING_NEIGHBORS)
        spacing = dist[:, :nearest].mean(axis=1)
        rank = max(1, k_neighbors // SURROUNDINGS_RANK_DIVISOR)
        scale = np.partition(spacing[idx], rank - 1, axis=1)[:, rank - 1]
        dist_used = dist[:, :nearest]
        pro = _eq2(dist_used, scale)
        on_surface = _on_dense_surface(pts, idx, spacing, scale, rank, pro >= DENSE_SURFACE_CANDIDATE)
        pro[on_surface] = _eq2(dist_used[on_surface], spacing[on_surface])
    else:
        dist_used = dist
    if density_scale == "point":
        scale = mean_dist
    elif density_scale == "global":
        scale = np.full(len(pts), mean_dist.sum() / len(pts))
    elif density_scale == "neighborhood":
        scale = mean_dist[idx].mean(axis=1)
    if density_scale != "surroundings":
        pro = _eq2(dist_used, scale)
    return dist, idx, pro


def _structure(pts, pro, threshold, k_neighbors, density_scale, veil, viewpoint) -> np.ndarray:
    """structure_points under the surroundings scale; none under the others (they read Eq 4 alone)."""
    if density_scale != "surroundings":
        return np.zeros(len(pts), dtype=bool)
    return structure_points(pts, pro, threshold, k_neighbors, veil, viewpoint)


def structure_points(points, pro, prob_threshold: float, k_neighbors: int = 50, veil=None,
                     viewpoint=None) -> np.ndarray:
    """True where a point that pro ≥ ``prob_threshold`` or (given) the ``veil`` test removes is kept as part of
    a structure: it lies on a line through at least ``LINE_SIDE_MEMBERS`` of its ``LINE_NEIGHBORS`` nearest
    neighbours on each side of it, each within ``LINE_DEGREES`` of the line seen from it (the line
    through one of them, more than ``LINE_SIGHT_DEGREES`` from the line of sight from ``viewpoint`` when
    given); or it ends one (:func:`_ends_line`: one of those neighbours has it among its own and lies on such a
    line along the direction to it; else :func:`_continues_kept_line`: one of its k nearest, kept, has
    ``LINE_END_MEMBERS`` kept points behind it on the line towards it); or it is a veil point below the δ whose k
    nearest neighbours and itself fill a volume (surface variation above ``VOLUME_VARIATION``) in which fewer than
    ``VOLUME_REMOVED_SHARE`` of them are removed; or it lies inside a volume of kept points
    (:func:`_inside_volume_of_kept`, its k nearest)."""
    pts = _as_points(points)
    pro = np.asarray(pro, dtype=np.float64)
    veil = np.zeros(len(pts), dtype=bool) if veil is None else np.asarray(veil, dtype=bool)
    removed = (pro >= prob_threshold) | veil
    structure = np.zeros(len(pts), dtype=bool)
    if not removed.any():
        return structure
    line = min(k_neighbors, LINE_NEIGHBORS)
    dist, idx = neighbors(pts, max(k_neighbors, line))
    chosen = np.flatnonzero(removed)
    structure[chosen] = _on_line(pts, idx[chosen, :line], chosen, viewpoint)
    volume = np.flatnonzero(veil & (pro < prob_threshold) & ~structure)
    if len(volume):
        around = idx[volume, :k_neighbors]
        few_removed = removed[around].sum(axis=1) < VOLUME_REMOVED_SHARE * k_neighbors
        structure[volume] = few_removed & (_surface_variation(pts, volume, around) > VOLUME_VARIATION)
    inside = chosen[~structure[chosen]]
    structure[inside] = _inside_volume_of_kept(pts, idx[inside, :k_neighbors], inside, removed, _spacing(dist, idx))
    ends = chosen[~structure[chosen]]
    structure[ends] = _ends_line(pts, idx[:, :line], ends, viewpoint)
    rest = ends[~structure[ends]]
    structure[rest] = _continues_kept_line(pts, idx, line, rest, viewpoint, ~removed | structure)
    return structure


def _inside_volume_of_kept(pts, around, chosen, removed, spacing=None) -> np.ndarray:
    """Whether each ``chosen`` point lies inside a volume of kept points: its neighbours ``around`` (one row each,
    nearest first) fill a volume (surface variation above ``VOLUME_VARIATION``), it lies within
    ``INSIDE_VOLUME_SIGMAS`` of their spread from their centroid along each principal axis, fewer than
    ``INSIDE_VOLUME_REMOVED_SHARE`` of them are ``removed``, and, given their ``spacing`` (a lone point's test), its
    gap to the nearest is at most ``INSIDE_VOLUME_GAP_RATIO`` times their median."""
    if len(chosen) == 0:
        return np.zeros(0, dtype=bool)
    count = around.shape[1]
    offsets = pts[around] - pts[chosen][:, None, :]
    mean = offsets.mean(axis=1)
    centred = offsets - mean[:, None, :]
    spread, axes = np.linalg.eigh(np.einsum("nki,nkj->nij", centred, centred) / count)
    along = np.einsum("nij,ni->nj", axes, mean)  # from the point to the centroid, along each axis
    inside = ((spread[:, 0] > VOLUME_VARIATION * spread.sum(axis=1))
              & np.all(along ** 2 <= INSIDE_VOLUME_SIGMAS ** 2 * spread, axis=1)
              & (removed[around].sum(axis=1) < INSIDE_VOLUME_REMOVED_SHARE * count))
    if spacing is None:
        return inside
    return inside & (np.linalg.norm(offsets[:, 0], axis=1) <= INSIDE_VOLUME_GAP_RATIO * np.median(spacing[around], axis=1))


def among_strays(points, pro, prob_threshold: float, structure, k_neighbors: int = 50, viewpoint=None,
                 min_component_size: int = 30) -> np.ndarray:
    """True where a point that pro < ``prob_threshold`` keeps, in no small component on a line or a sheet of the
    neighbour graph with links whatever the points' density (local_density's group test links dense points only),
    lies among strays: it and its
    ``GRAPH_NEIGHBORS`` nearest fill a volume (surface variation at least ``STRAY_COMPANY_VARIATION``), at least
    ``STRAY_COMPANY_SHARE`` of its k nearest are removed by their density (pro ≥ δ and not kept by
    ``structure``, structure_points') and it lies on no line itself; in up to ``STRAY_COMPANY_ROUNDS`` rounds, each
    counting the previous round's strays as removed. None with ``min_component_size=0`` (no graph)."""
    pts = _as_points(points)
    pro = np.asarray(pro, dtype=np.float64)
    out = np.zeros(len(pts), dtype=bool)
    if min_component_size == 0 or len(pts) == 0:
        return out
    dist, idx = neighbors(pts, k_neighbors)
    sparse = pro >= prob_threshold
    dense = ~sparse | np.asarray(structure, dtype=bool)
    chosen = np.flatnonzero(~sparse & ~_flat_small_groups(pts, dist, idx, min_component_size))
    if len(chosen) == 0:
        return out
    m = min(idx.shape[1], GRAPH_NEIGHBORS)
    chosen = chosen[_surface_variation(pts, chosen, idx[chosen, :m]) >= STRAY_COMPANY_VARIATION]
    for _ in range(STRAY_COMPANY_ROUNDS):
        judged = chosen[~out[chosen]]
        judged = judged[(~dense | out)[idx[judged]].sum(axis=1) >= STRAY_COMPANY_SHARE * idx.shape[1]]
        judged = judged[~_on_line(pts, idx[judged, :min(idx.shape[1], LINE_NEIGHBORS)], judged, viewpoint)]
        if len(judged) == 0:
            break
        out[judged] = True
    return out


def _surface_variation(pts, chosen, around) -> np.ndarray:
    """λ0 / (λ0 + λ1 + λ2) of each ``chosen`` point with its neighbours ``around`` (1/3 where all coincide)."""
    members = np.concatenate([pts[chosen][:, None, :], pts[around]], axis=1)
    centred = members - members.mean(axis=1, keepdims=True)
    eigenvalues = np.linalg.eigvalsh(np.einsum("nki,nkj->nij", centred, centred))
    total = eigenvalues.sum(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(total > 0, eigenvalues[:, 0] / total, 1.0 / 3.0)


def _on_line(pts, idx, chosen, viewpoint) -> np.ndarray:
    """For the points ``chosen`` with their nearest neighbours ``idx`` (one row each): the line test of
    structure_points (:func:`_line_along` the line through one of them)."""
    offsets = pts[idx] - pts[chosen][:, None, :]
    found = np.zeros(len(chosen), dtype=bool)
    for c in range(idx.shape[1]):
        found |= _line_along(offsets, offsets[:, c], pts[chosen], viewpoint)
    return found


def _ends_line(pts, idx, chosen, viewpoint) -> np.ndarray:
    """Per ``chosen`` point: whether one of its neighbours (rows of ``idx``) has it among its own and lies on a
    line along the direction to it (as :func:`_on_line` counts the members)."""
    found = np.zeros(len(chosen), dtype=bool)
    for j in range(idx.shape[1]):
        near = idx[chosen, j]
        mutual = (idx[near] == chosen[:, None]).any(axis=1)
        offsets = pts[idx[near]] - pts[near][:, None, :]
        found |= mutual & _line_along(offsets, pts[chosen] - pts[near], pts[near], viewpoint)
    return found


def _continues_kept_line(pts, idx, line, chosen, viewpoint, kept) -> np.ndarray:
    """Per ``chosen`` point: whether one of its nearest neighbours (rows of ``idx``), ``kept``, with it among its own
    ``line`` nearest, has ``LINE_END_MEMBERS`` ``kept`` points behind it on the line towards it
    (:func:`_members_along`)."""
    found = np.zeros(len(chosen), dtype=bool)
    nearest = idx[:, :line]
    for j in range(idx.shape[1]):
        near = idx[chosen, j]
        mutual = (nearest[near] == chosen[:, None]).any(axis=1)
        offsets = pts[nearest[near]] - pts[near][:, None, :]
        usable, _, behind = _members_along(offsets, pts[chosen] - pts[near], pts[near], viewpoint)
        found |= mutual & usable & kept[near] & ((behind & kept[nearest[near]]).sum(axis=1) >= LINE_END_MEMBERS)
    return found


def _line_along(offsets, direction, at, viewpoint) -> np.ndarray:
    """Per row: whether the line from ``at`` along ``direction`` holds ``LINE_SIDE_MEMBERS`` of the ``offsets``
    (from ``at``) on each side (:func:`_members_along`)."""
    usable, ahead, behind = _members_along(offsets, direction, at, viewpoint)
    return usable & (np.minimum(ahead.sum(axis=1), behind.sum(axis=1)) >= LINE_SIDE_MEMBERS)


def _members_along(offsets, direction, at, viewpoint):
    """Per row: whether the line from ``at`` along ``direction`` is one (not zero, more than ``LINE_SIGHT_DEGREES``
    from the line of sight), and which of the ``offsets`` (from ``at``) lie within ``LINE_DEGREES`` of it ahead and
    behind."""
    tan_sq = np.tan(np.deg2rad(LINE_DEGREES)) ** 2
    length = np.linalg.norm(direction, axis=1)
    usable = length > 0
    with np.errstate(divide="ignore", invalid="ignore"):
        u = np.nan_to_num(direction / length[:, None])
        if viewpoint is not None:
            sight = np.nan_to_num((at - np.asarray(viewpoint, dtype=np.float64)) /
                                  np.linalg.norm(at - np.asarray(viewpoint, dtype=np.float64), axis=1, keepdims=True))
            usable &= np.abs(np.einsum("ni,ni->n", u, sight)) <= np.cos(np.deg2rad(LINE_SIGHT_DEGREES))
    along = np.einsum("nki,ni->nk", offsets, u)
    member = (offsets ** 2).sum(axis=2) - along ** 2 <= tan_sq * along ** 2
    return usable, member & (along > 0), member & (along < 0)


def _eq2(dist, scale) -> np.ndarray:
    """1 − LD (Eq 2–3) per row of ``dist``; a zero scale makes every non-zero distance infinitely far."""
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = dist / scale[:, None]
    ratio[scale == 0] = np.where(dist[scale == 0] == 0, 0.0, np.inf)
    return 1.0 - np.exp(-ratio).mean(axis=1)


def _on_dense_surface(pts, idx, spacing, scale, rank, candidates) -> np.ndarray:
    """True for the candidates that lie on the surface of their ``rank`` densest neighbours (the nearest ones
    whose spacing is at most ``scale``): :func:`_on_sheet`."""
    out = np.zeros(len(pts), dtype=bool)
    for i in np.flatnonzero(candidates):
        out[i] = _on_sheet(pts, i, idx[i][spacing[idx[i]] <= scale[i]][:rank], scale[i])
    return out


def _on_sheet(pts, i, dense, scale) -> bool:
    """Whether point ``i`` lies on the surface of the points ``dense`` (3 or more), whose spacing is at most
    ``scale`` (pco::detail::onDenseSurface): they lie flat (surface variation at most ``DENSE_SURFACE_FLATNESS``)
    and ``i`` lies within ``DENSE_SURFACE_SIGMAS`` of their deviation from their plane plus ``DENSE_SURFACE_SLACK``
    × ``scale``; or, off it, within that tolerance of the quadric over it, where they form a curved sheet (middle
    eigenvalue at least ``DENSE_SURFACE_MIN_WIDTH`` of the largest, the quadric's residual variance at most
    ``DENSE_SURFACE_CURVED_SHARE`` of the plane's)."""
    if len(dense) < 3:
        return False
    q = pts[dense] - pts[i]
    centroid = q.mean(axis=0)
    values, vectors = np.linalg.eigh((q - centroid).T @ (q - centroid) / len(dense))
    if not values.sum() > 0 or values[0] > DENSE_SURFACE_FLATNESS * values.sum():
        return False
    if not values[1] > _MIN_PLANARITY * values[2]:  # a line or a point: no plane
        return False
    smallest = max(values[0], 0.0)
    tolerance = DENSE_SURFACE_SIGMAS * np.sqrt(smallest) + DENSE_SURFACE_SLACK * scale
    if abs(centroid @ vectors[:, 0]) <= tolerance:
        return True
    if len(dense) <= 6 or values[1] < DENSE_SURFACE_MIN_WIDTH * values[2]:
        return False
    fitted, residual_variance, above = _quadrics((q - centroid)[None], -centroid[None], vectors[None, :, 0],
                                                 np.array([smallest]), np.inf)
    return bool(fitted[0]) and bool(residual_variance[0] <= DENSE_SURFACE_CURVED_SHARE * smallest * len(dense)
                                    / (len(dense) - 3) and abs(above[0]) <= tolerance)


def _graph_components(pts, dist, idx, dense=None):
    """The neighbour graph's components: ``(spacing, component, count, order, bounds, largest)``, with ``order``
    the points sorted by component and ``bounds`` each component's slice of it; given ``dense``, links join
    dense points only."""
    n, k = idx.shape
    m = min(k, GRAPH_NEIGHBORS)
    spacing = _spacing(dist, idx)
    rows = np.repeat(np.arange(n), m)
    cols = idx[:, :m].ravel()
    close = dist[:, :m].ravel() <= GRAPH_LINK_FACTOR * np.minimum(spacing[rows], spacing[cols])
    listed = csr_matrix((np.ones(n * m), (rows, cols)), shape=(n, n))
    mutual = np.asarray(listed[cols, rows]).ravel() > 0
    keep = (close & mutual) | (dist[:, :m].ravel() == 0)
    if dense is not None:
        keep &= dense[rows] & dense[cols]
    graph = coo_matrix((np.ones(keep.sum()), (rows[keep], cols[keep])), shape=(n, n))
    _, component = connected_components(graph, directed=True, connection="weak")
    count = np.bincount(component)
    order = np.argsort(component, kind="stable")
    bounds = np.r_[0, np.cumsum(count)]
    return spacing, component, count, order, bounds, int(np.argmax(count))


def _spacing(dist, idx) -> np.ndarray:
    """Each point's spacing as the neighbour graph measures it: the distance to its ``GRAPH_NEIGHBORS``-th nearest
    (or k-th, if fewer), its mean distance to them where that is 0."""
    m = min(idx.shape[1], GRAPH_NEIGHBORS)
    return np.where(dist[:, m - 1] > 0, dist[:, m - 1], dist.mean(axis=1))


def flat_group_bound(size: int) -> float:
    """The surface variation below which a group of ``size`` points is flat: ``MIN_GROUP_SCATTER``, or less for
    few points, so that about 1 in 20 blobs of that size or fewer (points drawn from an isotropic normal
    distribution) pass as flat by chance (pco::flatGroupBound)."""
    gap = max(0.0, 1.0 - np.sqrt(BLOB_FLATNESS_POINTS / size))
    return min(MIN_GROUP_SCATTER, BLOB_FLATNESS_SCALE * gap * gap)


def _is_flat_group(pts, members) -> bool:
    """Whether a group of 4 or more points lies on a line or a sheet (surface variation below
    :func:`flat_group_bound`; coincident points count as 1/3)."""
    if len(members) < 4:
        return False
    offsets = pts[members] - pts[members[0]]  # as the core: exact zeros for coincident points
    centred = offsets - offsets.mean(axis=0)
    eigenvalues = np.linalg.eigvalsh(centred.T @ centred)
    return eigenvalues.sum() > 0 and eigenvalues[0] / eigenvalues.sum() < flat_group_bound(len(members))


def _flat_small_groups(pts, dist, idx, min_component_size) -> np.ndarray:
    """True for the points of the components other than the largest with fewer than ``min_component_size`` points
    that lie on a line or a sheet."""
    _, component, count, order, bounds, largest = _graph_components(pts, dist, idx)
    flat = np.zeros(len(count), dtype=bool)
    for c in np.flatnonzero(count < min_component_size):
        flat[c] = c != largest and _is_flat_group(pts, order[bounds[c]:bounds[c + 1]])
    return flat[component]


def _detached_components(pts, dist, idx, min_component_size, dense) -> np.ndarray:
    m = min(idx.shape[1], GRAPH_NEIGHBORS)
    spacing, component, count, order, bounds, largest = _graph_components(pts, dist, idx, dense)
    apart = np.zeros(len(count), dtype=bool)
    for c in np.flatnonzero(count < min_component_size):
        members = order[bounds[c]:bounds[c + 1]]
        if c == largest or not dense[members[0]]:  # a point removed by its density links to none
            continue
        checked = min(m, len(members) - 1)
        inside = np.count_nonzero(component[idx[members, :checked]] == c)
        if inside < CLOSED_GROUP_SHARE * len(members) * checked or _is_flat_group(pts, members):
            continue
        apart[c] = True
    kept_anyway = count >= min_component_size
    kept_anyway[largest] = True
    detached = _unattached(pts, spacing, dense, component, count, order, bounds, apart, kept_anyway)
    tree = cKDTree(pts)
    k = idx.shape[1]
    rank = max(1, k // SURROUNDINGS_RANK_DIVISOR)
    for c in np.flatnonzero(detached):
        members = order[bounds[c]:bounds[c + 1]]
        # Each member's k nearest outside its group, the point itself dropped with them.
        _, found = tree.query(pts[members], k=min(k + len(members), len(pts)))
        around = np.array([row[component[row] != c][:k] for row in found])
        few = count[c] < MIN_ATTACHED_GROUP  # a lone point or two or three: judged as a lone point, or on a sheet
        spared = _inside_volume_of_kept(pts, around, members, ~dense, spacing if few else None)
        if few:
            sheets = [row[dense[row]][:rank] for row in around]
            spared |= [_on_sheet(pts, member, sheet, spacing[sheet].max(initial=0.0))
                       for member, sheet in zip(members, sheets)]
        detached[c] = 2 * np.count_nonzero(spared) < len(members)
    return detached[component]


def _unattached(pts, spacing, dense, component, count, order, bounds, apart, kept_anyway) -> np.ndarray:
    """Per component: an apart group that no chain of attachments joins to a component kept anyway."""
    tree = cKDTree(pts)
    parent = np.arange(len(count))

    def find(c):
        while parent[c] != c:
            parent[c] = parent[parent[c]]
            c = parent[c]
        return c

    for c in np.flatnonzero(apart & (count >= MIN_SEEKING_GROUP) & (count < len(pts))):
        members = order[bounds[c]:bounds[c + 1]]
        # The point itself, its group and the outside candidates.
        dist, idx = tree.query(pts[members], k=min(count[c] + ATTACH_OUTSIDE_CANDIDATES, len(pts)))
        for member, row_dist, row_idx in zip(members, dist, idx):
            outside = np.flatnonzero(component[row_idx] != c)[:ATTACH_OUTSIDE_CANDIDATES]
            within = outside[row_dist[outside] <= GROUP_ATTACH_FACTOR * spacing[member]]
            parts = within[dense[row_idx[within]] & (count[component[row_idx[within]]] >= MIN_ATTACHED_GROUP)]
            if len(parts) == 0:
                continue
            other, gap = row_idx[parts[0]], row_dist[parts[0]]
            target = component[other]
            if (gap <= GROUP_ATTACH_FACTOR * min(spacing[member], spacing[other])
                    and (spacing[other] <= ATTACHED_SPACING_RATIO * spacing[member]
                         or kept_anyway[target])):
                a, b = find(c), find(target)
                parent[max(a, b)] = min(a, b)
    roots = np.array([find(c) for c in range(len(count))])
    kept = np.zeros(len(count), dtype=bool)
    kept[roots[kept_anyway]] = True
    return apart & ~kept[roots]


def veil_points(points, k_neighbors: int, viewpoint) -> tuple[np.ndarray, float]:
    """``(veil, angular_step)``: the step is the median over the cloud of spacing / range from
    ``viewpoint`` (spacing: mean distance to the ``SPACING_NEIGHBORS`` nearest), and a point is a veil
    point when the mean range difference to those nearest, over its range, exceeds ``VEIL_RATIO``
    times the step, or ``VEIL_SHEET_RATIO`` times it where its ``VEIL_SHEET_NEIGHBORS`` nearest and
    itself lie on a sheet along its line of sight: the covariance's middle eigenvalue above
    ``VEIL_SHEET_SPREAD`` times the largest, its normal within ``VEIL_SHEET_COSINE`` of square to the
    line of sight, and its two nearest neighbours not more than ``VEIL_LINE_DEGREES`` apart seen from it; or
    its mean range difference exceeds ``VEIL_UNCONTINUED_RATIO`` steps where none of its k neighbours continues it
    (its ray, as the chord between unit rays, within ``VEIL_CONTINUATION_STEPS`` steps and its range within
    ``VEIL_RATIO`` steps of the point's) and it and its k neighbours have a surface variation of at most
    ``VEIL_UNCONTINUED_FLATNESS``, or fewer than ``VEIL_VOLUME_CONTINUED_SHARE`` of its k neighbours are continued so
    (a veil filling the volume behind a canopy); or, at most ``VEIL_RAY_FLATNESS``, where no adjacent ray continues
    it either (:func:`_uncontinued_by_rays`)."""
    pts = _as_points(points)
    viewpoint = np.asarray(viewpoint, dtype=np.float64)
    if not np.all(np.isfinite(viewpoint)):
        raise ValueError("the viewpoint must be finite")
    dist, idx = neighbors(pts, k_neighbors)
    nearest = min(k_neighbors, SPACING_NEIGHBORS)
    spacing = dist[:, :nearest].mean(axis=1)
    distance = np.linalg.norm(pts - viewpoint, axis=1)
    seen = distance > 0
    with np.errstate(divide="ignore", invalid="ignore"):
        range_gap = np.abs(distance[idx] - distance[:, None]) / distance[:, None]  # per neighbour, over the range
        angular = np.where(seen, spacing / distance, 0.0)
        radial = np.where(seen, range_gap[:, :nearest].mean(axis=1), 0.0)
    step = float(np.median(angular))
    ratio = np.where(_on_sheet_along_sight(pts, idx, viewpoint, distance) & seen, VEIL_SHEET_RATIO, VEIL_RATIO)
    veil = radial > ratio * step
    with np.errstate(divide="ignore", invalid="ignore"):
        rays = (pts - viewpoint) / distance[:, None]
        chord = np.linalg.norm(rays[idx] - rays[:, None, :], axis=2)
        continued_at = np.where(distance[idx] > 0, np.maximum(chord / VEIL_CONTINUATION_STEPS, range_gap / VEIL_RATIO),
                                np.inf).min(axis=1)
        continued = ~seen | (continued_at <= step)  # a point at the viewpoint itself counts as continued
    uncontinued = np.flatnonzero(~veil & seen & (radial > VEIL_UNCONTINUED_RATIO * step) & ~continued)
    if len(uncontinued):
        veil[uncontinued] = ((_surface_variation(pts, uncontinued, idx[uncontinued]) <= VEIL_UNCONTINUED_FLATNESS) |
                             (continued[idx[uncontinued]].mean(axis=1) < VEIL_VOLUME_CONTINUED_SHARE))
    by_rays = np.flatnonzero(~veil & (radial > VEIL_UNCONTINUED_RATIO * step) &
                               _uncontinued_by_rays(pts, viewpoint, distance, step))
    if len(by_rays):
        veil[by_rays] = _surface_variation(pts, by_rays, idx[by_rays]) <= VEIL_RAY_FLATNESS
    return veil, step


def _uncontinued_by_rays(pts, viewpoint, distance, step) -> np.ndarray:
    """The points seen from ``viewpoint`` (at ``distance``) that no adjacent ray continues: of their
    ``VEIL_RAY_NEIGHBORS`` nearest rays (unit vectors from the viewpoint, the point's own dropped by index) within
    ``VEIL_CONTINUATION_STEPS`` angular ``step`` s, none returns within ``VEIL_RAY_RANGE_STEPS`` steps (times the
    range) of the point's range, and none (q1) lines up with the one of its own such rays (q2, the first nearest to
    the ray beyond q1, 2 q1 − p, within ``VEIL_RAY_ALIGN_STEPS`` steps of it) so that 2 r1 − r2 lies within that of
    the point's range: the range does not continue, flat or in a straight line, onto any side. A lone pair's
    continuation of each other does not count: of each one's usable rays only the other returns within
    ``VEIL_PAIR_STEPS`` steps of its range, and another farther than that."""
    n = len(pts)
    seen = distance > 0
    count = min(VEIL_RAY_NEIGHBORS, n - 1)
    if count < 1:
        return np.zeros(n, dtype=bool)
    rays = _rays(pts, viewpoint, distance)
    chord, adjacent = neighbors(rays, count)
    usable = (chord <= VEIL_CONTINUATION_STEPS * step) & seen[adjacent] & seen[:, None]
    tolerance = VEIL_RAY_RANGE_STEPS * step * distance
    ranges = distance[adjacent]
    gap = np.abs(ranges - distance[:, None])
    plain = usable & (gap <= tolerance[:, None])
    close = usable & (gap <= (VEIL_PAIR_STEPS * step * distance)[:, None])
    partner = adjacent[np.arange(n), close.argmax(axis=1)]
    lone = (close.sum(axis=1) == 1) & (close[partner].sum(axis=1) == 1)
    lone &= adjacent[partner, close[partner].argmax(axis=1)] == np.arange(n)
    lone &= (usable & (ranges - distance[:, None] > (VEIL_PAIR_STEPS * step * distance)[:, None])).any(axis=1)
    continued = (plain.sum(axis=1) > 1) | (plain.any(axis=1) & ~lone)
    for begin in range(0, n, _RAY_CHUNK):
        rows = slice(begin, min(n, begin + _RAY_CHUNK))
        near = adjacent[rows]
        beyond = adjacent[near]  # each q1's own rays
        target = 2.0 * rays[near] - rays[rows][:, None, :]
        gap = np.where(usable[near], np.linalg.norm(rays[beyond] - target[:, :, None, :], axis=3), np.inf)
        pick = gap.argmin(axis=2)[..., None]
        q2 = np.take_along_axis(beyond, pick, 2)[..., 0]
        aligned = np.take_along_axis(gap, pick, 2)[..., 0] <= VEIL_RAY_ALIGN_STEPS * step
        linear = np.abs(2.0 * ranges[rows] - distance[q2] - distance[rows][:, None]) <= tolerance[rows][:, None]
        continued[rows] |= (usable[rows] & aligned & linear).any(axis=1)
    return seen & ~continued


def _near_side_of_kept(pts, dist, idx, removed, chosen, viewpoint, step) -> np.ndarray:
    """Whether each ``chosen`` point lies on the near side of a volume of kept points seen from ``viewpoint``
    (pco::kNearSide…): none of its ``VEIL_RAY_NEIGHBORS`` nearest rays within ``VEIL_CONTINUATION_STEPS`` angular
    ``step`` s (at least two) returns more than ``NEAR_SIDE_STEPS`` steps (times its range) nearer; its neighbours
    (``dist``, ``idx``) have their centroid beyond it along its ray and it within ``NEAR_SIDE_SIGMAS`` of their spread
    across the ray; fewer than ``NEAR_SIDE_REMOVED_SHARE`` of them are ``removed``; and its gap to the nearest is at
    most ``INSIDE_VOLUME_GAP_RATIO`` times the median of their spacings, to the nearest kept one at most
    ``NEAR_SIDE_KEPT_GAP_RATIO`` times."""
    out = np.zeros(len(chosen), dtype=bool)
    count = min(VEIL_RAY_NEIGHBORS, len(pts) - 1)
    if len(chosen) == 0 or count < 2:
        return out
    viewpoint = np.asarray(viewpoint, dtype=np.float64)
    distance = np.linalg.norm(pts - viewpoint, axis=1)
    seen = distance > 0
    rays = _rays(pts, viewpoint, distance)
    chord, adjacent = neighbors(rays, count, chosen)
    usable = (chord <= VEIL_CONTINUATION_STEPS * step) & seen[adjacent]
    range_ = distance[chosen]
    hidden = (usable & (distance[adjacent] < (range_ - NEAR_SIDE_STEPS * step * range_)[:, None])).any(axis=1)
    around, gaps = idx[chosen], dist[chosen]
    k = around.shape[1]
    typical = np.median(_spacing(dist, idx)[around], axis=1)
    kept = ~removed[around]
    kept_gap = np.where(kept.any(axis=1), gaps[np.arange(len(chosen)), kept.argmax(axis=1)], np.inf)
    offsets = pts[around] - pts[chosen][:, None, :]
    mean = offsets.mean(axis=1)
    ray = rays[chosen]
    across = offsets - np.einsum("nki,ni->nk", offsets, ray)[:, :, None] * ray[:, None, :]
    centred = across - across.mean(axis=1)[:, None, :]
    spread, axes = np.linalg.eigh(np.einsum("nki,nkj->nij", centred, centred) / k)
    along = np.einsum("nij,ni->nj", axes, across.mean(axis=1))
    out[:] = (seen[chosen] & (usable.sum(axis=1) >= 2) & ~hidden
              & (removed[around].sum(axis=1) < NEAR_SIDE_REMOVED_SHARE * k)
              & (gaps[:, 0] <= INSIDE_VOLUME_GAP_RATIO * typical) & (kept_gap <= NEAR_SIDE_KEPT_GAP_RATIO * typical)
              & (np.einsum("ni,ni->n", mean, ray) > 0)
              & np.all(along[:, 1:] ** 2 <= NEAR_SIDE_SIGMAS ** 2 * spread[:, 1:], axis=1))
    return out


def estimate_viewpoint(points) -> dict:
    """The station of a single-station scan, from its sampling: ``found``, ``position``, ``spread`` (median
    absolute deviation of log(nearest gap / range)) and ``range_ratio`` (90th over 10th percentile of the
    ranges). Fitted on ``VIEWPOINT_SAMPLE_POINTS`` points spread over the cloud's order: log gap = log Δ +
    log ‖p − c‖ by Gauss–Newton with Huber weights (scale ``VIEWPOINT_MAX_SPREAD``) from the reweighted
    linear fit ‖q‖² = α gap² + 2 q·c + β (rows over gap²), from the sample's centre and from a diagonal away
    from it along each axis, keeping the smallest spread; found when the spread is at most
    ``VIEWPOINT_MAX_SPREAD`` and the range ratio at least ``VIEWPOINT_MIN_RANGE_RATIO``; never from fewer than
    ``VIEWPOINT_MIN_FIT_POINTS`` usable sample points (a nearest gap above 0)."""
    pts = _as_points(points)
    none = {"found": False, "position": np.zeros(3), "spread": np.inf, "range_ratio": 0.0}
    n = len(pts)
    if n < 2:
        return none
    m = min(n, VIEWPOINT_SAMPLE_POINTS)
    sample = pts[(np.arange(m) * n) // m]
    gap = cKDTree(pts).query(sample, k=2)[0][:, 1]
    usable = np.isfinite(gap) & (gap > 0)
    sample, gap = sample[usable], gap[usable]
    if len(sample) < VIEWPOINT_MIN_FIT_POINTS:
        return none
    centre = sample.mean(axis=0)
    q = sample - centre
    diagonal = float(np.linalg.norm(np.ptp(q, axis=0)))
    if not diagonal > 0:
        return none
    log_gap = np.log(gap)
    starts = [] if (linear := _linear_station(q, gap, diagonal)) is None else [linear]
    starts += [np.zeros(3)] + [sign * diagonal * np.eye(3)[axis] for axis in range(3) for sign in (-1.0, 1.0)]
    best, spread = None, np.inf
    for start in starts:
        station = _refined_station(q, log_gap, start, diagonal)
        if station is None:
            continue
        residual = log_gap - np.log(np.linalg.norm(q - station, axis=1))
        candidate = float(np.median(np.abs(residual - np.median(residual))))
        if candidate < spread:
            best, spread = station, candidate
    if best is None:
        return none
    ordered = np.sort(np.linalg.norm(q - best, axis=1))
    last = len(ordered) - 1
    low = ordered[int(0.1 * last)]
    ratio = float(ordered[int(0.9 * last)] / low) if low > 0 else 0.0
    return {"found": spread <= VIEWPOINT_MAX_SPREAD and ratio >= VIEWPOINT_MIN_RANGE_RATIO,
            "position": best + centre, "spread": spread, "range_ratio": ratio}


def _linear_station(q, gap, diagonal):
    """The reweighted linear start of :func:`estimate_viewpoint` (relative to the sample's centre), or None."""
    gap_sq = gap * gap
    rows = np.c_[gap_sq, 2 * q, np.ones(len(q))] / gap_sq[:, None]
    target = np.sum(q * q, axis=1) / gap_sq
    weight = np.ones(len(q))
    for _ in range(_VIEWPOINT_LINEAR_ITERATIONS):
        try:
            solution = np.linalg.solve((rows * weight[:, None]).T @ rows, (rows * weight[:, None]).T @ target)
        except np.linalg.LinAlgError:  # gaps that do not vary: no station
            return None
        residual = np.abs(rows @ solution - target)
        scale = _MAD_TO_SIGMA * np.median(residual)
        weight = 1.0 / np.maximum(1.0, residual / scale) if scale > 0 else np.ones(len(q))
    station = solution[1:4]
    if not (solution[0] > 0 and np.all(np.isfinite(station))) or np.linalg.norm(station) > _VIEWPOINT_MAX_DISTANCE * diagonal:
        return None
    return station


def _refined_station(q, log_gap, station, diagonal):
    """Gauss–Newton of :func:`estimate_viewpoint` from ``station``; None where it diverges."""
    log_step = float(np.median(log_gap - np.log(np.linalg.norm(q - station, axis=1))))
    for _ in range(_VIEWPOINT_FIT_ITERATIONS):
        v = q - station
        range_sq = np.sum(v * v, axis=1)
        seen = range_sq > 0
        v, range_sq = v[seen], range_sq[seen]
        residual = log_gap[seen] - log_step - 0.5 * np.log(range_sq)
        weight = 1.0 / np.maximum(1.0, np.abs(residual) / VIEWPOINT_MAX_SPREAD)
        jacobian = np.c_[v / range_sq[:, None], -np.ones(len(v))]
        try:
            step = -np.linalg.solve((jacobian * weight[:, None]).T @ jacobian, (jacobian * weight[:, None]).T @ residual)
        except np.linalg.LinAlgError:
            return None
        if not np.all(np.isfinite(step)):
            return None
        station = station + step[:3]
        log_step += step[3]
        if np.linalg.norm(station) > _VIEWPOINT_MAX_DISTANCE * diagonal:
            return None
        if np.linalg.norm(step[:3]) < 1e-9 * diagonal:
            break
    return station


def _on_sheet_along_sight(pts, idx, viewpoint, distance) -> np.ndarray:
    count = min(idx.shape[1], VEIL_SHEET_NEIGHBORS)
    if count < 3:
        return np.zeros(len(pts), dtype=bool)
    offsets = pts[idx[:, :count]] - pts[:, None, :]
    first, second = offsets[:, 0], offsets[:, 1]
    opposite = np.einsum("ij,ij->i", first, second) < (np.cos(np.deg2rad(VEIL_LINE_DEGREES))
                                                       * np.linalg.norm(first, axis=1) * np.linalg.norm(second, axis=1))
    around = np.concatenate([np.zeros((len(pts), 1, 3)), offsets], axis=1)  # the point itself at the origin
    centred = around - around.mean(axis=1, keepdims=True)
    eigenvalues, eigenvectors = np.linalg.eigh(np.einsum("nki,nkj->nij", centred, centred))
    with np.errstate(divide="ignore", invalid="ignore"):
        along = (pts - viewpoint) / distance[:, None]
    square = np.abs(np.einsum("ni,ni->n", eigenvectors[:, :, 0], along)) < VEIL_SHEET_COSINE
    return ~opposite & (eigenvalues[:, 1] > VEIL_SHEET_SPREAD * eigenvalues[:, 2]) & square


def automatic_threshold(probabilities, density_scale: str = "surroundings") -> float:
    """The δ chosen when the user asks for an automatic one: 1 − exp(−``SURROUNDINGS_RATIO``) under the
    surroundings scale, else median + max(4 robust σ, 0.05), at most 1."""
    if density_scale == "surroundings":
        return float(1.0 - np.exp(-SURROUNDINGS_RATIO))
    pro = np.asarray(probabilities, dtype=np.float64)
    if pro.size == 0:
        return 1.0
    center = np.median(pro)
    spread = max(AUTOMATIC_THRESHOLD_SIGMAS * _MAD_TO_SIGMA * np.median(np.abs(pro - center)), _MIN_THRESHOLD_GAP)
    return float(min(1.0, center + spread))


def select_outliers(points, k_neighbors: int = 50, density_scale: str = "surroundings", min_component_size: int = 30,
                    prob_threshold: float = 0.0, viewpoint=None) -> dict:
    """Stage 1 and its decision as the filters apply it (pco::selectOutliers): ``pro``, ``detached``, ``veil`` (None
    without a ``viewpoint``), ``angular_step``, ``structure`` (under the surroundings scale only), the δ applied as ``threshold`` (``prob_threshold``,
    0: automatic), ``among_strays``, ``reasons`` (0 kept, 1 sparse, 2 small group, 3 veil, 4 among strays) and
    ``selected``."""
    pts = _checked(points, k_neighbors, density_scale, min_component_size)
    if len(pts):
        dist, idx, pro = _probabilities(pts, k_neighbors, density_scale)
    else:
        pro = np.empty(0)
    threshold = prob_threshold if prob_threshold > 0 else automatic_threshold(pro, density_scale)
    veil, step = veil_points(pts, k_neighbors, viewpoint) if viewpoint is not None else (None, 0.0)
    structure = _structure(pts, pro, threshold, k_neighbors, density_scale, veil, viewpoint)
    detached = (_detached_components(pts, dist, idx, min_component_size, (pro < threshold) | structure)
                if len(pts) and min_component_size > 0 else np.zeros(len(pts), dtype=bool))
    strays = (among_strays(pts, pro, threshold, structure, k_neighbors, viewpoint, min_component_size)
              if density_scale == "surroundings" else np.zeros(len(pro), dtype=bool))
    def reasons_of(structure):
        return np.select([structure, pro >= threshold, np.zeros_like(structure) if veil is None else veil, strays,
                          detached], [0, 1, 3, 4, 2], 0)

    reasons = reasons_of(structure)
    if viewpoint is not None and density_scale == "surroundings" and len(pts):
        candidates = np.flatnonzero((reasons != 0) & (reasons != 4))
        structure = structure.copy()
        structure[candidates] = _near_side_of_kept(pts, dist, idx, reasons != 0, candidates, viewpoint, step)
        reasons = reasons_of(structure)
    return {"pro": pro, "detached": detached, "veil": veil, "angular_step": step, "structure": structure,
            "among_strays": strays,
            "threshold": threshold, "reasons": reasons, "selected": reasons != 0}


def outlier_mask(pro, detached, prob_threshold: float, veil=None) -> np.ndarray:
    """True where pro ≥ δ (Eq 4 negated), the point is detached or (given) a veil point: stage 1's decision
    before the structure rules (select_outliers applies them)."""
    mask = (np.asarray(pro) >= prob_threshold) | np.asarray(detached, dtype=bool)
    return mask if veil is None else mask | np.asarray(veil, dtype=bool)


def outlier_score(pro, selected, prob_threshold: float) -> np.ndarray:
    """The filters' vertex quality: pro, or 1 where a point is selected though its pro is below δ
    (a small group or a veil point)."""
    pro = np.asarray(pro, dtype=np.float64)
    return np.where(np.asarray(selected, dtype=bool) & (pro < prob_threshold), 1.0, pro)


def project_to_local_planes(points, k_neighbors: int = 10, max_surface_variation: float = 0.002,
                            noise_guard_factor: float = 3.0, plane_scales: int = 3,
                            min_deviation_sigmas: float = 2.0, fit_quadrics: bool = True,
                            thin_parts: bool = True, neighbour_surfaces: bool = True,
                            plane_guard_factor: float = 5.0) -> np.ndarray:
    """Each point moved onto a PCA plane of its nearest neighbours (Eq 5–7).

    The plane is the flattest (lowest surface variation λ0 / (λ0 + λ1 + λ2); the first on ties) of those
    fitted to the k, 2k, … ``plane_scales`` × k nearest neighbours that the cloud holds (k always).
    Planes are fitted to the input positions; a point keeps its position when no scale spans a plane
    (coincident or collinear neighbours), when it lies within ``min_deviation_sigmas`` × √λ0 of the
    plane, or when the plane's surface variation exceeds the guard, max(``max_surface_variation``,
    ``noise_guard_factor`` × the median surface variation over the points with a plane; the upper
    median): edges and corners for this cloud's noise.

    With ``fit_quadrics`` (on at least 7 neighbours), a quadric height field is also least-squares fitted
    over the chosen plane: the point moves, along the plane's normal onto the quadric, only when it lies
    off both by more than ``min_deviation_sigmas`` of their residuals' standard deviations (over m − 3
    and m − 6 degrees of freedom), and its surface variation is the quadric's residual variance over the
    covariance's trace. Such a point also fails the guard when its plane's surface variation exceeds
    max(``max_surface_variation``, ``plane_guard_factor`` × the median of those planes over the points with a quadric;
    the upper median; none with 0): a quadric over a few neighbours bends round a sharp edge.

    With ``thin_parts``, a point whose plane fails the guard takes a second look (_onto_nearer_sheet): its
    neighbours split along its nearest neighbour's normal at their heights' widest gap may be two parallel
    sheets, the faces of a thin part, with the point in neither; then it moves onto the nearer sheet's plane
    when it lies off it by more than ``min_deviation_sigmas`` of the sheet's √λ0. Before the guard, a point its fit
    moves (its own or, below, its neighbours') whose own fit crosses both faces of a thin part around it goes by
    the nearer face instead (_onto_thin_part_face).

    With ``neighbour_surfaces``, a point its own fit leaves in place is checked against its first ``k_neighbors``
    neighbours' surfaces (plane or quadric), those apart from it with a residual σ above a thousandth of their reach,
    whose variation is at most its own and whose farthest fitted
    neighbour lies at least as far from them as its footprint from their centroid: when at least
    NEIGHBOUR_SURFACE_MIN_VOTERS vote and more than half have it off by more than NEIGHBOUR_SURFACE_SIGMAS and at most
    NEIGHBOUR_SURFACE_MAX_SIGMAS of their residual σ (the quadric's, else √(λ0 m / (m − 3))), it moves along the
    nearest such neighbour's normal onto its surface; the guard still reads its own variation.
    """
    pts = _as_points(points)
    if len(pts) == 0:
        return np.empty((0, 3))
    _check_k("project_to_local_planes", k_neighbors, 3, len(pts))
    if not 0 < max_surface_variation <= 1:
        raise ValueError(f"max_surface_variation must be in (0, 1], got {max_surface_variation}")
    if not (np.isfinite(noise_guard_factor) and noise_guard_factor >= 0):
        raise ValueError(f"noise_guard_factor must be finite and >= 0, got {noise_guard_factor}")
    if not (np.isfinite(plane_guard_factor) and plane_guard_factor >= 0):
        raise ValueError(f"plane_guard_factor must be finite and >= 0, got {plane_guard_factor}")
    if not (np.isfinite(min_deviation_sigmas) and min_deviation_sigmas >= 0):
        raise ValueError(f"min_deviation_sigmas must be finite and >= 0, got {min_deviation_sigmas}")
    if plane_scales < 1:
        raise ValueError(f"plane_scales must be >= 1, got {plane_scales}")
    widest = min(k_neighbors * plane_scales, len(pts) - 1)
    dist, idx = neighbors(pts, widest)
    offsets = pts[idx] - pts[:, None, :]
    best = np.full(len(pts), np.inf)
    best_count = np.zeros(len(pts), dtype=int)
    mean = np.zeros((len(pts), 3))
    normal = np.zeros((len(pts), 3))
    smallest = np.zeros(len(pts))
    for scale in range(1, plane_scales + 1):
        if scale > 1 and scale * k_neighbors > widest:
            break
        count = min(scale * k_neighbors, widest)
        part = offsets[:, :count]
        centre = part.mean(axis=1)
        centred = part - centre[:, None, :]
        eigenvalues, eigenvectors = np.linalg.eigh(np.einsum("nki,nkj->nij", centred, centred) / count)
        defined = eigenvalues[:, 1] > _MIN_PLANARITY * eigenvalues[:, 2]
        variation = np.where(defined, eigenvalues[:, 0] / np.where(defined, eigenvalues.sum(axis=1), 1.0), np.inf)
        flatter = variation < best
        best[flatter] = variation[flatter]
        mean[flatter] = centre[flatter]
        normal[flatter] = eigenvectors[flatter, :, 0]
        smallest[flatter] = eigenvalues[flatter, 0]
        best_count[flatter] = count
    defined = np.isfinite(best)
    deviation = np.einsum("ni,ni->n", -mean, normal)
    off_plane = np.abs(deviation) > min_deviation_sigmas * np.sqrt(np.maximum(smallest, 0.0))
    sigma_sq = np.maximum(smallest, 0.0) * best_count / np.maximum(best_count - 3, 1)
    quadric = (np.zeros(len(pts), bool), *(np.zeros((len(pts), 3)),) * 2, np.zeros((len(pts), 6)), sigma_sq)
    plane_variation = best.copy()
    if fit_quadrics:
        best, deviation, off_plane, quadric = _quadric_fits(offsets, best_count, mean, normal, smallest, best,
                                                            deviation, off_plane, min_deviation_sigmas)
        sigma_sq = np.where(quadric[0], quadric[4], sigma_sq)
    projected = pts - deviation[:, None] * normal
    if neighbour_surfaces:
        reach_sq = np.where(defined, dist[np.arange(len(pts)), np.maximum(best_count, 1) - 1] ** 2, 0.0)
        candidates = np.flatnonzero(defined & ~off_plane)
        rows, moved = _onto_neighbour_surfaces(pts, idx, min(k_neighbors, widest), np.where(defined, best, np.nan),
                                               pts + mean, normal, sigma_sq, reach_sq, quadric, candidates)
        projected[rows] = moved
        off_plane[rows] = True
    if thin_parts:
        for i in np.flatnonzero(defined & off_plane):
            look = _onto_thin_part_face(pts[i], pts[idx[i]], best_count[i], min_deviation_sigmas)
            if look is not None:
                projected[i], off_plane[i] = look
    guard = max_surface_variation
    if noise_guard_factor > 0 and defined.any():
        guard = max(guard, noise_guard_factor * np.sort(best[defined])[defined.sum() // 2])
    guard = float(np.float32(guard))  # in single precision, as the plugin holds it
    fails = best > guard
    under_quadric = quadric[0]
    if plane_guard_factor > 0 and under_quadric.any():
        planes = np.sort(plane_variation[under_quadric])
        plane_guard = float(np.float32(max(max_surface_variation, plane_guard_factor * planes[len(planes) // 2])))
        fails |= under_quadric & (plane_variation > plane_guard)
    stay = ~defined | fails | ~off_plane
    projected[stay] = pts[stay]
    if thin_parts:
        for i in np.flatnonzero(defined & fails & defined[idx[:, 0]]):
            moved = _onto_nearer_sheet(pts[i], pts[idx[i]], normal[idx[i, 0]], min_deviation_sigmas)
            if moved is not None:
                projected[i] = moved
    return projected


def _onto_thin_part_face(point, around, fitted, sigmas):
    """Where ``point``, which its fit moves, goes when its neighbours ``around`` are the two faces of a thin part: split
    by their heights along their plane's normal with the least squared deviation from the two sides' means, fitted as
    two parallel planes (_parallel_faces), then given to the nearer plane, or to neither beyond FACES_TRIM_SPREADS
    robust σ of all their distances to it, until none changes (at most FACES_REFITS times); each side's own plane
    within 15° of the other's, the planes FACES_APART_SIGMAS of their residual σ apart, with neighbours of each among
    the first ``fitted``, which the point's own fit read. It stays (its own position) within ``sigmas`` of that σ of
    the nearer face, else moves onto it: (its position, whether it moves), or None where there are no such faces
    (pco::detail::ontoThinPartFace)."""
    count = len(around)
    fewest = int(np.ceil(max(SHEET_MIN_POINTS, SHEET_MIN_SHARE * count)))
    if count < 2 * fewest:
        return None
    offsets = around - point
    normal = _side_normal(offsets, np.ones(count, bool))
    if normal is None:
        return None
    heights = offsets @ normal
    order = np.argsort(heights, kind="stable")
    sorted_heights = heights[order]
    total, squares = np.cumsum(sorted_heights), np.cumsum(sorted_heights ** 2)
    splits = np.arange(fewest, count - fewest + 1)
    below = squares[splits - 1] - total[splits - 1] ** 2 / splits
    above = (squares[-1] - squares[splits - 1]) - (total[-1] - total[splits - 1]) ** 2 / (count - splits)
    side = np.zeros(count, int)  # 0 lower face, 1 upper, 2 neither
    side[order[splits[np.argmin(below + above)]:]] = 1
    for refit in range(FACES_REFITS + 1):
        if min((side == 0).sum(), (side == 1).sum()) < fewest:
            return None
        faces = _parallel_faces(offsets, side)
        if faces is None:
            return None
        centres, normal, sigma_sq = faces
        if refit == FACES_REFITS:
            break
        off = np.abs([(offsets - centre) @ normal for centre in centres])
        nearest = off.min(axis=0)
        moved_side = np.where(nearest > FACES_TRIM_SPREADS * _MAD_TO_SIGMA * np.median(nearest), 2,
                              (off[1] < off[0]).astype(int))
        if np.array_equal(moved_side, side):
            break
        side = moved_side
    lower, upper = _side_normal(offsets, side == 0), _side_normal(offsets, side == 1)
    if lower is None or upper is None or not abs(lower @ upper) >= SHEET_MIN_COSINE:
        return None
    sigma = np.sqrt(sigma_sq)
    if not abs((centres[1] - centres[0]) @ normal) > FACES_APART_SIGMAS * sigma:
        return None
    if not ((side[:fitted] == 0).any() and (side[:fitted] == 1).any()):
        return None  # its own fit lies on one face: it decides
    off = [-centre @ normal for centre in centres]
    nearer = 1 if abs(off[1]) < abs(off[0]) else 0
    if not abs(off[nearer]) > sigmas * sigma:
        return point, False
    return point - off[nearer] * normal, True


def _parallel_faces(offsets, side):
    """Two parallel planes through the centroids of a point's neighbour ``offsets`` on ``side`` 0 and 1: the two
    centroids, one normal (of both sides' pooled scatter) and the residual σ² (λ0 m / (m − 4)); None where that scatter
    is a line or a point."""
    centres = [offsets[side == face].mean(axis=0) for face in (0, 1)]
    centred = np.concatenate([offsets[side == face] - centres[face] for face in (0, 1)])
    eigenvalues, eigenvectors = np.linalg.eigh(centred.T @ centred / len(centred))
    if not eigenvalues[1] > _MIN_PLANARITY * eigenvalues[2]:
        return None
    return centres, eigenvectors[:, 0], max(eigenvalues[0], 0.0) * len(centred) / max(len(centred) - 4, 1)


def _side_normal(offsets, members):
    """The normal of the plane of the ``members`` of a point's neighbour ``offsets``; None where it is a line or a
    point."""
    side = offsets[members]
    centre = side.mean(axis=0)
    eigenvalues, eigenvectors = np.linalg.eigh((side - centre).T @ (side - centre) / len(side))
    if not eigenvalues[1] > _MIN_PLANARITY * eigenvalues[2]:
        return None
    return eigenvectors[:, 0]


def _onto_nearer_sheet(point, around, across, sigmas):
    """Where ``point`` goes when its neighbours ``around`` (sorted by distance) form two parallel sheets split at
    their heights' widest gap along ``across``, with the point in neither, and it lies off the nearer sheet's plane
    by more than ``sigmas`` of its √λ0, its footprint near the sheet's centre; None where it stays
    (pco::detail::ontoNearerSheet)."""
    heights = (around - point) @ across
    order = np.argsort(heights, kind="stable")
    sorted_heights = heights[order]
    low = int(np.argmax(np.diff(sorted_heights))) + 1  # the first of equal widest gaps
    count = len(around)
    if min(low, count - low) < max(SHEET_MIN_POINTS, SHEET_MIN_SHARE * count):
        return None
    lower, upper = sorted_heights[:low], sorted_heights[low:]
    if not sorted_heights[low] - sorted_heights[low - 1] > SHEET_GAP_SPREADS * max(lower.std(), upper.std()):
        return None
    if lower[0] <= 0 <= lower[-1] or upper[0] <= 0 <= upper[-1]:
        return None
    sheets = [around[order[:low]], around[order[low:]]]
    if not abs(lower.mean()) < abs(upper.mean()):
        sheets.reverse()
    planes = []
    for sheet in sheets:
        centre = sheet.mean(axis=0)
        eigenvalues, eigenvectors = np.linalg.eigh((sheet - centre).T @ (sheet - centre) / len(sheet))
        if not eigenvalues[1] > _MIN_PLANARITY * eigenvalues[2]:
            return None
        planes.append((centre, eigenvectors[:, 0], eigenvalues))
    (centre, normal, smallest), (_, other, _) = planes
    if not abs(normal @ other) >= SHEET_MIN_COSINE:
        return None
    deviation = (point - centre) @ normal
    if not abs(deviation) > sigmas * np.sqrt(max(smallest[0], 0.0)):
        return None
    footprint = point - centre - deviation * normal
    if not footprint @ footprint <= SHEET_FOOTPRINT ** 2 * (smallest[1] + smallest[2]):
        return None
    return point - deviation * normal


def _quadric_fits(offsets, count, mean, normal, smallest, variation, deviation, off, sigmas):
    """project_to_local_planes' quadric step: per point, on its chosen plane's ``count`` neighbours (where
    more than 6, the plane is defined, the footprints determine a quadric and it passes the point's footprint
    within the neighbours' heights give or take twice their span), the surface variation, the height above the quadric and whether the
    point lies off both plane and quadric; and the quadrics themselves, ``(fitted, axis_u, axis_v, coefficients,
    residual_variance)`` per point (zeros where none is fitted)."""
    variation, deviation, off = variation.copy(), deviation.copy(), off.copy()
    n = len(variation)
    quadric = (np.zeros(n, bool), np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 6)), np.zeros(n))
    for m in np.unique(count[(count > 6) & np.isfinite(variation)]):
        rows = np.flatnonzero((count == m) & np.isfinite(variation))
        local = offsets[rows, :m] - mean[rows, None, :]
        fitted, residual_variance, above, surfaces = _quadrics(local, -mean[rows], normal[rows], smallest[rows],
                                                               QUADRIC_REACH_SPANS, surfaces=True)
        rows, local = rows[fitted], local[fitted]
        total = np.einsum("nki,nki->n", local, local) / m  # the covariance's trace
        variation[rows] = residual_variance / total
        plane_sigma_sq = np.maximum(smallest[rows], 0.0) * m / (m - 3)
        off[rows] = (deviation[rows] ** 2 > sigmas ** 2 * plane_sigma_sq) & (above ** 2 > sigmas ** 2 * residual_variance)
        deviation[rows] = above
        for whole, part in zip(quadric, (np.ones(len(rows), bool), *surfaces, residual_variance)):
            whole[rows] = part
    return variation, deviation, off, quadric


def _onto_neighbour_surfaces(pts, idx, reads, variation, centroid, normal, sigma_sq, reach_sq, quadric, candidates):
    """project_to_local_planes' look at its ``candidates`` (points their own fit leaves in place) against the
    surfaces of their first ``reads`` neighbours (pco::detail::ontoNeighbourSurfaces): ``(rows, moved)``, the
    candidates that move and where to."""
    fitted, axis_u, axis_v, coefficients, _ = quadric
    neighbours = idx[candidates, :reads]
    offset = pts[candidates, None, :] - centroid[neighbours]
    height = np.einsum("nki,nki->nk", offset, normal[neighbours])
    u = np.einsum("nki,nki->nk", offset, axis_u[neighbours])
    v = np.einsum("nki,nki->nk", offset, axis_v[neighbours])
    c = coefficients[neighbours]
    surface = c[..., 0] + c[..., 1] * u + c[..., 2] * v + c[..., 3] * u * u + c[..., 4] * u * v + c[..., 5] * v * v
    above = height - np.where(fitted[neighbours], surface, 0.0)
    footprint_sq = np.maximum(np.einsum("nki,nki->nk", offset, offset) - height ** 2, 0.0)
    apart = np.any(pts[neighbours] != pts[candidates, None, :], axis=2)  # a duplicate of the point has its surface
    residual = sigma_sq > _MIN_PLANARITY * reach_sq  # pco::detail::hasResidual
    votes = apart & residual[neighbours] & (variation[neighbours] <= variation[candidates, None]) & \
        (footprint_sq <= reach_sq[neighbours])
    off = votes & (above ** 2 > NEIGHBOUR_SURFACE_SIGMAS ** 2 * sigma_sq[neighbours]) & \
        (above ** 2 <= NEIGHBOUR_SURFACE_MAX_SIGMAS ** 2 * sigma_sq[neighbours])
    voters, offs = votes.sum(axis=1), off.sum(axis=1)
    moves = residual[candidates] & (voters >= NEIGHBOUR_SURFACE_MIN_VOTERS) & (2 * offs > voters)
    nearest = np.argmax(off, axis=1)[moves]
    rows = np.flatnonzero(moves)
    chosen = neighbours[rows, nearest]
    moved = pts[candidates[rows]] - above[rows, nearest][:, None] * normal[chosen]
    return candidates[rows], moved


def _quadrics(local, point, n, smallest, reach_spans, surfaces=False):
    """Per row, the quadric height field least-squares fitted to m neighbours ``local`` (offsets from their
    centroid) over their plane (normal ``n``, smallest eigenvalue ``smallest``): ``(fitted, residual_variance,
    above)``, the last two for the fitted rows only, ``above`` the height of ``point`` (offset from the centroid)
    over it. Not fitted where the footprints do not determine a quadric, or (finite ``reach_spans``) where it
    passes the point's footprint farther outside the neighbours' heights than ``reach_spans`` of their span.
    With ``surfaces``, also the fitted rows' scaled tangent axes and coefficients, ``(axis_u, axis_v, coefficients)``."""
    m = local.shape[1]
    axis_u = np.cross(n, np.where(np.abs(n[:, :1]) < 0.9, [[1.0, 0, 0]], [[0, 1.0, 0]]))
    axis_u /= np.linalg.norm(axis_u, axis=1, keepdims=True)
    axis_v = np.cross(n, axis_u)

    def terms(u, v):
        return np.stack([np.ones_like(u), u, v, u * u, u * v, v * v], axis=-1)

    # Tangent coordinates in units of the neighbours' spread (√(λ1 + λ2)), as the plugin scales them.
    spread = np.sqrt(np.maximum(np.einsum("nki,nki->n", local, local) / m - smallest, 0.0))[:, None]
    axis_u, axis_v = axis_u / spread, axis_v / spread
    design = terms(np.einsum("nki,ni->nk", local, axis_u), np.einsum("nki,ni->nk", local, axis_v))
    height = np.einsum("nki,ni->nk", local, n)
    gram = np.einsum("nki,nkj->nij", design, design)
    scale = np.linalg.eigvalsh(gram)
    fitted = scale[:, 0] > MIN_QUADRIC_PIVOT * scale[:, -1]
    point, n, axis_u, axis_v, design, height, gram = (
        a[fitted] for a in (point, n, axis_u, axis_v, design, height, gram))
    coefficients = np.linalg.solve(gram, np.einsum("nki,nk->ni", design, height)[..., None])[..., 0]
    at_point = terms(np.einsum("ni,ni->n", point, axis_u), np.einsum("ni,ni->n", point, axis_v))
    surface = (at_point * coefficients).sum(axis=1)
    if np.isfinite(reach_spans):
        # A quadric passing the point's footprint farther outside its neighbours' heights extrapolates.
        lowest, highest = height.min(axis=1), height.max(axis=1)
        slack = reach_spans * (highest - lowest)
        inside = (surface >= lowest - slack) & (surface <= highest + slack)
        fitted[np.flatnonzero(fitted)[~inside]] = False
        point, n, axis_u, axis_v, design, height, coefficients, surface = (
            a[inside] for a in (point, n, axis_u, axis_v, design, height, coefficients, surface))
    residual_variance = ((height - np.einsum("nki,ni->nk", design, coefficients)) ** 2).sum(axis=1) / (m - 6)
    above = np.einsum("ni,ni->n", point, n) - surface
    if surfaces:
        return fitted, residual_variance, above, (axis_u, axis_v, coefficients)
    return fitted, residual_variance, above

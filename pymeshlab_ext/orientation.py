# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
"""Consistent signs for a point cloud's normals, across thin parts.

MeshLab's normals for point sets propagate the orientation over a spanning tree of the neighbour
graph that prefers edges between points whose normals are parallel. On a part only a few spacings
thick (a plate, a wing, a leaf) the two sheets' normals are parallel too, so the tree crosses the
gap and both sheets end up facing the same way: Screened Poisson then cancels them out.

Here an edge also costs how far its offset runs along both normals: neighbours on one sheet lie in
each other's tangent planes (cost near 0), neighbours on opposite sheets lie along the normals
(cost near 1), so the tree follows each sheet and turns round the rim. Each connected part then
faces the way most of its normals point away from its centroid (outwards, on a closed surface).
"""
from __future__ import annotations

import numpy as np

NORMAL_NEIGHBORS = 10
"""Neighbours per point in the graph the orientation propagates over (as the normals' own k)."""


def sheet_edges(points: np.ndarray, normals: np.ndarray, k: int = NORMAL_NEIGHBORS):
    """Each point's edges to its k nearest neighbours, as endpoints (a, b), and each edge's cost:
    1 − |n_a·n_b| (the normals turn) + |n_a·u|·|n_b·u|, u the unit offset (it crosses a thin gap).
    The cost is symmetric, so an edge listed from both ends counts as one."""
    from scipy.spatial import cKDTree

    n = len(points)
    neighbors = cKDTree(points).query(points, min(k, n - 1) + 1, workers=-1)[1][:, 1:]
    cost = np.empty(neighbors.shape)
    for column, b in enumerate(neighbors.T):  # one neighbour rank at a time: n-sized temporaries
        offset = points[b] - points
        offset /= np.maximum(np.linalg.norm(offset, axis=1), np.finfo(float).tiny)[:, None]
        turn = 1.0 - np.abs(np.einsum("ij,ij->i", normals, normals[b]))
        cost[:, column] = turn + np.abs(np.einsum("ij,ij->i", normals, offset) * np.einsum("ij,ij->i", normals[b], offset))
    return np.repeat(np.arange(n), neighbors.shape[1]), neighbors.ravel(), cost.ravel()


def consistent_signs(points: np.ndarray, normals: np.ndarray, k: int = NORMAL_NEIGHBORS) -> np.ndarray:
    """±1 per point such that ``normals * signs[:, None]`` is consistently oriented over each connected
    part of the neighbour graph (see the module's docstring)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import breadth_first_order, connected_components, minimum_spanning_tree

    points = np.asarray(points, dtype=np.float64)
    normals = np.asarray(normals, dtype=np.float64)
    n = len(points)
    if n < 2:
        return np.ones(n)
    a, b, cost = sheet_edges(points, normals, k)
    # Zero-cost edges would vanish from the sparse matrix: every cost is lifted by the same amount.
    tree = minimum_spanning_tree(coo_matrix((cost + 1e-9, (a, b)), shape=(n, n)).tocsr())
    parts, part = connected_components(tree, directed=False)
    # One traversal for the whole forest: a virtual root (index n) joined to each part's first point.
    first = np.unique(part, return_index=True)[1]
    ta, tb = tree.nonzero()
    forest = coo_matrix((np.ones(len(ta) + parts), (np.concatenate([ta, np.full(parts, n)]),
                                                    np.concatenate([tb, first]))), shape=(n + 1, n + 1))
    _, parent = breadth_first_order(forest.tocsr(), n, directed=False, return_predecessors=True)
    parent[n] = n  # the root's own (the traversal gives it none); each part's first point hangs on it
    step = np.ones(n + 1)
    real = np.flatnonzero(parent[:n] != n)
    step[real] = np.where(np.einsum("ij,ij->i", normals[real], normals[parent[real]]) < 0, -1.0, 1.0)
    # Each point's sign is the product of the flips on its path to the root: pointer jumping.
    while np.any(parent != n):
        step *= step[parent]
        parent = parent[parent]
    signs = step[:n]
    centre = np.stack([np.bincount(part, weights=points[:, i], minlength=parts) for i in range(3)], axis=1)
    centre /= np.bincount(part, minlength=parts)[:, None]
    outward = np.sign(np.einsum("ij,ij->i", normals * signs[:, None], points - centre[part]))
    signs *= np.where(np.bincount(part, weights=outward, minlength=parts) < 0, -1.0, 1.0)[part]
    return signs

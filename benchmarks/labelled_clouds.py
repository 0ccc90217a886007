# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
"""Labelled noisy point clouds sampled from meshes, for tests and benchmarks.

Every point carries a label: ``INLIER`` (surface sample plus Gaussian scanner noise), ``SPARSE``
(uniform in the enlarged bounding box, more than 5 local spacings from the surface), ``CLUSTER`` (dense blobs of 5–30
points detached from the surface) or ``NON_ISOLATED`` (surface samples pushed off along the normal
by several noise sigmas). Lengths are in units of the mean sample spacing h = sqrt(area / n);
"away from the surface" is measured in local spacings (at least h), so that where the density ratio
thins the sample out, outliers are still farther from the surface than its own points are apart.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

INLIER, SPARSE, CLUSTER, NON_ISOLATED = 0, 1, 2, 3
LABEL_NAMES = {INLIER: "inlier", SPARSE: "sparse", CLUSTER: "cluster", NON_ISOLATED: "non_isolated"}
BLOB_TRIES = 1_000_000  # blob centres missed in a row before their box grows (the plate at 5 000 samples, seed 11: 342 k)


@dataclass(frozen=True)
class CloudSpec:
    """The knobs of one labelled cloud."""

    n_surface: int = 30000
    sparse_share: float = 0.03        # of the surface sample count
    cluster_share: float = 0.02
    non_isolated_share: float = 0.03
    noise_sigma: float = 0.1          # scanner noise, in spacings h
    push_sigmas: tuple = (5.0, 10.0)  # how far non-isolated outliers leave the surface, in noise sigmas
    density_ratio: float = 1.0        # sampling density falls off along x by this factor
    seed: int = 0


def box_mesh(size=(1.0, 0.6, 0.4)) -> tuple[np.ndarray, np.ndarray]:
    """A closed box: six faces, twelve triangles, sharp edges everywhere."""
    sx, sy, sz = size
    v = np.array([[x, y, z] for x in (0, sx) for y in (0, sy) for z in (0, sz)], dtype=float)
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    faces = [(a, b, c) for a, b, c, d in quads] + [(a, c, d) for a, b, c, d in quads]
    return v, np.array(faces)


def plate_mesh() -> tuple[np.ndarray, np.ndarray]:
    """A thin plate: a box 1 × 0.6 × 0.015, 2.3 spacings thick at 30 000 samples."""
    return box_mesh((1.0, 0.6, 0.015))


def _sample_triangles(vertices, faces, n, rng, density_ratio):
    tri = vertices[faces]
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    area = 0.5 * np.linalg.norm(cross, axis=1)
    normals = cross / np.maximum(2 * area, 1e-300)[:, None]
    lo, hi = vertices[:, 0].min(), vertices[:, 0].max()
    points, point_normals = [], []
    count = 0
    while count < n:
        m = 2 * (n - count) + 1000
        face = rng.choice(len(faces), size=m, p=area / area.sum())
        r1, r2 = rng.random(m), rng.random(m)
        s = np.sqrt(r1)
        p = (1 - s)[:, None] * tri[face, 0] + (s * (1 - r2))[:, None] * tri[face, 1] + (s * r2)[:, None] * tri[face, 2]
        # Density falls off exponentially along x, by density_ratio from one end to the other.
        accept = rng.random(m) < density_ratio ** (-(p[:, 0] - lo) / max(hi - lo, 1e-300))
        points.append(p[accept])
        point_normals.append(normals[face[accept]])
        count += int(accept.sum())
    return np.concatenate(points)[:n], np.concatenate(point_normals)[:n], area.sum()


def labelled_cloud(vertices, faces, spec: CloudSpec = CloudSpec()) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Samples a labelled cloud from a triangle mesh.

    Returns
    -------
    points : (n, 3) float64, shuffled
    labels : (n,) int8, one of INLIER, SPARSE, CLUSTER, NON_ISOLATED
    true_points : (n, 3) float64, the noise-free surface sample of each inlier and non-isolated
        point (NaN for the detached outliers), for measuring distances to the true surface
    """
    rng = np.random.default_rng(spec.seed)
    vertices = np.asarray(vertices, dtype=float)
    surface, normals, area = _sample_triangles(vertices, np.asarray(faces), spec.n_surface, rng, spec.density_ratio)
    spacing = np.sqrt(area / spec.n_surface)
    sigma = spec.noise_sigma * spacing
    points = surface + rng.normal(0.0, sigma, size=(len(surface), 1)) * normals
    labels = np.zeros(len(surface), dtype=np.int8)

    pushed = rng.choice(len(surface), size=int(spec.non_isolated_share * spec.n_surface), replace=False)
    offset = rng.uniform(*spec.push_sigmas, size=len(pushed)) * sigma * rng.choice([-1.0, 1.0], size=len(pushed))
    points[pushed] = surface[pushed] + offset[:, None] * normals[pushed]
    labels[pushed] = NON_ISOLATED

    surface_tree = cKDTree(surface)
    # Local spacing of the surface sample, in the units of h: the 8th-neighbour distance of a
    # uniform planar sample is sqrt(8 / π) h.
    local_h = surface_tree.query(surface, k=9)[0][:, 8] / np.sqrt(8 / np.pi)
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    # Detached outliers fill the bounding box grown by a tenth of each extent, and by at least 3 % of
    # the largest: a thin plate's would otherwise all lie in its own slab, a sparser rim of the plate.
    margin = 0.1 * np.maximum(hi - lo, 0.3 * (hi - lo).max())

    def far_from_surface(candidates, min_spacings):
        distance, nearest = surface_tree.query(candidates)
        return distance > min_spacings * np.maximum(local_h[nearest], spacing)

    sparse = np.empty((0, 3))
    n_sparse = int(spec.sparse_share * spec.n_surface)
    while len(sparse) < n_sparse:
        c = rng.uniform(lo - margin, hi + margin, size=(2 * n_sparse + 100, 3))
        sparse = np.concatenate([sparse, c[far_from_surface(c, 5.0)]])
    sparse = sparse[:n_sparse]

    blobs = []
    n_cluster = int(spec.cluster_share * spec.n_surface)
    blob_margin, misses = margin, 0
    while sum(len(b) for b in blobs) < n_cluster:
        centre = rng.uniform(lo - blob_margin, hi + blob_margin)
        if not far_from_surface(centre[None], 8.0)[0]:
            # A box with next to no room 8 spacings off the surface (a thin plate sampled coarsely: only its corners)
            # grows by half its margin after BLOB_TRIES misses in a row; the clouds that never miss so often are as
            # they were.
            misses += 1
            if misses == BLOB_TRIES:
                blob_margin, misses = 1.5 * blob_margin, 0
            continue
        misses = 0
        size = min(int(rng.integers(5, 31)), n_cluster - sum(len(b) for b in blobs))
        blobs.append(centre + rng.normal(0.0, 0.5 * spacing, size=(size, 3)))
    clusters = np.concatenate(blobs) if blobs else np.empty((0, 3))

    all_points = np.concatenate([points, sparse, clusters])
    all_labels = np.concatenate([labels, np.full(len(sparse), SPARSE, np.int8), np.full(len(clusters), CLUSTER, np.int8)])
    true_points = np.concatenate([surface, np.full((len(sparse) + len(clusters), 3), np.nan)])
    order = rng.permutation(len(all_points))
    return all_points[order], all_labels[order], true_points[order]

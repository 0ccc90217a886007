# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
from __future__ import annotations

from pathlib import Path

import numpy as np
import pymeshlab
import pytest

REPO = Path(__file__).resolve().parents[2]
SAMPLES = REPO / "sample_meshes"
SAMPLE_NAMES = ("bunny_noisy", "bunny_uneven10", "box_noisy")


@pytest.fixture(scope="session")
def plugin():
    """The package with its plugin loaded. A missing plugin is a failure, not a skip: build first."""
    import pymeshlab_ext

    pymeshlab_ext.load()
    return pymeshlab_ext


def mesh_set(points) -> pymeshlab.MeshSet:
    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(vertex_matrix=np.asarray(points, dtype=np.float64)))
    return ms


def load_sample(name: str) -> tuple[pymeshlab.MeshSet, np.ndarray, np.ndarray]:
    """A sample cloud as (MeshSet, points as loaded, labels)."""
    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(str(SAMPLES / f"{name}.ply"))
    labels = np.load(SAMPLES / f"{name}.labels.npy")
    points = ms.current_mesh().vertex_matrix()
    assert len(points) == len(labels)
    return ms, points, labels


def ground_with_crowns() -> np.ndarray:
    """A jittered ground grid (1600 points 0.1 apart) under a crown of 25 points 0.2 above it, a second
    crown by the first but too high over the ground on its own, and a like blob 2.0 up in the air with
    four strays of its own: small groups that stand apart and fill a volume, two of them attached."""
    rng = np.random.default_rng(21)
    g = np.arange(40) * 0.1
    ground = np.array(np.meshgrid(g, g, [0.0])).reshape(3, -1).T + rng.normal(0, 0.01, (1600, 3))

    def ball(centre):
        d = rng.normal(size=(25, 3))
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        return centre + d * 0.2 * rng.random((25, 1)) ** (1 / 3)

    high = ball([3.0, 3.0, 2.0])
    return np.vstack([ground, ball([1.0, 1.0, 0.45]), ball([1.0, 1.6, 0.85]), high, high[:4] + [0.0, 0.0, 0.35]])


def strays_over_plane() -> np.ndarray:
    """A jittered plane grid (6400 points 0.01 apart) under 300 strays spread evenly over a column 1 high above it
    (indices 6400–6699): near the plane their density removes them, far above only their company does."""
    rng = np.random.default_rng(5)
    g = np.arange(80) * 0.01
    plane = np.array(np.meshgrid(g, g, [0.0])).reshape(3, -1).T + rng.normal(0, 0.0005, (6400, 3))
    strays = rng.random((300, 3)) * [0.8, 0.8, 1.0] + [0.0, 0.0, 0.1]
    return np.vstack([plane, strays])


def dashed_wire_over_a_plane(pole: bool = False) -> np.ndarray:
    """A plane sampled 0.01 apart, a wire 0.3 above it hit every 0.06 (indices 6400–6411) and a stray at the
    wire's height off its line (6412); with ``pole``, then a short post of 10 points just past the wire's last point
    and beside it (the last indices), nearer to that point than the wire's third from last."""
    rng = np.random.default_rng(5)
    grid = np.stack(np.meshgrid(np.arange(80), np.arange(80), indexing="ij"), axis=-1).reshape(-1, 2) * 0.01
    plane = np.column_stack([grid, rng.normal(scale=0.0005, size=len(grid))])
    wire = np.column_stack([0.07 + 0.06 * np.arange(12), 0.4 + rng.normal(scale=0.001, size=12),
                            0.3 + rng.normal(scale=0.001, size=12)])
    points = [plane, wire, [[0.4, 0.1, 0.3]]]
    if pole:
        end = wire[-1]
        points.append(np.column_stack([np.full(10, end[0] + 0.09), np.full(10, end[1] + 0.05),
                                       end[2] + 0.01 * (np.arange(10) - 4.5)]))
    return np.vstack(points)


def sphere_with_dense_cap() -> np.ndarray:
    """A unit sphere, noise-free (a Fibonacci lattice of 40 000), sampled fully above z = 0.5 and at a sixteenth
    elsewhere, then 20 strays 0.15 outside its sparse part (the last 20 points): a density gradient on a curved
    surface, as on CGAL's radar scan."""
    rng = np.random.default_rng(3)
    i = np.arange(40000) + 0.5
    z = 1 - 2 * i / 40000
    r, phi = np.sqrt(1 - z * z), np.pi * (1 + np.sqrt(5.0)) * i
    sphere = np.c_[r * np.cos(phi), r * np.sin(phi), z][(z > 0.5) | (rng.random(40000) < 1 / 16)]
    z = 0.1 + 0.02 * np.arange(20)
    r, phi = np.sqrt(1 - z * z), 0.7 * np.arange(20)
    return np.vstack([sphere, 1.15 * np.c_[r * np.cos(phi), r * np.sin(phi), z]])


def random_plane_with_strays() -> np.ndarray:
    """20 000 points drawn at random on a unit square (noise 0.001 across it), then 20 strays 1.5–2.5 spacings above
    it (the last 20): a few surface points are none of their neighbours' nearest, and the graph links them to
    nothing."""
    rng = np.random.default_rng(0)
    plane = np.c_[rng.random((20000, 2)), 0.001 * rng.normal(size=20000)]
    return np.vstack([plane, np.c_[rng.random((20, 2)) * 0.8 + 0.1, 0.012 + 0.006 * rng.random(20)]])


def station_scan(station=(3.0, -2.0, 1.0)) -> tuple[np.ndarray, np.ndarray]:
    """``(points, mixed)``: one station 0.2° steps apart in azimuth and elevation (±12°, −30° to +5°): a wall 10
    ahead (+x), a panel 5 ahead before part of it, the ground 1.5 down from 2.6 out to 10, and mixed pixels on
    the panel's edge rays, at random ranges between panel and wall (the core tests' stationScan)."""
    rng = np.random.default_rng(7)
    step = np.deg2rad(0.2)
    i, j = np.meshgrid(np.arange(-60, 61), np.arange(-150, 26), indexing="ij")
    azimuth, elevation = i * step, j * step
    rays = np.stack([np.cos(elevation) * np.cos(azimuth), np.cos(elevation) * np.sin(azimuth), np.sin(elevation)],
                    axis=-1)
    on_panel = (i >= 0) & (i < 20) & (j >= -5) & (j < 15)
    mixed = (i == 20) & (j >= -5) & (j < 15)
    t = np.where(on_panel, 5.0, 10.0) / rays[..., 0]
    with np.errstate(divide="ignore"):
        ground = np.where(rays[..., 2] < 0, -1.5 / rays[..., 2], np.inf)
    t = np.minimum(t, ground)
    t = np.where(mixed, (5.0 + 5.0 * rng.uniform(0.2, 0.8, t.shape)) / rays[..., 0], t)
    return (np.asarray(station) + rays * t[..., None]).reshape(-1, 3), mixed.ravel()


def ray_grid(elevation: float) -> tuple[np.ndarray, np.ndarray]:
    """``(azimuth, rays)`` of a scanner at the origin: rows of unit rays 0.004 rad apart, azimuths from −0.2 and
    elevations from −``elevation``, up to (not including) 0.2 and ``elevation``."""
    azimuth, elevations = np.meshgrid(np.arange(-0.2, 0.2, 0.004), np.arange(-elevation, elevation, 0.004))
    rays = np.stack([np.cos(elevations) * np.cos(azimuth), np.cos(elevations) * np.sin(azimuth), np.sin(elevations)],
                    axis=-1)
    return azimuth, rays


def scan_with_veil() -> tuple[np.ndarray, np.ndarray]:
    """``(points, mixed)``: rays from the origin 0.004 rad apart onto a wall 10 away, the half of the view
    with azimuth ≥ 0 blocked by a plate 6 away, 2 mm of range noise; along the depth edge 80 % of the pixels
    are mixed, at a random range between the plate and the wall: a veil along the line of sight."""
    rng = np.random.default_rng(23)
    azimuth, rays = ray_grid(0.15)
    near, far = 6.0 / rays[..., 0], 10.0 / rays[..., 0]
    mixed = (np.abs(azimuth) < 0.004) & (rng.random(azimuth.shape) < 0.8)
    t = np.where(mixed, near + rng.uniform(0.15, 0.85, azimuth.shape) * (far - near), np.where(azimuth >= 0, near, far))
    t = t + rng.normal(0.0, 0.002, azimuth.shape)
    return (rays * t[..., None]).reshape(-1, 3), mixed.ravel()


def scan_with_lone_pairs() -> tuple[np.ndarray, np.ndarray]:
    """``(points, labels)``: :func:`scan_with_veil`'s plate and wall without its mixed pixels, and on the wall's last
    column before the plate lone pairs of mixed pixels (two adjacent rows at one range, every third row, each pair
    8 cm farther than the one below), and a bar 4 away hit on two rows of every four. Labels: 0 surface, 1 mixed
    pixel, 2 bar."""
    rng = np.random.default_rng(29)
    azimuth, rays = ray_grid(0.15)
    t = np.where(azimuth >= -0.002, 6.0, 10.0) / rays[..., 0]
    label = np.zeros(azimuth.shape, np.int64)
    column = np.argmin(np.abs(azimuth[0] + 0.004))  # the wall's last column
    for row in range(0, azimuth.shape[0] - 1, 3):
        t[row:row + 2, column] = (6.6 + 0.08 * (row // 3)) / rays[row:row + 2, column, 0]
        label[row:row + 2, column] = 1
    t = t + rng.normal(0.0, 0.002, t.shape)
    rows = np.arange(-0.048, 0.048, 0.004)[np.arange(24) % 4 < 2]
    bar = np.stack([np.full_like(rows, 4.0), np.full_like(rows, 0.4), 4.0 * np.tan(rows)], axis=1)
    return np.vstack([(rays * t[..., None]).reshape(-1, 3), bar]), np.concatenate([label.ravel(), np.full(len(bar), 2)])


def wall_through_a_slot() -> np.ndarray:
    """Rays from the origin 0.004 rad apart onto a wall 10 away, turned so that its range grows half a step a column,
    and a panel 4 away before part of it (7 columns, 40 rows) with a slot of two rows in its middle column: the two
    returns through the slot continue only each other, their nearest wall points lie 4 columns away, 2 steps
    farther, and every other ray beside them is nearer."""
    rng = np.random.default_rng(3)
    azimuth, rays = ray_grid(0.15)
    panel = np.zeros(azimuth.shape, bool)
    panel[15:55, 47:54] = True
    panel[35:37, 50] = False  # the slot
    t = np.where(panel, 4.0, 10.0 + 5.0 * azimuth) + rng.normal(0.0, 0.002, azimuth.shape)
    return (rays * t[..., None]).reshape(-1, 3)


def canopy_before_wall() -> tuple[np.ndarray, np.ndarray]:
    """``(points, labels)``: rays from the origin 0.004 rad apart onto a crown of 250 leaves (discs 10 cm across,
    randomly turned) filling a ball of 1 m radius 8 away, and a wall 12 away behind it; 2 mm of range noise; at
    depth edges (a range jump over 0.5) half the pixels are mixed, at a random range between the two surfaces.
    Labels: 0 leaf, 1 wall, 2 mixed pixel."""
    rng = np.random.default_rng(31)
    azimuth, rays = ray_grid(0.2)
    rays = rays.reshape(-1, 3)
    centre = np.array([8.0, 0.0, 0.0])
    direction = rng.normal(size=(250, 3))
    leaves = centre + direction / np.linalg.norm(direction, axis=1, keepdims=True) * rng.random((250, 1)) ** (1 / 3)
    normals = rng.normal(size=(250, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    t = 12.0 / rays[:, 0]  # the wall
    label = np.ones(len(rays), np.int64)
    for begin in range(0, len(rays), 2000):
        chunk = rays[begin:begin + 2000]
        with np.errstate(divide="ignore", invalid="ignore"):
            hit = (leaves * normals).sum(axis=1) / (chunk @ normals.T)
        on = (hit > 0) & (np.linalg.norm(chunk[:, None, :] * hit[..., None] - leaves, axis=2) <= 0.05)
        nearest = np.where(on, hit, np.inf).min(axis=1)
        leaf = nearest < t[begin:begin + 2000]
        t[begin:begin + 2000] = np.where(leaf, nearest, t[begin:begin + 2000])
        label[begin:begin + 2000][leaf] = 0
    grid = t.reshape(azimuth.shape)
    edge = np.zeros(azimuth.shape, bool)
    other = np.zeros(azimuth.shape)
    for axis in (0, 1):
        for shift in (1, -1):
            beside = np.roll(grid, shift, axis=axis)
            jump = np.abs(beside - grid) > 0.5
            other = np.where(jump & ~edge, beside, other)
            edge |= jump
    mixed = (edge & (rng.random(azimuth.shape) < 0.5)).ravel()
    near, far = np.minimum(t, other.ravel()), np.maximum(t, other.ravel())
    t = np.where(mixed, near + rng.uniform(0.15, 0.85, len(t)) * (far - near), t)
    label[mixed] = 2
    t = t + rng.normal(0.0, 0.002, len(t))
    return rays * t[:, None], label

# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
"""Simulated terrestrial and airborne laser scans with every point labelled by class and object.

Rays are cast with Open3D's RaycastingScene at fixed angular steps from a scanner position (or, for
the airborne scene, along a flight line), so density falls with range squared and rows stretch at
grazing angles, as on real scans. Range noise grows with range. The outliers are those scanners
make: mixed pixels (the footprint straddles a depth edge: a range between the two surfaces, off both), dust
and rain returns in front of surfaces, returns from the empty sky, small blobs in the air (birds,
insects).

    scan(scene_name, setting, seed) -> Scan
    truth_mesh(scene_name, seed) -> (vertices, faces)
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

SURFACE, MIXED, DUST, SKY, BLOB = 0, 1, 2, 3, 4
CLASS_NAMES = {SURFACE: "surface", MIXED: "mixed pixel", DUST: "dust/rain", SKY: "sky", BLOB: "blob"}


@dataclass(frozen=True)
class Setting:
    """How the scanner samples: angular step, range noise σ = noise_m + noise_per_m · range."""
    name: str
    step_deg: float
    noise_m: float
    noise_per_m: float


SETTINGS = {
    "fine": Setting("fine", 0.12, 0.002, 0.0001),
    "medium": Setting("medium", 0.2, 0.004, 0.0002),
    "coarse": Setting("coarse", 0.3, 0.006, 0.0004),
}

# Outlier rates, per ray.
MIXED_PROBABILITY = 0.5      # of the pixels at a depth edge
DEPTH_EDGE_M = 0.5           # range jump (and 5 % of the range) that makes a depth edge
DUST_RATE = 0.002            # of the rays that hit
SKY_RATE = 0.002             # of the rays that miss
BLOBS = 6


@dataclass
class Scan:
    points: np.ndarray      # n × 3
    labels: np.ndarray      # class per point (SURFACE, MIXED, …)
    objects: np.ndarray     # object id per point (-1 for outliers)
    object_names: dict      # id -> name
    viewpoint: np.ndarray   # scanner position (the first one for the airborne scene)
    thin: set               # ids of thin structures (poles, wires, railings, frames, canopy)
    airborne: bool          # cast along a flight line: no single scanner position


def _o3d():
    import open3d as o3d

    return o3d


def _box(size, at):
    mesh = _o3d().geometry.TriangleMesh.create_box(*size)
    mesh.translate(np.asarray(at, dtype=float))
    return mesh


def _cylinder(radius, height, at, axis="z"):
    o3d = _o3d()
    mesh = o3d.geometry.TriangleMesh.create_cylinder(radius=radius, height=height, resolution=24)
    if axis == "x":
        mesh.rotate(mesh.get_rotation_matrix_from_xyz((0, np.pi / 2, 0)), center=(0, 0, 0))
    elif axis == "y":
        mesh.rotate(mesh.get_rotation_matrix_from_xyz((np.pi / 2, 0, 0)), center=(0, 0, 0))
    mesh.translate(np.asarray(at, dtype=float))
    return mesh


def _sphere(radius, at):
    mesh = _o3d().geometry.TriangleMesh.create_sphere(radius=radius, resolution=30)
    mesh.translate(np.asarray(at, dtype=float))
    return mesh


def _bunny(height, at):
    import pymeshlab

    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(str(Path(pymeshlab.__file__).parent / "tests" / "sample_meshes" / "bunny.obj"))
    v, f = ms.current_mesh().vertex_matrix(), ms.current_mesh().face_matrix()
    v = v[:, [0, 2, 1]]  # y up -> z up
    f = f[:, [0, 2, 1]]
    v = (v - v.min(axis=0)) * (height / np.ptp(v[:, 2]))
    o3d = _o3d()
    return o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector(v + np.asarray(at) - [np.ptp(v[:, 0]) / 2, np.ptp(v[:, 1]) / 2, 0]),
                                     o3d.utility.Vector3iVector(f.astype(np.int32)))


def _polar(r, azimuth_deg, dx=0.0, dy=0.0, z=0.0):
    """The point r metres from the scanner's foot at azimuth_deg, shifted by (dx, dy), at height z."""
    a = np.deg2rad(azimuth_deg)
    return (r * np.cos(a) + dx, r * np.sin(a) + dy, z)


def _union(meshes):
    out = meshes[0]
    for m in meshes[1:]:
        out = out + m
    return out


def _window_wall(width, height, at, windows=(4, 2), thickness=0.3, frame=0.08):
    """A facade panel with a grid of window holes, each framed by thin bars set into the hole."""
    x0, y0, z0 = at
    cols, rows = windows
    parts = []
    cw, rh = width / cols, height / rows
    hole_w, hole_h = 0.5 * cw, 0.5 * rh
    for c in range(cols):
        for r in range(rows):
            hx, hz = x0 + c * cw + 0.25 * cw, z0 + r * rh + 0.3 * rh
            # wall pieces around the hole: below, above, left, right strips of this cell
            parts.append(_box((cw, thickness, hz - (z0 + r * rh)), (x0 + c * cw, y0, z0 + r * rh)))
            parts.append(_box((cw, thickness, z0 + (r + 1) * rh - hz - hole_h), (x0 + c * cw, y0, hz + hole_h)))
            parts.append(_box((hx - (x0 + c * cw), thickness, hole_h), (x0 + c * cw, y0, hz)))
            parts.append(_box((x0 + (c + 1) * cw - hx - hole_w, thickness, hole_h), (hx + hole_w, y0, hz)))
            # the frame: a cross of thin bars in the hole
            parts.append(_box((frame, frame, hole_h), (hx + hole_w / 2 - frame / 2, y0, hz)))
            parts.append(_box((hole_w, frame, frame), (hx, y0, hz + hole_h / 2 - frame / 2)))
    return _union(parts)


def _tree(at, rng, canopy_radius=2.0, leaves=2500, trunk_height=3.0):
    """A trunk and a canopy of small randomly oriented leaves filling a sphere: a volume, not a surface."""
    o3d = _o3d()
    trunk = _cylinder(0.15, trunk_height, (at[0], at[1], trunk_height / 2))
    centre = np.array([at[0], at[1], trunk_height + canopy_radius * 0.8])
    dirs = rng.normal(size=(leaves, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    centres = centre + dirs * canopy_radius * rng.uniform(0, 1, leaves)[:, None] ** (1 / 3)
    corners = centres[:, None, :] + rng.normal(scale=0.06, size=(leaves, 3, 3))
    v = corners.reshape(-1, 3)
    f = np.arange(len(v), dtype=np.int32).reshape(-1, 3)
    canopy = o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector(v), o3d.utility.Vector3iVector(f))
    return trunk, canopy


def _scene_objects(name: str, rng):
    """[(name, mesh, thin)] of a scene, in metres; the scanner stands at the origin, 1.5 m up."""
    objects = []
    if name in ("street", "facade"):
        objects.append(("ground", _box((240, 240, 0.1), (-120, -120, -0.1)), False))
    if name == "street":
        objects += [
            ("box at 6 m", _box((1.8, 4.2, 1.5), _polar(6, -40, -0.9, -2.1)), False),
            ("bunny at 12 m", _bunny(1.2, _polar(12, 25)), False),
            ("box at 19 m", _box((2.0, 4.5, 1.6), _polar(19, -12, -1.0, -2.2)), False),
            ("sphere at 28 m", _sphere(1.0, _polar(28, 8, z=1.0)), False),
            ("box at 40 m", _box((2.0, 2.0, 2.5), _polar(40, -27, -1.0, -1.0)), False),
            ("bunny at 55 m", _bunny(2.0, _polar(55, 38)), False),
            ("pole at 15 m", _cylinder(0.06, 6.0, _polar(15, -55, z=3.0)), True),
            ("pole at 25 m", _cylinder(0.06, 6.0, _polar(25, 52, z=3.0)), True),
            ("wire", _cylinder(0.012, 12.0, (17.0, 14.0, 5.8), axis="y"), True),
            ("wall at 70 m", _box((0.5, 60.0, 8.0), (70.0, -30.0, 0.0)), False),
        ]
        trunk, canopy = _tree(_polar(32, -42), rng)
        objects += [("tree trunk", trunk, True), ("tree canopy", canopy, True)]
    elif name == "objects":  # no ground: every object is its own component
        objects += [
            ("box at 4 m", _box((1.0, 1.0, 1.0), (4.0, -0.5, 0.5)), False),
            ("bunny at 9 m", _bunny(1.0, (9.0, 2.0, 0.8)), False),
            ("sphere at 16 m", _sphere(0.8, (16.0, -3.0, 1.5)), False),
            ("box at 24 m", _box((1.5, 1.5, 1.5), (24.0, 4.0, 0.5)), False),
            ("bunny at 35 m", _bunny(2.0, (35.0, -5.0, 0.5)), False),
            ("sphere at 50 m", _sphere(1.5, (50.0, 6.0, 2.0)), False),
            ("panel at 78 m", _box((0.3, 12.0, 5.0), (78.0, -6.0, -1.0)), False),
            ("rail at 12 m", _union([_cylinder(0.025, 6.0, (12.0, -8.0 + 3.0, 1.0), axis="y")]
                                     + [_cylinder(0.02, 1.0, (12.0, -8.0 + 0.5 + i, 0.5)) for i in range(6)]), True),
        ]
    elif name == "facade":
        objects += [
            ("facade at 18 m", _window_wall(24.0, 10.0, (-12.0, 18.0, 0.0)), False),
            ("railing", _union([_cylinder(0.025, 12.0, (0.0, 14.0, 1.0), axis="x")]
                               + [_cylinder(0.02, 1.0, (-6.0 + 0.6 * i, 14.0, 0.5)) for i in range(21)]), True),
            ("car at 8 m", _box((4.2, 1.8, 1.5), (-6.0, 7.0, 0.0)), False),
            ("bunny at 11 m", _bunny(0.8, (5.0, 10.0, 0.0)), False),
            ("pole at 10 m", _cylinder(0.05, 5.0, (2.0, 10.0, 2.5)), True),
            ("building at 60 m", _window_wall(40.0, 14.0, (-30.0, 60.0, 0.0), windows=(8, 3)), False),
        ]
        trunk, canopy = _tree((-9.0, 12.0), rng, canopy_radius=2.5, leaves=3500)
        objects += [("tree trunk", trunk, True), ("tree canopy", canopy, True)]
    else:
        raise ValueError(f"unknown scene {name!r}")
    return objects


SCENES = ("street", "objects", "facade", "airborne")


def _directions(setting: Setting, azimuth_deg, elevation_deg):
    az = np.deg2rad(np.arange(azimuth_deg[0], azimuth_deg[1], setting.step_deg))
    el = np.deg2rad(np.arange(elevation_deg[0], elevation_deg[1], setting.step_deg))
    A, E = np.meshgrid(az, el, indexing="xy")  # rows: elevation, columns: azimuth
    return np.stack([np.cos(E) * np.cos(A), np.cos(E) * np.sin(A), np.sin(E)], axis=-1)



def _objects_of(scene_name: str, rng):
    return _scene_objects("street" if scene_name == "airborne" else scene_name, rng)


def truth_mesh(scene_name: str, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """The scene scan(scene_name, ·, seed) casts its rays at, as one mesh (vertices, faces)."""
    vertices, faces, count = [], [], 0
    for _, mesh, _ in _objects_of(scene_name, np.random.default_rng(seed)):
        vertices.append(np.asarray(mesh.vertices))
        faces.append(np.asarray(mesh.triangles) + count)
        count += len(vertices[-1])
    return np.vstack(vertices), np.vstack(faces).astype(np.int32)


def distance_to_mesh(points, vertices, faces) -> np.ndarray:
    """Unsigned distance of each point to a triangle mesh (Open3D's BVH, in float32: exact to about
    1e-7 of the coordinates, micrometres here), fast however far the points lie from it."""
    o3d = _o3d()
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d.core.Tensor(np.asarray(vertices, np.float32)), o3d.core.Tensor(np.asarray(faces, np.uint32)))
    return scene.compute_distance(o3d.core.Tensor(np.asarray(points, np.float32))).numpy().astype(np.float64)


def _on_a_surface(scene, origins, directions, ranges, chosen, setting: Setting) -> np.ndarray:
    """Where \p chosen, whether the return at \p ranges lies within 3 σ of a surface: a footprint that
    straddles two rows of one surface seen at grazing incidence (the far ground) returns a range on that
    surface between them, a return from the surface, not a mixed pixel."""
    o3d = _o3d()
    at = origins[chosen] + directions[chosen] * ranges[chosen][:, None]
    gap = scene.compute_distance(o3d.core.Tensor(at.astype(np.float32))).numpy()
    on = np.zeros(chosen.shape, dtype=bool)
    on[chosen] = gap <= 3 * (setting.noise_m + setting.noise_per_m * ranges[chosen])
    return on


def scan(scene_name: str, setting: Setting, seed: int) -> Scan:
    o3d = _o3d()
    rng = np.random.default_rng(seed)
    scene = o3d.t.geometry.RaycastingScene()
    names, thin, ids = {}, set(), {}
    for name, mesh, is_thin in _objects_of(scene_name, rng):
        gid = scene.add_triangles(o3d.t.geometry.TriangleMesh.from_legacy(mesh))
        ids[gid] = len(names)
        names[len(names)] = name
        if is_thin:
            thin.add(ids[gid])

    if scene_name == "airborne":
        # Flight line along y at 120 m above the street, nadir-looking scan lines across it.
        step = np.deg2rad(setting.step_deg * 2)
        across = np.arange(np.deg2rad(-25), np.deg2rad(25), step)
        along = np.arange(-40.0, 80.0, 120 * step)
        origins = np.stack([np.full_like(along, 30.0), along, np.full_like(along, 120.0)], axis=1)
        dirs = np.stack([np.sin(across), np.zeros_like(across), -np.cos(across)], axis=1)
        origin_grid = np.broadcast_to(origins[:, None, :], (len(along), len(across), 3))
        dir_grid = np.broadcast_to(dirs[None, :, :], (len(along), len(across), 3))
        viewpoint = origins[0]
    else:
        viewpoint = np.array([0.0, 0.0, 1.5])
        span = (-70, 70) if scene_name != "facade" else (20, 160)
        dir_grid = _directions(setting, span, (-30, 25))
        origin_grid = np.broadcast_to(viewpoint, dir_grid.shape)

    rays = np.concatenate([origin_grid, dir_grid], axis=-1).astype(np.float32)
    hit = scene.cast_rays(o3d.core.Tensor(rays))
    t = hit["t_hit"].numpy().astype(np.float64)
    gid = hit["geometry_ids"].numpy().astype(np.int64)
    hits = np.isfinite(t)
    obj = np.full(t.shape, -1, dtype=np.int64)
    obj[hits] = np.vectorize(ids.get)(gid[hits])
    label = np.full(t.shape, SURFACE)

    # Mixed pixels: at a range jump between neighbouring pixels, the farther or nearer return is
    # replaced by one between the two surfaces.
    rng_t = np.where(hits, t, np.inf)
    with np.errstate(invalid="ignore"):  # inf − inf where two neighbouring rays miss
        for axis in (0, 1):
            a = rng_t
            b = np.roll(rng_t, -1, axis=axis)
            jump = np.abs(a - b)
            near = np.minimum(a, b)
            edge = (jump > np.maximum(DEPTH_EDGE_M, 0.05 * near)) & np.isfinite(near)
            if axis == 0:
                edge[-1, :] = False
            else:
                edge[:, -1] = False
            chosen = edge & (rng.random(t.shape) < MIXED_PROBABILITY / 2) & (label == SURFACE)
            far = np.where(np.isfinite(np.maximum(a, b)), np.maximum(a, b), near + rng.uniform(2, 10, t.shape))
            between = near + rng.uniform(0.15, 0.85, t.shape) * (far - near)
            chosen &= ~_on_a_surface(scene, origin_grid, dir_grid, between, chosen, setting)
            t = np.where(chosen, between, t)
            label = np.where(chosen, MIXED, label)
            hits = hits | chosen

    surface_hits = hits & (label == SURFACE)
    dust = surface_hits & (rng.random(t.shape) < DUST_RATE)
    t = np.where(dust, t * rng.uniform(0.05, 0.9, t.shape), t)
    label = np.where(dust, DUST, label)
    sky = ~hits & (rng.random(t.shape) < SKY_RATE)
    t = np.where(sky, rng.uniform(3.0, 60.0, t.shape), t)
    label = np.where(sky, SKY, label)
    hits = hits | sky
    obj = np.where(label == SURFACE, obj, -1)

    sigma = setting.noise_m + setting.noise_per_m * np.where(hits, t, 0)
    t = t + rng.normal(size=t.shape) * sigma
    points = origin_grid[hits] + dir_grid[hits] * t[hits][:, None]
    labels, objects = label[hits], obj[hits]

    # Blobs: small dense clusters in free air, sampled like a surface at the scanner's spacing there.
    directions = dir_grid.reshape(-1, 3)
    blob_points = []
    for _ in range(BLOBS):
        for _attempt in range(50):  # in free air, at least 3 m from any return
            if scene_name == "airborne":
                centre = np.array([rng.uniform(0, 60), rng.uniform(-30, 70), rng.uniform(15, 60)])
            else:
                centre = viewpoint + directions[rng.integers(len(directions))] * rng.uniform(5, 40)
            if centre[2] > 1.0 and np.min(np.linalg.norm(points - centre, axis=1)) > 3.0:
                break
        count = int(rng.integers(5, 31))
        spacing = max(np.deg2rad(setting.step_deg) * np.linalg.norm(centre - viewpoint), 0.01)
        blob_points.append(centre + rng.normal(scale=spacing * 1.5, size=(count, 3)))
    blobs = np.concatenate(blob_points)
    points = np.concatenate([points, blobs])
    labels = np.concatenate([labels, np.full(len(blobs), BLOB)])
    objects = np.concatenate([objects, np.full(len(blobs), -1)])
    order = rng.permutation(len(points))
    return Scan(points[order], labels[order], objects[order], names, viewpoint, thin, scene_name == "airborne")

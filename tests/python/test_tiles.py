# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
"""Tiled cleaning (pymeshlab_ext.tiles): the same kept points and coordinates as one process, through
Dask's real scheduler and workers too, reruns that skip what is done, and what it refuses."""
from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pymeshlab
import pytest

from pymeshlab_ext import cli, pipelines, tiles


def terrain_scene(n: int = 30000, seed: int = 1) -> np.ndarray:
    """A wavy 60 × 60 ground, a wall across it, strays above, tight blobs and a few duplicates."""
    rng = np.random.default_rng(seed)
    xy = rng.uniform(0, 60, (n, 2))
    ground = np.column_stack([xy, 0.5 * np.sin(xy[:, 0] / 7) + 0.3 * np.cos(xy[:, 1] / 5) + rng.normal(0, 0.02, n)])
    wall = np.column_stack([rng.uniform(10, 50, 3000), 30 + rng.normal(0, 0.02, 3000), rng.uniform(0, 5, 3000)])
    strays = np.column_stack([rng.uniform(0, 60, (200, 2)), rng.uniform(1, 10, 200)])
    blobs = [np.column_stack([c + rng.normal(0, 0.05, (12, 2)), 6 + rng.normal(0, 0.05, 12)])
             for c in rng.uniform(5, 55, (5, 2))]
    return np.vstack([ground, wall, strays, *blobs, ground[:40]])


def slab_scene(n: int = 12000, seed: int = 2) -> np.ndarray:
    """A 40 × 40 ground and a slab 0.8 m (about 2.3 spacings) thick over it across the tiles' borders at
    x = 15 and 30, both faces sampled, one top sample in 40 pushed 0.3 m into it: outliers that only stage 2's
    second look at thin parts brings back."""
    rng = np.random.default_rng(seed)
    ground = np.column_stack([rng.uniform(0, 40, (n, 2)), rng.normal(0, 0.02, n)])
    slab_z = np.where(np.arange(3400) % 2, 4.8, 4.0) + rng.normal(0, 0.02, 3400)
    slab_z[np.arange(3400) % 80 == 1] -= 0.3
    slab = np.column_stack([rng.uniform(10, 34, 3400), rng.uniform(10, 24, 3400), slab_z])
    return np.vstack([ground, slab])


def block_scene(n: int = 12000, seed: int = 3, noise: float = 0.01) -> np.ndarray:
    """A 40 × 40 ground and a block 2 m high on it across the tiles' borders at x = 15 and 30 and y = 15, its top and
    sides sampled as densely as the ground, with noise of a thirtieth of the spacing: edges that only stage 2's plane
    guard keeps sharp."""
    rng = np.random.default_rng(seed)
    ground = np.column_stack([rng.uniform(0, 40, (n, 2)), rng.normal(0, noise, n)])
    ground = ground[~((ground[:, 0] > 10) & (ground[:, 0] < 34) & (ground[:, 1] > 10) & (ground[:, 1] < 24))]
    density = n / 1600
    m = int(24 * 14 * density)
    parts = [ground, np.column_stack([rng.uniform(10, 34, m), rng.uniform(10, 24, m), 2 + rng.normal(0, noise, m)])]
    for x0, y0, x1, y1 in ((10, 10, 34, 10), (10, 24, 34, 24), (10, 10, 10, 24), (34, 10, 34, 24)):
        m = int(np.hypot(x1 - x0, y1 - y0) * 2 * density)
        t = rng.uniform(0, 1, m)
        side = np.column_stack([x0 + t * (x1 - x0), y0 + t * (y1 - y0), rng.uniform(0, 2, m)])
        side[:, 0 if x0 == x1 else 1] += rng.normal(0, noise, m)
        parts.append(side)
    return np.vstack(parts)


def wires_by_posts_scene(seed: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """A plane 2.4 wide sampled 0.02 apart, and four wires 0.5 above it hit every 0.1, each ending by a short post of
    10 points just past its last point and beside it, across a border of 0.8-wide tiles: the wires' last points stay
    only on the kept line behind them (pco::kLineEndMembers), read across the border. Also the wires' indices."""
    rng = np.random.default_rng(seed)
    g = np.arange(120) * 0.02
    plane = np.array(np.meshgrid(g, g, [0.0])).reshape(3, -1).T
    plane[:, 2] += rng.normal(0, 0.001, len(plane))
    parts, wires = [plane], []
    for axis, sign, end, across in ((0, 1, 1.58, 0.4), (0, -1, 0.81, 2.0), (1, 1, 1.61, 1.2), (1, -1, 0.79, 1.9)):
        wire = np.zeros((12, 3))
        wire[:, axis] = end - sign * 0.1 * np.arange(11, -1, -1)
        wire[:, 1 - axis] = across + rng.normal(0, 0.001, 12)
        wire[:, 2] = 0.5 + rng.normal(0, 0.001, 12)
        post = np.repeat(wire[-1:], 10, axis=0)
        post[:, axis] += sign * 0.15
        post[:, 1 - axis] += 0.083
        post[:, 2] += 0.0167 * (np.arange(10) - 4.5)
        start = sum(len(p) for p in parts)
        wires.append(np.arange(start, start + 12))
        parts += [wire, post]
    return np.vstack(parts), np.concatenate(wires)


def saved(tmp_path_factory, name: str, xyz: np.ndarray) -> Path:
    path = tmp_path_factory.mktemp(name) / f"{name}.ply"
    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(vertex_matrix=xyz))
    ms.save_current_mesh(str(path), binary=True)
    return path


@pytest.fixture(scope="module")
def scene_file(tmp_path_factory) -> Path:
    return saved(tmp_path_factory, "scene", terrain_scene())


def cleaned_in_one_process(path: Path, **params) -> tuple[np.ndarray, np.ndarray, float]:
    """The kept input indices and coordinates of the one-process clean, and the cloud's size."""
    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(str(path))
    size = ms.current_mesh().bounding_box().diagonal()
    pipelines.tag_original_indices(ms)
    pipelines.clean_pipeline(estimate_viewpoint=False, **params).run(ms)
    ids = pipelines.original_indices(ms)
    order = np.argsort(ids)
    return ids[order], ms.current_mesh().vertex_matrix()[order], size


@pytest.fixture(scope="module")
def one_process(scene_file, plugin) -> tuple[np.ndarray, np.ndarray, float]:
    return cleaned_in_one_process(scene_file)


def tiled_result(run: tiles.TiledRun) -> tuple[np.ndarray, np.ndarray]:
    final = [np.load(p) for p in sorted((Path(run.work) / "final").glob("*.npz"))]
    ids = np.concatenate([f["ids"] for f in final])
    xyz = np.concatenate([f["xyz"] for f in final])
    order = np.argsort(ids)
    return ids[order], xyz[order]


def assert_same(run: tiles.TiledRun, one_process) -> None:
    ids, xyz, size = one_process
    tiled_ids, tiled_xyz = tiled_result(run)
    np.testing.assert_array_equal(tiled_ids, ids)
    assert np.abs(tiled_xyz - xyz).max() <= 1e-9 * size


def test_the_second_look_at_thin_parts_is_combined_across_tiles(tmp_path_factory, tmp_path, plugin):
    """The slab's pushed samples move only with the second look (which reads the whole cloud's guard and the
    nearest neighbour's plane, perhaps in another tile); tiled, they move as in one process."""
    slab_file = saved(tmp_path_factory, "slab", slab_scene())
    one = cleaned_in_one_process(slab_file)
    without = cleaned_in_one_process(slab_file, thin_parts=False)
    np.testing.assert_array_equal(without[0], one[0])
    assert (np.abs(without[1] - one[1]).max(axis=1) > 0.2).sum() >= 20
    run = tiles.clean_tiled([slab_file], tmp_path / "out", 15.0, keep_work=True)
    assert run.late_sheets > 0, "second looks that read a plane beyond the band are taken once the guard is known"
    assert_same(run, one)


def test_the_plane_guard_is_combined_across_tiles(tmp_path_factory, tmp_path, plugin):
    """The block's edge samples stay only with the plane guard (which reads the whole cloud's median plane); tiled,
    they stay as in one process."""
    block_file = saved(tmp_path_factory, "block", block_scene())
    one = cleaned_in_one_process(block_file)
    without = cleaned_in_one_process(block_file, plane_guard_factor=0.0)
    np.testing.assert_array_equal(without[0], one[0])
    assert (np.abs(without[1] - one[1]).max(axis=1) > 0.03).sum() >= 5
    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(str(block_file))
    whole = ms.meshing_remove_point_cloud_outliers_two_stage(estimate_viewpoint=False)
    run = tiles.clean_tiled([block_file], tmp_path / "out", 15.0, keep_work=True)
    assert (run.guard, run.plane_guard) == (whole["surface_variation_guard"], whole["plane_variation_guard"])
    assert_same(run, one)


def test_a_wires_last_point_is_kept_across_a_tile_border(tmp_path_factory, tmp_path, plugin):
    xyz, wires = wires_by_posts_scene()
    wires_file = saved(tmp_path_factory, "wires", xyz)
    one = cleaned_in_one_process(wires_file)
    assert np.isin(wires, one[0]).all(), "every wire point stays, the last ones on the kept line behind them"
    run = tiles.clean_tiled([wires_file], tmp_path / "out", 0.8, keep_work=True)
    assert run.tiles == 9
    assert_same(run, one)


@pytest.mark.parametrize("tile_size", [15.0, 7.0])
def test_tiled_equals_one_process(scene_file, one_process, tmp_path, tile_size):
    run = tiles.clean_tiled([scene_file], tmp_path / "out", tile_size, keep_work=True)
    assert run.tiles == (4 if tile_size == 15 else 9) ** 2
    assert run.kept == len(one_process[0]) and run.reasons["sparse"] > 150 and run.reasons["small group"] >= 40
    assert run.projected > 1000 and run.duplicates == 40
    assert run.late_points > 0, "strays beyond the halo are judged in windows of their own"
    assert_same(run, one_process)
    # The outputs hold the same points, and the report says what was done.
    written = np.vstack([pymeshlab_vertices(p) for p in run.outputs])
    assert len(written) == run.kept
    np.testing.assert_allclose(np.sort(written[:, 0]), np.sort(one_process[1][:, 0]), rtol=0, atol=1e-6)
    report = (tmp_path / "out" / "tiles.report.md").read_text()
    assert f"{run.tiles} tiles" in report and f"reruns with a wider halo or more of it scored: {run.reruns}" in report


def pymeshlab_vertices(path: str) -> np.ndarray:
    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(path)
    return ms.current_mesh().vertex_matrix()


def test_halos_too_narrow_are_widened_until_exact(scene_file, one_process, tmp_path, monkeypatch):
    """A first halo of a tenth of what is needed: every tile reruns, and the result is still exact."""
    monkeypatch.setattr(tiles, "HALO_NEIGHBOR_DISTANCES", 0.1)
    run = tiles.clean_tiled([scene_file], tmp_path / "out", 15.0, keep_work=True)
    assert run.reruns >= run.tiles
    assert_same(run, one_process)


def test_planes_beyond_the_band_are_fitted_after_the_tiles(scene_file, one_process, tmp_path, monkeypatch):
    """Bands a twentieth of the estimate: many planes reach beyond them, and are fitted afterwards."""
    estimate = tiles._first_halos
    monkeypatch.setattr(tiles, "_first_halos", lambda *a: (estimate(*a)[0], estimate(*a)[1] / 20))
    run = tiles.clean_tiled([scene_file], tmp_path / "out", 15.0, keep_work=True)
    assert run.late_planes > 50 and run.late_sheets > 0
    assert_same(run, one_process)


def test_late_planes_of_a_block_in_wide_windows_are_fitted_a_tile_at_a_time(scene_file, one_process, tmp_path,
                                                                           monkeypatch):
    """Late planes whose block's window would hold more than REFIT_WINDOW_POINTS are fitted in a window for each
    tile, and the result is still exact."""
    estimate, boxed, counts = tiles._first_halos, tiles._boxed_count, []
    monkeypatch.setattr(tiles, "_first_halos", lambda *a: (estimate(*a)[0], estimate(*a)[1] / 20))
    monkeypatch.setattr(tiles, "REFIT_WINDOW_POINTS", 2000)
    monkeypatch.setattr(tiles, "_boxed_count", lambda *a: counts.append(boxed(*a)) or counts[-1])
    run = tiles.clean_tiled([scene_file], tmp_path / "out", 15.0, keep_work=True)
    assert run.late_planes > 50 and max(counts) > 2000, "some block's window was cut into tiles"
    assert_same(run, one_process)


def test_late_points_judged_with_too_short_a_reach_widen_until_exact(scene_file, one_process, tmp_path, monkeypatch):
    """Late windows a twentieth as wide as the tile measured: they widen round after round, each round
    for the points left inexact only, and the result is still exact."""
    late, near = tiles._late_stage1, tiles._near_points
    rounds, judging = [], []  # per late call, how many late points each of its windows judged

    def short(*arguments):
        judging.append([])
        try:
            return late(*arguments[:5], arguments[5] / 20, arguments[6])
        finally:
            rounds.append(judging.pop())

    def counted(*arguments):
        if judging:
            judging[-1].append(len(arguments[5]))
        return near(*arguments)
    monkeypatch.setattr(tiles, "_late_stage1", short)
    monkeypatch.setattr(tiles, "_near_points", counted)
    run = tiles.clean_tiled([scene_file], tmp_path / "out", 15.0, keep_work=True)
    assert rounds and any(r[-1] < r[0] for r in rounds), "a later round judges the points left inexact only"
    assert_same(run, one_process)


@pytest.mark.parametrize("offset", [0.0, 1e6])
def test_windows_around_points_hold_all_within_their_margins(offset):
    """_near_points loads every point within the radius of a centre, and all that lies within a loaded point's
    margin (georeferenced coordinates too)."""
    from scipy.spatial import cKDTree

    rng = np.random.default_rng(3)
    cloud = rng.uniform(0, 30, (20000, 3)) * [1, 1, 0.3] + offset
    grid = tiles.Grid((offset, offset), (offset + 30, offset + 30), 10.0)
    of_tile = grid.tile_of(cloud[:, :2])
    ids = np.arange(len(cloud))
    load = {t: {"xyz": cloud[of_tile == t], "ids": ids[of_tile == t]} for t in range(9)}.__getitem__
    own_ids = np.sort(rng.choice(ids[of_tile == 4], 40, replace=False))
    window = tiles._near_points(grid, [4], cloud[own_ids], 2.5, load, own_ids)
    loaded = np.zeros(len(cloud), bool)
    loaded[window["ids"]] = True
    tree = cKDTree(cloud)
    assert np.array_equal(window["ids"][window["own"]], own_ids)
    assert all(loaded[near].all() for near in tree.query_ball_point(cloud[own_ids], 2.5))
    assert (window["margin"][window["own"]] > 0.9 * 2.5).all()
    within = tree.query_ball_point(window["xyz"], np.maximum(window["margin"], 0.0))
    assert all(loaded[near].all() for near in within)
    assert not loaded.all()


def test_neighbourhood_balls_hold_all_within_their_margins():
    """A late run loads the balls around its scored points that hold their k + 1 nearest (_Neighbourhoods): every
    point of the cloud within a loaded point's margin is loaded, each scored point's k nearest are, and a ball
    that would reach past the window's own margins is cut there."""
    from scipy.spatial import cKDTree

    rng = np.random.default_rng(6)
    ground = np.column_stack([rng.uniform(0, 40, (30000, 2)), rng.normal(0, 0.01, 30000)])
    strays = rng.uniform(0, 40, (300, 3)) * [1, 1, 0.5]
    cloud = np.vstack([ground, strays])
    inside = (cloud[:, :2] > 5).all(axis=1) & (cloud[:, :2] < 35).all(axis=1)  # the window: a box of the cloud
    xyz = cloud[inside]
    margin = np.min(np.abs(np.column_stack([xyz[:, :2] - 5, 35 - xyz[:, :2]])), axis=1)
    k = 20
    near = tiles._Neighbourhoods(cKDTree(xyz), margin, k)
    seeds = np.flatnonzero((xyz[:, 2] > 1) & (np.abs(xyz[:, :2] - 20) < 5).all(axis=1))
    scored = near.layers(seeds, 2)
    assert np.array_equal(np.flatnonzero(near.layers(seeds, 0)), np.sort(seeds))
    part, part_margin = near.balls(np.flatnonzero(scored))
    assert len(part) < 0.2 * len(xyz)
    loaded = np.zeros(len(xyz), bool)
    loaded[part] = True
    window_tree = cKDTree(xyz)
    assert loaded[window_tree.query(xyz[scored], k + 1)[1]].all()
    assert scored[window_tree.query(xyz[seeds], k + 1)[1]].all()
    whole = cKDTree(cloud)
    in_window = np.flatnonzero(inside)
    for point, reach in zip(xyz[part], part_margin):
        within = whole.query_ball_point(point, reach * (1 - 1e-12))
        assert inside[within].all() and loaded[np.searchsorted(in_window, within)].all()
    edge = np.argmin(margin)  # a point on the window's edge: its ball is cut at its margin
    _, cut = near.balls(np.array([edge]))
    assert cut.max() <= margin[edge]


def test_a_window_as_wide_as_the_cloud_is_whole_only_when_it_holds_every_point():
    """A ball as wide as the cloud's side around a corner point misses the far corner: its window is not the
    whole cloud, and its margins stay finite."""
    from scipy.spatial import cKDTree

    rng = np.random.default_rng(4)
    cloud = rng.uniform(0, 30, (5000, 3)) * [1, 1, 0.3]
    grid = tiles.Grid((0.0, 0.0), (30.0, 30.0), 10.0)
    of_tile = grid.tile_of(cloud[:, :2])
    ids = np.arange(len(cloud))
    load = {t: {"xyz": cloud[of_tile == t], "ids": ids[of_tile == t]} for t in range(9)}.__getitem__
    corner = np.array([int(np.argmin(cloud[:, :2].sum(axis=1)))])
    window = tiles._near_points(grid, [int(of_tile[corner[0]])], cloud[corner], 30.0, load, corner)
    loaded = np.zeros(len(cloud), bool)
    loaded[window["ids"]] = True
    assert not loaded.all() and not window["whole"]
    assert np.isfinite(window["margin"]).all()
    within = cKDTree(cloud).query_ball_point(window["xyz"], np.maximum(window["margin"], 0.0))
    assert all(loaded[near].all() for near in within)
    everything = tiles._near_points(grid, [int(of_tile[corner[0]])], cloud[corner], 50.0, load, corner)
    assert everything["whole"] and len(everything["ids"]) == len(cloud) and np.isinf(everything["margin"]).all()


def test_rerun_skips_done_tiles_and_redoes_lost_ones(scene_file, one_process, tmp_path, monkeypatch):
    out = tmp_path / "out"
    first = tiles.clean_tiled([scene_file], out, 15.0, keep_work=True)
    cleaned = sorted((Path(first.work) / "tiles").glob("*.npz"))
    lost = cleaned[5]
    lost.unlink()  # as if its worker had died before writing it
    before = {p: p.stat().st_mtime_ns for p in cleaned if p != lost}
    time.sleep(0.01)
    second = tiles.clean_tiled([scene_file], out, 15.0, keep_work=True)
    assert lost.exists()
    assert {p: p.stat().st_mtime_ns for p in before} == before
    assert_same(second, one_process)
    # A work folder of another layout (an earlier version's) starts over.
    monkeypatch.setattr(tiles, "WORK_LAYOUT", tiles.WORK_LAYOUT + 1)
    tiles.clean_tiled([scene_file], out, 15.0, keep_work=True)
    assert all(p.stat().st_mtime_ns != before[p] for p in before)
    # Other parameters start over.
    third = tiles.clean_tiled([scene_file], out, 15.0, project=False)
    assert third.projected == 0 and third.kept == second.kept
    assert not Path(third.work).exists(), "the work folder goes once the run is done"
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("a user's file")
    with pytest.raises(FileExistsError):
        tiles.clean_tiled([scene_file], out, 15.0, work=tmp_path / "mine")
    assert (tmp_path / "mine" / "notes.txt").exists()


def test_dask_scheduler_and_two_workers(scene_file, one_process, tmp_path):
    """A real `dask scheduler` and two `dask worker` processes; the command line sends a folder's tiles there."""
    bin_dir = Path(sys.executable).parent
    scheduler_file = tmp_path / "scheduler.json"
    env = {**os.environ, "DASK_DISTRIBUTED__WORKER__DAEMON": "False"}
    processes = [subprocess.Popen([str(bin_dir / "dask"), "scheduler", "--scheduler-file", str(scheduler_file),
                                   "--port", "0", "--no-dashboard"], env=env, stdout=subprocess.DEVNULL,
                                  stderr=subprocess.DEVNULL)]
    try:
        for _ in range(300):
            if scheduler_file.exists() and scheduler_file.stat().st_size:
                break
            time.sleep(0.1)
        for _ in range(2):
            processes.append(subprocess.Popen([str(bin_dir / "dask"), "worker", "--scheduler-file", str(scheduler_file),
                                               "--nthreads", "1", "--memory-limit", "2GB", "--no-dashboard"],
                                              env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        from distributed import Client

        with Client(scheduler_file=str(scheduler_file), timeout=60) as client:
            client.wait_for_workers(2, timeout=60)
            address = client.scheduler.address
            out = tmp_path / "out"
            # The scene's folder, as a survey's folder of tiles would be given.
            assert cli.main(["clean", str(scene_file.parent), "-o", str(out), "--tile", "15", "--scheduler", address,
                             "--keep-work", "--quiet"]) == 0
        import json

        report = json.loads((out / "tiles.report.json").read_text())
        run = tiles.TiledRun(**{k: v for k, v in report.items() if k != "points_per_second"})
        assert run.worker_processes == 2
        assert_same(run, one_process)
    finally:
        for process in processes[::-1]:
            process.terminate()
        for process in processes:
            process.wait(timeout=30)


def test_las_tiles_keep_their_attributes(tmp_path, plugin):
    import laspy

    xyz = terrain_scene(12000, seed=2) + np.array([456000.0, 5234000.0, 100.0])
    header = laspy.LasHeader(point_format=3, version="1.2")
    header.offsets, header.scales = np.array([456000.0, 5234000.0, 100.0]), np.array([0.001] * 3)
    las = laspy.LasData(header)
    las.x, las.y, las.z = xyz.T
    las.intensity = np.arange(len(xyz), dtype=np.uint16)  # each point's index
    source = tmp_path / "survey.laz"
    las.write(str(source))
    original = laspy.read(str(source))
    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(vertex_matrix=np.c_[original.x, original.y, original.z]))
    pipelines.tag_original_indices(ms)
    pipelines.clean_pipeline(estimate_viewpoint=False).run(ms)

    run = tiles.clean_tiled([source], tmp_path / "out", 20.0)
    assert all(p.endswith(".laz") for p in run.outputs) and len(run.outputs) == 9
    cleaned = [laspy.read(p) for p in run.outputs]
    np.testing.assert_allclose(cleaned[0].header.offsets, header.offsets)
    kept = np.concatenate([np.asarray(c.intensity, dtype=np.int64) for c in cleaned])
    np.testing.assert_array_equal(np.sort(kept), np.sort(pipelines.original_indices(ms)))


@pytest.mark.parametrize("params, message", [
    ({"density_scale": "Global"}, "local scale"),
    ({"density_scale": "Point"}, "give prob_threshold"),
    ({"use_viewpoint": True, "viewpoint": [0, 0, 0]}, "viewpoint"),
    ({"estimate_viewpoint": True}, "estimate none"),
])
def test_refuses_what_is_set_over_the_whole_cloud(scene_file, tmp_path, params, message):
    with pytest.raises(ValueError, match=message):
        tiles.clean_tiled([scene_file], tmp_path / "out", 15.0, **params)


@pytest.mark.parametrize("arguments", [["-o", "one.ply", "--tile", "15"], ["-o", "out", "--tile", "0"],
                                       ["-o", "out", "--tile", "15", "--workers", "0"]])
def test_command_line_usage_errors(scene_file, tmp_path, arguments):
    with pytest.raises(SystemExit) as exit_code:
        cli.main(["clean", str(scene_file), *[str(tmp_path / a) if a in ("one.ply", "out") else a for a in arguments]])
    assert exit_code.value.code == 2

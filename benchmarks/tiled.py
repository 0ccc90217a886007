# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
"""Tiled cleaning on Dask against one process: throughput per core and peak memory per worker.

    .venv/bin/python benchmarks/tiled.py --tiles 50 --one-process-tiles 5 --workers 2 --worker-memory 4GB \
        > benchmarks/tiled.md

Generates survey tiles on disk (50 m × 50 m, 2 M points each by default: wavy ground, walls, a tree
canopy volume, 0.2 % strays in the air, scanner noise), cleans ``--tiles`` of them as one cloud in tiles
of ``--tile-size`` (35 m: about 1 M points) on a LocalCluster of ``--workers`` single-threaded workers, and
``--one-process-tiles`` of them merged in one process (the two-stage filter on every core). Prints a
Markdown table. Needs the disk for about 170 bytes per point. With ``--profile-tile N``, cleans tile N alone
and judges its late points in this process instead
(OMP_NUM_THREADS=1 .venv/bin/python benchmarks/tiled.py --folder F --profile-tile 55; ``--repeat``,
``--reuse-freed-memory`` and ``--in-thread`` time its clean again, with the command line's allocation policy, in a
thread as Dask runs tasks).
"""
from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

TILE = 50.0
PARTS = {"ground": 0.80, "walls": 0.12, "canopy": 0.078, "strays": 0.002}
"""Each generated tile's parts, in order, and their shares of its points."""


def part_sizes(points: int) -> list[int]:
    """How many of a generated tile's ``points`` each of PARTS gets, in order (the rest are not generated)."""
    return [int(points * share) for share in PARTS.values()]


def ground_z(x, y):
    """The generated survey's ground height."""
    return 2.0 * np.sin(x / 37.0) + 1.5 * np.cos(y / 23.0) + 0.3 * np.sin((x + y) / 5.0)


def survey_tile(ix: int, iy: int, points: int, seed: int = 0) -> np.ndarray:
    """One generated tile at (ix, iy): ground, two walls, a canopy, strays; noise of 1 cm."""
    rng = np.random.default_rng([seed, ix, iy])
    x0, y0 = ix * TILE, iy * TILE
    n_ground, n_wall, n_tree, n_stray = part_sizes(points)

    gx, gy = rng.uniform(x0, x0 + TILE, n_ground), rng.uniform(y0, y0 + TILE, n_ground)
    parts = [np.column_stack([gx, gy, ground_z(gx, gy) + rng.normal(0, 0.01, n_ground)])]
    for w in range(2):  # walls 30 m long, 8 m high, along x then along y
        t, h = rng.uniform(0, 30, n_wall // 2), rng.uniform(0, 8, n_wall // 2)
        fixed = (y0 + 10 + 25 * w) * np.ones_like(t) + rng.normal(0, 0.01, len(t))
        wx, wy = (x0 + 10 + t, fixed) if w == 0 else (x0 + 10 + 25 * w + rng.normal(0, 0.01, len(t)), y0 + 10 + t)
        parts.append(np.column_stack([wx, wy, ground_z(wx, wy) + h]))
    centre = np.array([x0 + 35, y0 + 15])
    direction = rng.normal(size=(n_tree, 3))
    direction /= np.linalg.norm(direction, axis=1)[:, None]
    radius = 4.0 * rng.uniform(0.6, 1.0, n_tree) ** (1 / 3)
    tree = direction * radius[:, None] + [centre[0], centre[1], ground_z(*centre) + 9.0]
    parts.append(tree)
    sx, sy = rng.uniform(x0, x0 + TILE, n_stray), rng.uniform(y0, y0 + TILE, n_stray)
    parts.append(np.column_stack([sx, sy, ground_z(sx, sy) + rng.uniform(1, 30, n_stray)]))
    return np.vstack(parts)


def write_tile(path: str, ix: int, iy: int, points: int) -> int:
    import pymeshlab

    xyz = survey_tile(ix, iy, points)
    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(vertex_matrix=xyz))
    temporary = f"{path}.tmp.ply"  # renamed when complete: an interrupted run leaves no truncated tile
    ms.save_current_mesh(temporary, binary=True)
    os.replace(temporary, path)
    return len(xyz)


def grid_positions(count: int) -> list[tuple[int, int]]:
    side = int(np.ceil(np.sqrt(count)))
    return [(i // side, i % side) for i in range(count)]


def one_process(paths: list[Path]) -> tuple[int, float]:
    """Loads and merges the tiles, then cleans them in this process; returns points and seconds."""
    import pymeshlab

    from pymeshlab_ext import memory, pipelines

    memory.release_freed_memory()  # each run starts from what it needs, as the command line's files do,
    memory.reuse_freed_memory()  # and reuses what it frees, as they and the tiled runner's tasks do
    start = time.perf_counter()
    xyz = []
    for path in paths:
        ms = pymeshlab.MeshSet()
        ms.load_new_mesh(str(path))
        xyz.append(ms.current_mesh().vertex_matrix())
    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(vertex_matrix=np.vstack(xyz)))
    points = ms.current_mesh().vertex_number()
    del xyz
    pipelines.clean_pipeline().run(ms)
    return points, time.perf_counter() - start


def profile_tile(paths: list[Path], folder: Path, tile_size: float, tile: int, repeat: int = 1,
                 reuse_memory: bool = False, in_thread: bool = False) -> None:
    """Splits the survey into tiles of ``tile_size`` (in this process) and cleans ``tile`` alone ``repeat`` times,
    then judges its late points (the late pass for that tile alone, once the tiles its window reads are cleaned too,
    untimed), timing them: where those passes' time goes. ``reuse_memory`` sets the command line's allocation policy
    first (pymeshlab_ext.memory); ``in_thread`` cleans in a thread other than the main one, as Dask runs tasks."""
    import json
    import threading

    from pymeshlab_ext import memory, pipelines, tiles

    work = folder / "profile-work"
    shutil.rmtree(work, ignore_errors=True)
    work.mkdir(parents=True)
    grid, _ = tiles._split(paths, work, tile_size, lambda _, function, argument_lists: list(
        tiles._serial(function, argument_lists)))
    (work / "tiles").mkdir()
    params = tiles._filter_params({**pipelines.two_stage_defaults(), "project": True})
    late_seconds = []
    judge_late = tiles._late_stage1

    def timed_late(*arguments):
        began = time.perf_counter()
        reasons = judge_late(*arguments)
        late_seconds.append(time.perf_counter() - began)
        return reasons

    tiles._late_stage1 = timed_late

    def clean() -> None:
        if reuse_memory:
            memory.reuse_freed_memory()
        for _ in range(repeat):
            began = time.perf_counter()
            result = tiles._clean_tile_task(tile, grid, str(work), params)
            print(json.dumps({"tile": tile, "own_points": result["points"], "late_points": result["late"],
                              "pending_planes": result["pending"],
                              "clean_seconds": round(time.perf_counter() - began, 1)}), flush=True)
        if result["late"]:  # the late pass, for this tile alone: its window reads the neighbours' clean results
            for other in grid.tiles_near(tile, result["late_reach"]):
                if other != tile and (work / "points" / tiles._tile_name(other)).exists():
                    tiles._clean_tile_task(other, grid, str(work), params)
            began = time.perf_counter()
            tiles._late_task([tile], grid, str(work), params, result["late_reach"])
            print(json.dumps({"tile": tile, "late_task_seconds": round(time.perf_counter() - began, 1),
                              "late_stage1_seconds": round(sum(late_seconds), 1)}), flush=True)

    if in_thread:
        cleaner = threading.Thread(target=clean)
        cleaner.start()
        cleaner.join()
    else:
        clean()
    shutil.rmtree(work)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--tiles", type=int, default=50)
    parser.add_argument("--tile-points", type=int, default=2_000_000)
    parser.add_argument("--one-process-tiles", type=int, default=5)
    parser.add_argument("--tile-size", type=float, default=35.0, help="the tiled run's tiles (m)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--worker-memory", default="4GB")
    parser.add_argument("--folder", type=Path, help="where to generate (default: a temporary folder, removed)")
    parser.add_argument("--profile-tile", type=int, metavar="TILE",
                        help="instead: clean this tile of the survey alone in this process (run it with OMP_NUM_THREADS=1 "
                             "for one worker's time) and print where its time goes")
    parser.add_argument("--repeat", type=int, default=1, help="with --profile-tile: clean the tile this many times")
    parser.add_argument("--reuse-freed-memory", action="store_true",
                        help="with --profile-tile: the command line's allocation policy (pymeshlab_ext.memory)")
    parser.add_argument("--in-thread", action="store_true",
                        help="with --profile-tile: clean in a thread other than the main one, as Dask runs tasks")
    args = parser.parse_args()

    from distributed import Client

    from pymeshlab_ext import tiles

    folder = args.folder or Path(tempfile.mkdtemp(prefix="pco-tiled-"))
    inputs = folder / "survey"
    inputs.mkdir(parents=True, exist_ok=True)
    cores = os.cpu_count() or 1
    with tiles.local_cluster(args.workers, args.worker_memory) as cluster, Client(cluster) as client:
        positions = grid_positions(args.tiles)
        paths = [inputs / f"survey_{ix:03d}_{iy:03d}.ply" for ix, iy in positions]
        futures = [client.submit(write_tile, str(p), ix, iy, args.tile_points, pure=False)
                   for p, (ix, iy) in zip(paths, positions) if not p.exists()]
        client.gather(futures)
        print(f"generated {len(paths)} tiles in {inputs}", file=sys.stderr)
        if args.profile_tile is not None:
            profile_tile(paths, folder, args.tile_size, args.profile_tile, args.repeat, args.reuse_freed_memory,
                         args.in_thread)
            return 0
        out = folder / "cleaned"
        shutil.rmtree(out, ignore_errors=True)
        start = time.perf_counter()
        run = tiles.clean_tiled(paths, out, args.tile_size, client=client, progress=tiles.print_progress)
        tiled_seconds = time.perf_counter() - start
    # Best of two: its time varied by a fifth between runs (57 and 72 s on the same 10 M points).
    points_one, seconds_one = min((one_process(paths[:args.one_process_tiles]) for _ in range(2)),
                                  key=lambda run: run[1])
    per_core_one = points_one / seconds_one / cores
    per_core_tiled = run.points / tiled_seconds / args.workers
    print("| run | points | cores | wall time | points/s per core | peak memory |")
    print("|---|---|---|---|---|---|")
    print(f"| one process (two-stage filter, {cores} threads, best of 2) | {points_one / 1e6:.0f} M | {cores} | {seconds_one:.0f} s | "
          f"{per_core_one:,.0f} | — |")
    print(f"| tiled, {args.workers} Dask workers limited to {args.worker_memory} | {run.points / 1e6:.0f} M "
          f"({run.tiles} tiles of {args.tile_size:g} m) | {args.workers} | {tiled_seconds:.0f} s | {per_core_tiled:,.0f} "
          f"(**{per_core_tiled / per_core_one:.2f}×**) | {run.peak_worker_bytes / 2**30:.2f} GiB per worker |")
    print()
    print("Tiled passes: " + ", ".join(f"{name} {s:.0f} s" for name, s in run.seconds.items())
          + f"; halos {min(run.halos):.2f}–{max(run.halos):.2f} m (scored bands {min(run.bands):.2f}–"
          f"{max(run.bands):.2f} m); reruns {run.reruns}; points judged late {run.late_points}, planes fitted late "
          f"{run.late_planes}, second looks taken after the guard {run.late_sheets}; {run.kept / 1e6:.2f} M kept "
          f"({100 * (1 - run.kept / run.points):.2f} % removed).")
    print()
    print(f"Command: `{' '.join(['.venv/bin/python', *sys.argv])}` on {cores} cores.")
    if args.folder is None:
        shutil.rmtree(folder)
    return 0


if __name__ == "__main__":
    sys.exit(main())

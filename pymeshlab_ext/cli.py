# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
"""Command line (``pymeshlab-ext``, or ``python -m pymeshlab_ext``).

    pymeshlab-ext clean scans/*.ply -o cleaned/ [--jobs 2]
    pymeshlab-ext reconstruct scan.ply -o mesh.ply [--method ball_pivoting]

Inputs: anything pymeshlab reads (PLY, OBJ, XYZ, PTS, …), LAS/LAZ through laspy and E57 through
pye57. LAS/LAZ clean to LAS/LAZ with their scales, offsets and attributes kept; E57 to E57, each
scan cleaned from its own station (its pose) and written back with its pose and fields. Inputs are never overwritten,
outputs only with --overwrite, and always through a temporary file. Each output gets a report
(NAME.json, NAME.md and pictures) unless --no-report. Exit codes: 0 done, 1 a file failed,
2 bad usage.
"""
from __future__ import annotations

import argparse
import os
import sys
from dataclasses import replace
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

import numpy as np

from . import e57_io, files, las_io, memory, pipelines, progress


def _defaults_text() -> str | None:
    """The filter's defaults, for --help (none when the plugin is missing)."""
    try:
        defaults = pipelines.two_stage_defaults()
    except Exception:  # noqa: BLE001 - help must print whatever is wrong with the plugin
        return None
    return "Defaults (the filter's own): " + ", ".join(f"--{k.replace('_', '-')} {v:.4g}" if isinstance(v, float)
                                                      else f"--{k.replace('_', '-')} {v}" for k, v in defaults.items())


# The two-stage filter's parameters that the command line takes as --name-with-dashes. Defaults are the
# filter's own (pipelines.two_stage_defaults): only what is given is passed on.
FILTER_OPTIONS = (
    ("k_neighbors", dict(type=int, help="stage 1 neighbours")),
    ("prob_threshold", dict(type=float, help="δ in [0, 1]; 0 = automatic")),
    ("density_scale", dict(choices=pipelines.DENSITY_SCALE_NAMES, help="distance scale of LD")),
    ("min_component_size", dict(type=int, help="small detached blobs (closed, filling a volume, more than 4 "
                                                "spacings from anything kept) with fewer points are removed; 0 = off")),
    ("plane_k_neighbors", dict(type=int, help="stage 2 neighbours")),
    ("max_surface_variation", dict(type=float, help="stage 2 edge guard; 1 (with --plane-scales 1 "
                                                    "--min-deviation-sigmas 0 --no-fit-quadrics --no-thin-parts) "
                                                    "projects every point, as in the paper")),
    ("noise_guard_factor", dict(type=float, help="the edge guard rises to this many times the cloud's median surface "
                                                 "variation on noisy scans; 0 keeps it fixed")),
    ("plane_guard_factor", dict(type=float, help="with quadrics, a point also stays where its plane fits this many "
                                                 "times worse than the cloud's median plane (a sharp edge); 0: the "
                                                 "quadric's guard alone")),
    ("plane_scales", dict(type=int, help="stage 2 fits planes on k, 2k, ... this many times k neighbours and keeps "
                                         "the flattest; 1 = k only, as in the paper")),
    ("min_deviation_sigmas", dict(type=float, help="stage 2 moves a point only when it lies farther from its plane "
                                                   "than this many of its neighbours' deviations; 0 moves every point "
                                                   "the guard lets through")),
    ("estimate_viewpoint", dict(action=argparse.BooleanOptionalAction, default=None,
                                help="without --viewpoint, find the scanner position from the sampling (a scan "
                                     "from one station) and remove veil points from there, where one station "
                                     "explains it (on by default; the report says what was found)")),
    ("fit_quadrics", dict(action=argparse.BooleanOptionalAction, default=None,
                          help="stage 2 fits a quadric over each plane, so that curved surfaces are not flattened; "
                               "--no-fit-quadrics: planes alone, as in the paper")),
    ("thin_parts", dict(action=argparse.BooleanOptionalAction, default=None,
                        help="stage 2 takes a second look at a point whose neighbourhood fails the guard because it "
                             "holds both faces of a thin part, and moves it onto the nearer face when it lies off "
                             "it, and a point whose own fit crosses both faces goes by the nearer face instead; "
                             "--no-thin-parts: neither look, as in the paper")),
    ("neighbour_surfaces", dict(action=argparse.BooleanOptionalAction, default=None,
                                help="stage 2 also checks a point its own fit leaves in place against its nearest "
                                     "neighbours' surfaces, and moves it onto the nearest when most of them have it "
                                     "3 to 20 sigmas off (groups of attached outliers); --no-neighbour-surfaces: "
                                     "each point's own fit decides, as in the paper")),
)


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="pymeshlab-ext", description="Point-cloud outlier removal "
                                     "(Ning et al. 2018) and reconstruction with MeshLab's filters.")
    commands = parser.add_subparsers(dest="command", required=True)
    for name, help_text in (("clean", "remove outliers: duplicates, local density, plane projection"),
                            ("reconstruct", "clean, then normals and Screened Poisson (or ball pivoting)")):
        sub = commands.add_parser(name, help=help_text, epilog=_defaults_text())
        sub.add_argument("inputs", nargs="+", type=Path, help="scans")
        sub.add_argument("-o", "--output", type=Path, required=True,
                         help="output folder, or output file when there is one input")
        sub.add_argument("--suffix", default=f"_{name}" if name == "clean" else "_mesh",
                         help="added to each output's name when writing to a folder")
        sub.add_argument("--overwrite", action="store_true", help="replace existing outputs (never an input)")
        sub.add_argument("--jobs", type=int, default=1, help="files processed in parallel (processes)")
        sub.add_argument("--no-report", dest="report", action="store_false", help="skip the per-file report")
        sub.add_argument("--quiet", action="store_true",
                         help="no progress on stderr (bars on a terminal, lines otherwise)")
        for param, options in FILTER_OPTIONS:
            sub.add_argument("--" + param.replace("_", "-"), **options)
        sub.add_argument("--no-project", dest="project", action="store_false", default=None, help="skip stage 2")
        sub.add_argument("--viewpoint", type=float, nargs=3, metavar=("X", "Y", "Z"),
                         help="the scanner position (one station): removes veil points too; a scan with a "
                              "camera (PLY range map) uses its own")
        sub.add_argument("--no-viewpoint", dest="use_viewpoint", action="store_false", default=None,
                         help="ignore the scan's camera")
        if name == "clean":
            tiled = sub.add_argument_group("tiled runs (clouds larger than one process; pymeshlab_ext.tiles)")
            tiled.add_argument("--tile", type=float, metavar="SIZE",
                               help="clean the inputs (files, or folders of a survey's tiles) as one cloud, in "
                                    "square tiles of SIZE (x, y, in the cloud's units) with halos, on Dask; "
                                    "outputs one file per tile in the output folder")
            tiled.add_argument("--workers", type=int, default=os.cpu_count() or 1,
                               help="local Dask worker processes (default: one per core)")
            tiled.add_argument("--worker-memory", default="4GB", help="memory limit of each local worker")
            tiled.add_argument("--scheduler", metavar="ADDRESS",
                               help="a running Dask scheduler (tcp://host:8786) instead of local workers")
            tiled.add_argument("--work", type=Path, help="folder for the tiles and the passes' results "
                                                        "(default OUTPUT/.tiles-work; a rerun skips what is done)")
            tiled.add_argument("--keep-work", action="store_true", help="keep the work folder after the run")
        if name == "reconstruct":
            sub.add_argument("--method", choices=("poisson", "ball_pivoting"), default="poisson")
            sub.add_argument("--normal-k", type=int, default=10, help="neighbours for the normals (default 10)")
            sub.add_argument("--max-gap", type=float, default=4.0,
                             help="mesh vertices farther than this many local spacings from the cleaned cloud "
                                  "are removed, and separate pieces nearest to fewer than --min-piece-points "
                                  "cloud points (default 4; 0 keeps the whole surface)")
            sub.add_argument("--min-piece-points", type=int, default=pipelines.MIN_PIECE_POINTS,
                             help=f"see --max-gap (default {pipelines.MIN_PIECE_POINTS})")
            sub.add_argument("--point-weight", type=float, default=pipelines.POISSON_POINT_WEIGHT,
                             help="Screened Poisson's screening weight: how closely the surface follows the points "
                                  f"(default {pipelines.POISSON_POINT_WEIGHT:g}; MeshLab's 4 smooths more where "
                                  "the points are sparse, 0 turns the screening off)")
            sub.add_argument("--no-orient-sheets", dest="orient_sheets", action="store_false",
                             help="keep MeshLab's normal orientation, which can face both sheets of a thin "
                                  "part the same way (by default it is made consistent along each sheet)")
    return parser


def _given_clean_params(args) -> dict:
    """The stage parameters the user set; the others keep the filter's defaults."""
    given = {param: getattr(args, param) for param, _ in FILTER_OPTIONS}
    given.update(project=args.project, use_viewpoint=True if args.viewpoint else args.use_viewpoint,
                 viewpoint=args.viewpoint)
    return {name: value for name, value in given.items() if value is not None}


def _pipeline(args, clean: dict) -> pipelines.Pipeline:
    if args.command == "clean":
        return pipelines.clean_pipeline(**clean)
    return pipelines.reconstruct_pipeline(args.method, args.normal_k, args.max_gap, args.min_piece_points,
                                          args.orient_sheets, args.point_weight, **clean)


def _targets(args) -> list[Path]:
    single_file = len(args.inputs) == 1 and args.output.suffix and not args.output.is_dir()
    if single_file:
        return [args.output]
    targets = []
    for source in args.inputs:
        suffix = source.suffix
        if args.command == "reconstruct" and (las_io.is_las(source) or e57_io.is_e57(source)):
            suffix = ".ply"  # a mesh has no LAS or E57 form
        targets.append(args.output / f"{source.stem}{args.suffix}{suffix}")
    return targets


def _check_paths(source: Path, target: Path, args) -> None:
    if target.resolve() == source.resolve():
        raise FileExistsError(f"output {target} would overwrite its input")
    if target.exists() and not args.overwrite:
        raise FileExistsError(f"{target} exists; pass --overwrite to replace it")
    if not source.is_file():
        raise FileNotFoundError(f"{source}: no such file")
    if args.command == "clean":
        for kind, is_kind in (("LAS/LAZ", las_io.is_las), ("E57", e57_io.is_e57)):
            if is_kind(source) != is_kind(target):
                raise ValueError(f"{target}: a cleaned {kind} cloud is written as {kind}, and other clouds as "
                                 f"other formats")


def _run(ms, pipeline: pipelines.Pipeline, name: str, args):
    """Runs ``pipeline`` on the current mesh; returns its steps, stage 1's quality and reasons (per
    input point, 0 kept; duplicates removed before count as kept), and the kept input indices."""
    points = ms.current_mesh().vertex_number()
    pipelines.tag_original_indices(ms)
    observed = {}

    def after_step(step, mesh_set):
        if step.filter == "compute_normal_for_point_clouds":  # the cloud a reconstruction is made from
            observed["cloud"] = mesh_set.current_mesh().vertex_matrix().copy()
        if step.filter == pipelines.TWO_STAGE:
            mesh = mesh_set.current_mesh()
            observed["pro"] = mesh.vertex_scalar_array().copy()
            reasons = np.zeros(points, dtype=np.int8)
            reasons[pipelines.original_indices(mesh_set)] = mesh.vertex_custom_scalar_attribute_array(
                pipelines.OUTLIER_REASON)
            observed["reasons"] = reasons

    with progress.file_progress(name, args.step_progress) as shown:
        steps = pipeline.run(ms, progress=shown.step, after_step=after_step)
    kept = pipelines.original_indices(ms) if args.command == "clean" else None
    if "cloud" in observed:
        mesh = ms.current_mesh()
        steps[-1].result.update(pipelines.cloud_coverage(observed["cloud"], mesh.vertex_matrix(), mesh.face_matrix()))
    return steps, observed.get("pro"), observed.get("reasons"), kept


def _load(source: Path, pymeshlab):
    """A MeshSet whose current mesh is the input (an E57 file's scans merged in its frame) and, for
    LAS/LAZ, the laspy data."""
    ms = pymeshlab.MeshSet()
    las = None
    if las_io.is_las(source):
        las, xyz = las_io.read_las(source)
        ms.add_mesh(pymeshlab.Mesh(vertex_matrix=xyz))
    elif e57_io.is_e57(source):
        scans = e57_io.read_e57(source)
        ms.add_mesh(pymeshlab.Mesh(vertex_matrix=np.vstack([scan.to_file_frame(scan.xyz) for scan in scans])))
    else:
        ms.load_new_mesh(str(source))
    return ms, las


def _clean_e57(source: Path, target: Path, args, pymeshlab):
    """Each scan cleaned from its own station (its pose's origin, unless --no-viewpoint or
    --viewpoint), written back with its pose and fields."""
    scans = e57_io.read_e57(source)
    given = _given_clean_params(args)
    steps, pros, reasons, kept, xyz = [], [], [], [], []
    for scan in scans:
        clean = dict(given)
        if clean.get("use_viewpoint", True):
            station = np.zeros(3) if args.viewpoint is None else scan.to_scan_frame(args.viewpoint)
            clean.update(use_viewpoint=True, viewpoint=station.tolist())
        ms = pymeshlab.MeshSet()
        ms.add_mesh(pymeshlab.Mesh(vertex_matrix=scan.xyz))
        label = scan.name
        scan_steps, pro, why, rows = _run(ms, pipelines.clean_pipeline(**clean), f"{source.name} {label}", args)
        steps += [replace(step, label=f"{label}: {step.label}") for step in scan_steps]
        pros.append(pro)
        reasons.append(why)
        kept.append(rows)
        xyz.append(ms.current_mesh().vertex_matrix())
        pipelines.free_custom_attributes(ms)
    files.write_atomically(target, lambda path: e57_io.write_e57(path, scans, kept, xyz), args.overwrite)
    before = np.vstack([scan.to_file_frame(scan.xyz) for scan in scans])
    after = np.vstack([scan.to_file_frame(points) for scan, points in zip(scans, xyz)])
    return steps, np.concatenate(pros), np.concatenate(reasons), before, after


def process(source: Path, target: Path, args) -> str:
    """Cleans or reconstructs one file; returns the lines to print. Raises on any failure."""
    import pymeshlab

    _check_paths(source, target, args)
    if args.command == "clean" and e57_io.is_e57(source):
        steps, pro, reasons, before, after = _clean_e57(source, target, args, pymeshlab)
    else:
        ms, las = _load(source, pymeshlab)
        before = ms.current_mesh().vertex_matrix().copy()
        steps, pro, reasons, kept = _run(ms, _pipeline(args, _given_clean_params(args)), source.name, args)
        after = ms.current_mesh().vertex_matrix()
        if las is not None and args.command == "clean":
            files.write_atomically(target, lambda path: las_io.write_las(path, las, kept, after), args.overwrite)
        else:
            pipelines.save_atomically(ms, target, overwrite=args.overwrite)
        pipelines.free_custom_attributes(ms)
    deltas = [s.result.get("prob_threshold") for s in steps if s.filter == pipelines.TWO_STAGE]
    delta = deltas[0] if deltas else None
    lines = [f"{source} -> {target}"]
    lines += [f"  {s.label:<45} {s.vertices_before:>9} -> {s.vertices_after:<9} vertices"
              + (f" {s.faces_after} faces" if s.faces_after else "") + (" (skipped)" if s.skipped else "")
              for s in steps]
    lines.append(f"  delta {delta:.4f}, {sum(s.seconds for s in steps):.2f} s" if delta is not None else "")
    for stage1 in (s.result for s in steps if s.filter == pipelines.TWO_STAGE and s.result.get("viewpoint_estimated")):
        lines.append("  scanner position estimated at (" + ", ".join(f"{c:.6g}" for c in stage1["estimated_viewpoint"])
                     + "): veil points judged from there")
    coverage = steps[-1].result
    if "cloud_off_mesh_share" in coverage:
        lines.append(f"  {100 * coverage['cloud_off_mesh_share']:.2f} % of the cleaned points lie more than 3 local "
                     f"spacings from the mesh (p99 {coverage['cloud_to_mesh_p99_spacings']:.2f} spacings)")
    if args.report:
        from .report import write_report

        base = target.parent / f"{target.stem}.report"
        write_report(base, source, target, steps, pro, delta, before, after, reasons)
        lines.append(f"  report {base}.md")
    return "\n".join(line for line in lines if line)


def _process_safely(source: Path, target: Path, args) -> tuple[bool, str]:
    memory.reuse_freed_memory()
    try:
        return True, process(source, target, args)
    except Exception as error:  # one bad file must not stop the batch
        message = " ".join(str(error).split())
        return False, f"pymeshlab-ext: {source}: {message}"
    finally:
        memory.release_freed_memory()  # the next file starts from what it needs


def _tiled(args) -> int:
    """One cloud from all inputs, cleaned in tiles on Dask (local workers or --scheduler)."""
    from . import tiles

    clean = _given_clean_params(args)
    # A folder stands for the tiles of one survey in it.
    inputs = [file for path in args.inputs
              for file in (sorted(p for p in path.iterdir() if p.is_file() and not p.name.startswith("."))
                           if path.is_dir() else [path])]
    client = cluster = None
    try:
        from distributed import Client

        if args.scheduler:
            client = Client(args.scheduler)
        else:
            cluster = tiles.local_cluster(args.workers, args.worker_memory)
            client = Client(cluster)
        run = tiles.clean_tiled(inputs, args.output, args.tile, client=client, work=args.work,
                                keep_work=args.keep_work, progress=None if args.quiet else tiles.print_progress, **clean)
    except Exception as error:  # noqa: BLE001 - any failure is reported, not raised at the user
        print(f"pymeshlab-ext: {' '.join(str(error).split())}", file=sys.stderr)
        return 1
    finally:
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    print(f"{len(inputs)} input(s) -> {run.output}: {run.points} points in {run.tiles} tiles, {run.kept} kept, "
          f"{run.points_per_second:,.0f} points/s; report {Path(run.output) / 'tiles.report.md'}")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    if args.jobs < 1:
        parser.error("--jobs must be at least 1")
    if getattr(args, "tile", None) is not None:
        if not args.tile > 0:
            parser.error("--tile must be > 0")
        if args.workers < 1:
            parser.error("--workers must be at least 1")
        if args.output.suffix and not args.output.is_dir():
            parser.error("a tiled run writes one file per tile: -o must be a folder")
        return _tiled(args)
    targets = _targets(args)
    folder = targets[0].parent
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        print(f"pymeshlab-ext: cannot create output folder {folder}: {error}", file=sys.stderr)
        return 1
    jobs = list(zip(args.inputs, targets))
    mode = progress.mode_for(args.quiet)
    in_parallel = args.jobs > 1 and len(jobs) > 1
    # Bars from several processes would overwrite each other: in parallel only the files' bar.
    args.step_progress = progress.QUIET if in_parallel and mode == progress.BARS else mode
    if in_parallel:
        pool = ProcessPoolExecutor(max_workers=args.jobs, mp_context=get_context("spawn"))
        outcomes = pool.map(_process_safely, *zip(*jobs), [args] * len(jobs))
    else:
        outcomes = (_process_safely(source, target, args) for source, target in jobs)
    batch = progress.BatchProgress(len(jobs), mode)
    failures = 0
    for ok, text in outcomes:
        batch.file_done(text, ok)
        failures += not ok
    batch.close()
    return 1 if failures else 0

# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
"""Command line: ``pymeshlab-ext clean SCAN... -o OUT_DIR`` (also ``python -m pymeshlab_ext``).

Exit codes: 0 done, 1 a file could not be processed, 2 bad usage (as argparse).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from . import pipelines


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="pymeshlab-ext", description=__doc__.splitlines()[0])
    commands = parser.add_subparsers(dest="command", required=True)
    clean = commands.add_parser("clean", help="remove outliers: duplicates, local density, plane projection")
    clean.add_argument("inputs", nargs="+", type=Path, help="scans in any format pymeshlab reads")
    clean.add_argument("-o", "--output-dir", type=Path, required=True, help="folder for the cleaned files")
    clean.add_argument("--suffix", default="_clean", help="added to each output's name (default: _clean)")
    clean.add_argument("--overwrite", action="store_true", help="replace existing outputs (never an input)")
    clean.add_argument("--k-neighbors", type=int, default=50, help="stage 1 neighbours (default 50)")
    clean.add_argument("--prob-threshold", type=float, default=0.0, help="δ in [0, 1]; 0 = automatic")
    clean.add_argument("--density-scale", choices=pipelines.DENSITY_SCALE_NAMES, default="Neighborhood")
    clean.add_argument("--min-component-size", type=int, default=100,
                       help="detached groups smaller than this are removed; 0 = off")
    clean.add_argument("--plane-k-neighbors", type=int, default=10, help="stage 2 neighbours (default 10)")
    clean.add_argument("--no-project", dest="project", action="store_false", help="skip stage 2")
    return parser


def _clean_one(source: Path, args: argparse.Namespace) -> str:
    import pymeshlab  # deferred: argparse errors should not wait for pymeshlab to load

    target = args.output_dir / f"{source.stem}{args.suffix}{source.suffix}"
    if target.resolve() == source.resolve():
        raise FileExistsError(f"output {target} would overwrite its input")
    if target.exists() and not args.overwrite:
        raise FileExistsError(f"{target} exists; pass --overwrite to replace it")
    if not source.is_file():
        raise FileNotFoundError(f"{source}: no such file")
    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(str(source))
    report = pipelines.clean_point_cloud(
        ms, k_neighbors=args.k_neighbors, prob_threshold=args.prob_threshold, density_scale=args.density_scale,
        min_component_size=args.min_component_size, plane_k_neighbors=args.plane_k_neighbors, project=args.project)
    pipelines.save_atomically(ms, target, overwrite=args.overwrite)
    stage = report.two_stage
    lines = [f"{source} -> {target}",
             f"  input points            {report.input_vertex_number}",
             f"  duplicates removed      {report.duplicates_removed}",
             f"  stage 1 (local density) {stage['input_vertex_number']} -> {stage['stage1_vertex_number']}"
             f"  (delta {stage['prob_threshold']:.4f}, {stage['detached_number']} in detached groups)"]
    if args.project:
        lines.append(f"  stage 2 (projection)    {stage['stage2_vertex_number']} points projected, none removed")
    lines.append(f"  removed {stage['removed_percentage']:.2f} % in {stage['time_seconds']:.3f} s")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    if not args.output_dir.is_dir():
        try:
            args.output_dir.mkdir(parents=True, exist_ok=True)
        except OSError as error:
            print(f"pymeshlab-ext: cannot create output folder {args.output_dir}: {error}", file=sys.stderr)
            return 1
    failures = 0
    for source in args.inputs:
        try:
            print(_clean_one(source, args), flush=True)
        except Exception as error:  # one bad file must not stop the batch
            failures += 1
            message = str(error).strip().replace("\n", " ")
            print(f"pymeshlab-ext: {source}: {message}", file=sys.stderr)
    return 1 if failures else 0

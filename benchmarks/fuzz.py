# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
"""Fuzzes the three filters through pymeshlab with random and degenerate clouds and parameters.

    .venv/bin/python benchmarks/fuzz.py --minutes 3

Every call must either succeed with a sane result or raise PyMeshLabException. Cases run in a child
process, so that a crash is caught too; anything else is written to benchmarks/fuzz_findings.json
with the seed that reproduces it (``--replay SEED``).
"""
from __future__ import annotations

import argparse
import json
import multiprocessing
import sys
import time
import traceback
import warnings
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
FILTERS = ("compute_selection_point_cloud_outliers_by_density", "apply_coord_point_cloud_plane_projection",
           "meshing_remove_point_cloud_outliers_two_stage")


def make_case(seed: int):
    rng = np.random.default_rng(seed)
    n = int(rng.choice([1, 2, 3, 5, 12, 60, 500, 3000]))
    kind = rng.choice(["uniform", "duplicates", "identical", "collinear", "coplanar", "clusters", "tiny", "huge",
                       "non_finite"])
    pts = rng.random((n, 3))
    if kind == "duplicates":
        pts = pts[rng.integers(0, max(1, n // 5), n)]
    elif kind == "identical":
        pts[:] = pts[0]
    elif kind == "collinear":
        pts = np.outer(rng.random(n), rng.normal(size=3))
    elif kind == "coplanar":
        pts[:, 2] = 0.0
    elif kind == "clusters":
        pts = rng.normal(size=(max(1, n // 30), 3))[rng.integers(0, max(1, n // 30), n)] + 1e-3 * rng.normal(size=(n, 3))
    elif kind == "tiny":
        pts *= 1e-9
    elif kind == "huge":
        pts = pts * 1e-3 + 1e7
    elif kind == "non_finite":
        pts[rng.integers(0, n)] = [np.nan, np.inf, -np.inf][rng.integers(0, 3)]
    name = FILTERS[rng.integers(0, 3)]
    params = {}
    if rng.random() < 0.8:
        params["k_neighbors"] = int(rng.integers(-2, n + 3))
    if name != FILTERS[1]:
        if rng.random() < 0.5:
            params["prob_threshold"] = float(rng.choice([-0.5, 0.0, 0.3, 0.7, 1.0, 1.5]))
        if rng.random() < 0.5:
            params["density_scale"] = int(rng.integers(0, 4))
        if rng.random() < 0.5:
            params["min_component_size"] = int(rng.integers(-1, 300))
        if rng.random() < 0.3:  # the scanner position: anywhere, on a point, or not finite
            params["use_viewpoint"] = True
            params["viewpoint"] = [pts[0], rng.normal(size=3) * 10, np.array([np.nan, 0.0, np.inf])][rng.integers(0, 3)]
    if name != FILTERS[0] and rng.random() < 0.5:
        params["max_surface_variation"] = float(rng.choice([-0.1, 0.0, 0.01, 0.02, 0.5, 1.0, 1.2]))
    if name != FILTERS[0] and rng.random() < 0.5:
        params["noise_guard_factor"] = float(rng.choice([-1.0, 0.0, 0.5, 3.0, 50.0, np.inf, np.nan]))
    if name != FILTERS[0] and rng.random() < 0.3:
        params["plane_scales"] = int(rng.choice([-1, 0, 1, 3, 10, 1000]))
    if name != FILTERS[0] and rng.random() < 0.3:
        params["min_deviation_sigmas"] = float(rng.choice([-1.0, 0.0, 2.0, 100.0, np.inf, np.nan]))
    if name == FILTERS[2] and rng.random() < 0.5:
        params["plane_k_neighbors"] = int(rng.integers(-1, n + 3))
    if name == FILTERS[2] and rng.random() < 0.5:
        params["delete_outliers"] = bool(rng.random() < 0.5)
    return pts, name, params, str(kind)


def run_case(seed: int) -> str | None:
    """None when the filter behaved; else what went wrong."""
    import pymeshlab

    warnings.filterwarnings("ignore")
    import pymeshlab_ext  # noqa: F401

    pts, name, params, _ = make_case(seed)
    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(vertex_matrix=pts))
    try:
        ms.apply_filter(name, **params)
    except pymeshlab.PyMeshLabException as error:
        return None if str(error).strip() else "empty error message"
    except Exception:
        return "unexpected exception: " + traceback.format_exc(limit=1)
    out = ms.current_mesh().vertex_matrix()
    if len(out) > len(pts) or (len(out) and not np.isfinite(out).all()):
        return f"bad output: {len(out)} vertices from {len(pts)}"
    return None


def _worker(seeds, queue):
    for seed in seeds:
        queue.put((seed, run_case(seed)))


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--minutes", type=float, default=3.0)
    parser.add_argument("--replay", type=int)
    args = parser.parse_args()
    if args.replay is not None:
        print(make_case(args.replay)[1:], run_case(args.replay))
        return
    findings, done, seed = [], 0, 0
    deadline = time.monotonic() + 60 * args.minutes
    context = multiprocessing.get_context("spawn")
    while time.monotonic() < deadline:
        batch = list(range(seed, seed + 200))
        queue = context.Queue()
        child = context.Process(target=_worker, args=(batch, queue))
        child.start()
        seen = set()
        while child.is_alive() or not queue.empty():
            try:
                case, problem = queue.get(timeout=1)
            except Exception:
                continue
            seen.add(case)
            if problem:
                findings.append({"seed": case, "case": repr(make_case(case)[1:]), "problem": problem})
        child.join()
        if child.exitcode != 0:  # a crash: the first seed without an answer did it
            crashed = next(s for s in batch if s not in seen)
            findings.append({"seed": crashed, "case": repr(make_case(crashed)[1:]),
                             "problem": f"process died with exit code {child.exitcode}"})
            seen.add(crashed)
        done += len(seen)
        seed = max(seen) + 1 if seen else seed + len(batch)
    (HERE / "fuzz_findings.json").write_text(json.dumps({"cases": done, "findings": findings}, indent=2) + "\n")
    print(f"{done} cases, {len(findings)} findings", file=sys.stderr)


if __name__ == "__main__":
    main()

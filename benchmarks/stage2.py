# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
"""Stage 2 at every noise level: the plugin's projection filter on what stage 1 keeps, against the
true surface, in noise sigmas σ.

    .venv/bin/python benchmarks/stage2.py
    .venv/bin/python benchmarks/stage2.py --fresh-seed 12   (the default and the one before it, fresh clouds)
    .venv/bin/python benchmarks/stage2.py --neighbours-on-scans   (what the neighbours' check moves on scans)
    .venv/bin/python benchmarks/stage2.py --plane-guard-on-scans   (what the plane guard keeps in place on scans)
    .venv/bin/python benchmarks/stage2.py --speed   (the time of both filters at 1 M points, on an idle machine)

Clouds from benchmarks/labelled_clouds.py (the benchmark's outliers; attached outliers 5–10 σ off the
surface): the bunny (detailed, curved), the box (sharp edges and corners) and a thin plate (2.3
spacings thick at 30 000 samples, 0.9 at 5 000, 7.3 at 300 000), noise 0.05–0.5 of the sample spacing,
5 000 to 300 000 samples;
and pymeshlab's cow (detailed), airplane (thin wings) and bone (smooth) at 30 000 samples.
Settings: the default (planes on 10, 20 and 30 neighbours, the flattest kept, and a quadric over it;
only points off both by two of their neighbours' sigmas move, onto the quadric; the guard 3 × the
cloud's median quadric variation, at least 0.002, and the plane guard: the plane under the quadric at most 5 × the
cloud's median for those; a point whose fit fails either takes a second look: between
two parallel sheets of its neighbours, the faces of a thin part, it moves onto the nearer; a point its own fit
leaves in place is checked against its neighbours' surfaces), the default before the plane guard
(pipelines.QUADRIC_GUARD_ONLY), the one before the neighbours' check (pipelines.OWN_FITS_ONLY), the one before the second look (pipelines.OWN_PLANES_ONLY), the default before quadrics (pipelines.PLANES: the
same on planes alone, the guard at least 0.02), the one before that (one scale of 10, every point within
the guard moves), the fixed guard 0.02 of before that (noise_guard_factor 0) and the paper's projection
of every point on its 10 neighbours.
Measures: the attached outliers' median distance; the inliers' 90th percentile; the mean over the
inliers within two spacings of a sharp edge (box and plate); the plate's thickness (its top samples'
mean height minus its bottom ones', over the true thickness); each before → after. Then what the second look
moves on scanner-benchmark scans (benchmarks/scanner_scenes.py); apart (--speed), the time of
both filters at 1 M points (a noisy unit sphere): one scale moving every point, planes, no second look, own fits
only, the quadric's guard alone, default.
Rewrites the stage2 section of benchmarks/RESULTS.md.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np
import pymeshlab

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
warnings.filterwarnings("ignore", message="the MeshLab plugin")
import labelled_clouds as lc  # noqa: E402
from perf_worker import CORE_BENCH  # noqa: E402
from results import replace_section  # noqa: E402
from scores import distance_to_surface, pymeshlab_samples, source_meshes  # noqa: E402

from pymeshlab_ext import load, pipelines, reference as ref  # noqa: E402

NOISES = (0.05, 0.1, 0.2, 0.3, 0.5)
GUARDS = {"default": {},
          "the quadric's guard alone (pipelines.QUADRIC_GUARD_ONLY, the default before the plane guard)":
              pipelines.QUADRIC_GUARD_ONLY,
          "own fits only (pipelines.OWN_FITS_ONLY, the default before the neighbours' surfaces)": pipelines.OWN_FITS_ONLY,
          "no second look at thin parts (pipelines.OWN_PLANES_ONLY, the default before it)": pipelines.OWN_PLANES_ONLY,
          "planes (pipelines.PLANES, the default before quadrics)": pipelines.PLANES,
          "one scale, every point off the guard": pipelines.ONE_PLANE_EVERY_POINT,
          "fixed 0.02, one scale, every point": {"noise_guard_factor": 0.0, **pipelines.ONE_PLANE_EVERY_POINT},
          "paper (every point)": pipelines.PAPER_PROJECTION}
# Looked at while choosing the factor 3 (among 1.5, 2, 3), the three scales (among 1, 2, 3 and 5 of
# 10 to 30) and the two sigmas (among 0, 2, 3): the bunny and the box, 30 000 samples, noise 0.05,
# 0.1, 0.3 and 0.5. The plate and noise 0.2 were looked at once, to reject a single larger k and to
# check the chosen setting, without changing it after; 5 000 and 300 000 samples were held out.
TUNING = {(mesh, 30000, noise) for mesh in ("bunny", "box") for noise in (0.05, 0.1, 0.3, 0.5)}
# The quadrics (least squares over the chosen plane; off both plane and quadric by two sigmas, each over its
# degrees of freedom; the guard on the quadric's residual, its fixed part 0.002) were chosen among robust
# reweighting, model selection by residual and a quadric at 10 neighbours only, looking at the tuning clouds
# and, at 30 000 samples, the plate, the cow and the airplane; the bone and 5 000 and 300 000 samples were
# held out.
QUADRICS_SEEN = TUNING | {(mesh, 30000, noise) for mesh in ("plate", "cow", "airplane") for noise in NOISES}
# The second look at thin parts (pco::detail::kSheet…) was chosen with a numpy model on the plate at noise 0.05,
# 0.1, 0.2 and 0.5, the box at 0.05 and 0.1, the bunny at 0.05 and 0.5, the cow at 0.05 and the airplane at 0.5
# (30 000 samples: all among QUADRICS_SEEN); the bone and the plate at 5 000 and 300 000 samples were held out.
# The check against the neighbours' surfaces (pco::detail::kNeighbourSurface…) was chosen with a numpy model on the
# airplane, bunny, box, bone and cow at noise 0.5 (30 000 samples) and the bunny at 0.05, after one look at every
# configuration (3 sigmas against none); its voters (at least as smooth as the point) on two scanner scans
# (facade medium 1 and fine 1); its largest offset (20 sigmas) on the bunny, box, cow, airplane and bone at noise 0.1
# and 0.5 (30 000 samples) and on SCANS.
# The plane guard (pco::PlaneParams::plane_guard_factor) was chosen with a throwaway numpy model on the clouds of
# seed 11 (every configuration but 300 000 samples; factors 3, 4, 5, 7, 10, 20, 40), after a look at the plate's edge
# samples at noise 0.05 (seeds 11 and 12) that a quadric moved 4–11 σ off; a look at thin parts' creases (two planes
# per neighbourhood) was tried first and left (it kept attached outliers on the bunny at noise 0.5).
# Seed 12 (--fresh-seed) was never looked at while choosing, but for that look at the plate's edge at noise 0.05.


def configurations():
    for mesh in ("bunny", "box", "plate"):
        for noise in NOISES:
            yield mesh, 30000, noise
    for mesh in ("cow", "airplane", "bone"):
        for noise in (0.05, 0.2, 0.5):
            yield mesh, 30000, noise
    for mesh in ("bunny", "box", "plate"):
        for n in (5000, 300000):
            for noise in (0.1, 0.3):
                yield mesh, n, noise


NEIGHBOURS_SEEN = {(mesh, n, noise) for mesh, n, noise in configurations()}
FRESH_SEEN = {("plate", 30000, 0.05)}  # of seed 12, looked at before the plane guard (its edge samples)


def near_sharp_edge(true_points, size, within):
    d = np.sort(np.minimum(np.abs(true_points), np.abs(size - true_points)), axis=1)
    return np.hypot(d[:, 0], d[:, 1]) < within


def speed(n: int = 1_000_000) -> list[str]:
    rng = np.random.default_rng(1)
    points = rng.normal(size=(n, 3))
    points /= np.linalg.norm(points, axis=1, keepdims=True)
    points *= 1 + 0.001 * rng.normal(size=(n, 1))
    lines = ["| setting | two-stage filter (s) | projection filter (s) |", "|---|---|---|"]
    for name in ("one scale, every point off the guard", "planes (pipelines.PLANES, the default before quadrics)",
                 "no second look at thin parts (pipelines.OWN_PLANES_ONLY, the default before it)",
                 "own fits only (pipelines.OWN_FITS_ONLY, the default before the neighbours' surfaces)",
                 "the quadric's guard alone (pipelines.QUADRIC_GUARD_ONLY, the default before the plane guard)",
                 "default"):
        params = GUARDS[name]
        cells = []
        for filter_name in ("meshing_remove_point_cloud_outliers_two_stage", "apply_coord_point_cloud_plane_projection"):
            times = []
            for _ in range(2):
                ms = pymeshlab.MeshSet()
                ms.add_mesh(pymeshlab.Mesh(vertex_matrix=points))
                start = time.perf_counter()
                getattr(ms, filter_name)(**params)
                times.append(time.perf_counter() - start)
            cells.append(f"{min(times):.2f}")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
        print(lines[-1], file=sys.stderr, flush=True)
    return lines + ["", *search_floor(points)]


def search_floor(points: np.ndarray) -> list[str]:
    """What the planes' neighbour searches alone cost: pco_core_bench's bare kNN pass over the Morton-ordered
    points (floor_sorted) at 10 and 30 neighbours, against the core's projection at its defaults (best of 2 each)."""
    threads = str(len(os.sched_getaffinity(0)))
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "sphere.f64"
        np.ascontiguousarray(points, dtype="<f8").tofile(path)
        seconds = {}
        for label, k, what in (("10 neighbours, the search alone", 10, "floor_sorted"),
                               ("30 neighbours, the search alone", 30, "floor_sorted"),
                               ("the core's projection (planes on 10, 20 and 30)", 10, "projection")):
            runs = [json.loads(subprocess.run([str(CORE_BENCH), str(path), str(k), threads, what],
                                              capture_output=True, text=True, check=True).stdout)["seconds"]
                    for _ in range(2)]
            seconds[label] = min(runs)
    return ["The same points in the C++ core, without pymeshlab (`build/plugin/benchmarks/core/pco_core_bench`, "
            f"{threads} threads, best of 2; the index built in each):", "", "| pass | seconds |", "|---|---|",
            *(f"| {label} | {value:.2f} |" for label, value in seconds.items())]


# Scanner-benchmark scans the second look's angle and footprint bounds were chosen on (pco::detail::kSheet…), and
# those looked at once before the footprint bound; the others were held out.
SCANS_SEEN = {("facade", "medium", 1), ("facade", "fine", 1), ("facade", "fine", 6), ("facade", "medium", 4),
              ("street", "fine", 2), ("facade", "coarse", 2), ("street", "medium", 3)}
SCANS = sorted(SCANS_SEEN) + [("facade", "fine", 8), ("facade", "medium", 9), ("facade", "coarse", 7),
                              ("facade", "fine", 9), ("street", "fine", 7), ("street", "coarse", 9),
                              ("objects", "fine", 8), ("airborne", "fine", 8)]


# The neighbours' check's voters (pco::detail::kNeighbourSurface…) were chosen on facade medium 1 and fine 1, its
# largest offset (kNeighbourSurfaceMaxSigmas) on all of SCANS; NEIGHBOURS_FRESH_SCANS (seeds 10-12) were held out.
NEIGHBOURS_SCANS_SEEN = set(SCANS)
NEIGHBOURS_FRESH_SCANS = [("facade", "fine", 10), ("facade", "medium", 11), ("facade", "coarse", 12),
                          ("street", "fine", 11), ("street", "medium", 12), ("objects", "medium", 10),
                          ("airborne", "medium", 11)]


LOOKS = {"thin_parts": ("moved by the second look", {"thin_parts": False}),
         "neighbour_surfaces": ("moved by the neighbours' check", {"neighbour_surfaces": False}),
         "plane_guard": ("placed otherwise with the plane guard", pipelines.QUADRIC_GUARD_ONLY)}
"""Stage 2's rules whose effect on scans second_look_on_scans measures: the points it changes, and the setting
without it."""


def second_look_on_scans(rule: str = "thin_parts", seen: set = SCANS_SEEN, scans: list = SCANS) -> list[str]:
    """What one of stage 2's rules (LOOKS: the second look at thin parts, the check against the neighbours' surfaces,
    the plane guard) changes on simulated scans (benchmarks/scanner_scenes.py): the two-stage filter with and without
    it, outliers left in place; distances to the true surface in the range noise σ, with it against without."""
    import scanner_scenes as ss

    changed, without = LOOKS[rule]
    lines = [f"| scan | held out | points | {changed} | of them surface points | surface points "
             "farther by > 1 σ | closer by > 1 σ |", "|---|---|---|---|---|---|---|"]
    for scene, setting, seed in scans:
        scan = ss.scan(scene, ss.SETTINGS[setting], seed)
        placed = []
        for params in (without, {}):
            ms = pymeshlab.MeshSet()
            ms.add_mesh(pymeshlab.Mesh(vertex_matrix=scan.points))
            ms.meshing_remove_point_cloud_outliers_two_stage(delete_outliers=False, **params)
            placed.append(ms.current_mesh().vertex_matrix())
        moved = np.flatnonzero(np.any(placed[0] != placed[1], axis=1))
        surface = moved[scan.objects[moved] >= 0]
        vertices, faces = ss.truth_mesh(scene, seed)
        cfg = ss.SETTINGS[setting]
        sigma = cfg.noise_m + cfg.noise_per_m * np.linalg.norm(scan.points[surface] - scan.viewpoint, axis=1)
        before, after = (ss.distance_to_mesh(p[surface], vertices, faces) / sigma for p in placed)
        lines.append(f"| {scene} {setting} {seed} | {'no' if (scene, setting, seed) in seen else 'yes'} | "
                     f"{len(scan.points)} | {len(moved)} | {len(surface)} | {int((after - before > 1).sum())} | "
                     f"{int((before - after > 1).sum())} |")
        print(lines[-1], file=sys.stderr, flush=True)
    return lines


def plate_faces(true_points, inliers, size):
    """The inliers sampled on the plate's top and bottom faces, away from its rims (two spacings of
    the plate's width)."""
    inside = inliers & np.all((true_points[:, :2] > 0.05) & (true_points[:, :2] < size[:2] - 0.05), axis=1)
    return inside & np.isclose(true_points[:, 2], size[2]), inside & np.isclose(true_points[:, 2], 0.0)


def thickness_of(points, faces, size) -> float:
    """Mean height of the top face's samples minus the bottom face's, over the true thickness."""
    top, bottom = faces
    return float((points[top, 2].mean() - points[bottom, 2].mean()) / size[2])


def quality_rows(seed: int, guards: dict, fresh: bool) -> list[str]:
    """The table of distances, one row per configuration and setting of ``guards``, on clouds of ``seed`` (held out
    everywhere when ``fresh``)."""
    meshes = {**source_meshes(), "plate": lc.plate_mesh(), **pymeshlab_samples("cow.obj", "airplane.obj", "bone.ply")}
    lines = ["| mesh | samples | noise (spacings) | held out | guard | guard value | attached outliers median | "
             "inliers p90 | edge inliers mean | plate thickness |", "|---|---|---|---|---|---|---|---|---|---|"]
    for mesh, n, noise in configurations():
        v, f = (np.asarray(a) for a in meshes[mesh])
        spec = lc.CloudSpec(n_surface=n, noise_sigma=noise, seed=seed)
        points, labels, true_points = lc.labelled_cloud(v, f, spec)
        tri = v[f]
        h = np.sqrt(0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1).sum() / n)
        sigma = noise * h
        keep = ~ref.select_outliers(points, 50)["selected"]  # what stage 1 keeps (no station: sampled by area)
        kept, kept_labels, kept_true = points[keep], labels[keep], true_points[keep]
        attached, inliers = kept_labels == lc.NON_ISOLATED, kept_labels == lc.INLIER
        edge = inliers & near_sharp_edge(kept_true, v.max(axis=0), 2 * h) if mesh in ("box", "plate") else None
        before = distance_to_surface(kept, v, f) / sigma
        faces = plate_faces(kept_true, inliers, v.max(axis=0)) if mesh == "plate" else None
        for guard, params in guards.items():
            ms = pymeshlab.MeshSet()
            ms.add_mesh(pymeshlab.Mesh(vertex_matrix=kept))
            result = ms.apply_coord_point_cloud_plane_projection(**params)
            after = distance_to_surface(ms.current_mesh().vertex_matrix(), v, f) / sigma
            edge_cell = f"{before[edge].mean():.2f} → {after[edge].mean():.2f}" if edge is not None else "–"
            thickness = (f"{thickness_of(kept, faces, v.max(axis=0)):.2f} → "
                         f"{thickness_of(ms.current_mesh().vertex_matrix(), faces, v.max(axis=0)):.2f}"
                         if faces is not None else "–")
            defaults = ("default", "the quadric's guard alone (pipelines.QUADRIC_GUARD_ONLY, the default before the "
                        "plane guard)")
            seen = FRESH_SEEN if fresh else QUADRICS_SEEN | NEIGHBOURS_SEEN if guard in defaults else TUNING
            lines.append(f"| {mesh} | {n} | {noise:g} | {'no' if (mesh, n, noise) in seen else 'yes'} | {guard} | "
                         f"{result['surface_variation_guard']:.3f} | {np.median(before[attached]):.2f} → "
                         f"{np.median(after[attached]):.2f} | {np.percentile(before[inliers], 90):.2f} → "
                         f"{np.percentile(after[inliers], 90):.2f} | {edge_cell} | {thickness} |")
            print(lines[-1], file=sys.stderr, flush=True)
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--fresh-seed", type=int, help="only the default and the one before it, on clouds of this "
                        "seed (never looked at while choosing; the plate at 5 000 samples left out), into the "
                        "section 'stage2 fresh seed'")
    parser.add_argument("--neighbours-on-scans", action="store_true", help="only what the check against the "
                        "neighbours' surfaces moves on the simulated scans, into the section 'stage2 neighbours on "
                        "scans'")
    parser.add_argument("--plane-guard-on-scans", action="store_true", help="only what the plane guard changes on "
                        "the simulated scans, into the section 'stage2 plane guard on scans'")
    parser.add_argument("--speed", action="store_true", help="only the time of both filters at 1 M points, into "
                        "the section 'stage2 speed'")
    args = parser.parse_args()
    load()
    if args.speed:
        lines = ["Time of the filter call through pymeshlab, 1 M points of a noisy unit sphere (best of 2):", "",
                 *speed()]
        replace_section(HERE / "RESULTS.md", "stage2 speed", "\n".join(lines),
                        "Regenerate with `.venv/bin/python benchmarks/stage2.py --speed` on an idle machine.")
        return
    if args.neighbours_on_scans:
        lines = second_look_on_scans("neighbour_surfaces", NEIGHBOURS_SCANS_SEEN, SCANS + NEIGHBOURS_FRESH_SCANS)
        replace_section(HERE / "RESULTS.md", "stage2 neighbours on scans", "\n".join(lines),
                        "Regenerate with `.venv/bin/python benchmarks/stage2.py --neighbours-on-scans`.")
        return
    if args.plane_guard_on_scans:
        lines = second_look_on_scans("plane_guard", set(), SCANS + NEIGHBOURS_FRESH_SCANS)
        replace_section(HERE / "RESULTS.md", "stage2 plane guard on scans", "\n".join(lines),
                        "Regenerate with `.venv/bin/python benchmarks/stage2.py --plane-guard-on-scans`.")
        return
    if args.fresh_seed is not None:
        name = "the quadric's guard alone (pipelines.QUADRIC_GUARD_ONLY, the default before the plane guard)"
        lines = quality_rows(args.fresh_seed, {"default": {}, name: GUARDS[name]}, fresh=True)
        replace_section(HERE / "RESULTS.md", "stage2 fresh seed", "\n".join(lines),
                        f"Regenerate with `.venv/bin/python benchmarks/stage2.py --fresh-seed {args.fresh_seed}`.")
        return
    lines = quality_rows(11, GUARDS, fresh=False)
    lines += ["", "The second look at thin parts on simulated scans (the airborne one from its first position):", "",
              *second_look_on_scans()]
    replace_section(HERE / "RESULTS.md", "stage2", "\n".join(lines),
                    "Regenerate with `.venv/bin/python benchmarks/stage2.py`.")


if __name__ == "__main__":
    main()

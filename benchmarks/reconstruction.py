# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
"""Does the reconstruction keep the whole surface, and only the surface? Screened Poisson and ball
pivoting meshes from the raw cloud, from a PCL-SOR-cleaned cloud and from ours, with each trim,
against the true surface, in noise sigmas σ.

    .venv/bin/python benchmarks/reconstruction.py [--tuning]

Clouds (30 000 surface samples, σ = 0.1 spacing, the benchmark's outliers): the bunny and the box
with sampling density falling ×1, ×10 and ×30 along x, an open scan (the bunny's upper half only:
one side seen), a thin plate (2.3 spacings thick) and pymeshlab's airplane (thin wings and tail).
Accuracy: mesh → truth p99 and max (100 000 samples of the mesh); completeness: truth → mesh p99 and
the share of the true surface (the seen part, for the open scan) within 3 σ of the mesh. Trims: none;
the 5 % lowest Poisson density (the old default); and the support gap (vertices farther than g local
spacings from the cleaned cloud, pipelines.support_gap). Our cleaned cloud is reconstructed with the
normals oriented along each sheet (the default) and, for Poisson, with MeshLab's orientation alone
("ours, MeshLab's orientation"). The floor: each method, as in the pipeline, through the inliers'
noise-free positions, what a mesh through samples that far apart misses anyway. --tuning runs the
tuning clouds only, with several g and several Poisson screening weights (pointweight). Rewrites the
reconstruction section of benchmarks/RESULTS.md and benchmarks/reconstruction.png.

Scans (benchmarks/scanner_scenes.py, one station each: a street, a facade and objects without ground):
distances in the range noise σ at each point's range (2–60 mm); completeness over the scan's own
surface returns, which are noisy (about 99.7 % lie within 3 σ of a perfect mesh). Poisson on the
raw, PCL-SOR-cleaned and our cleaned scan at the depth of pipelines.poisson_depth, and on ours at
⌈log2 √N⌉ (the rule before); ball pivoting on ours. The depth rule was chosen on the street scan;
the facade and the objects were held out.
"""
from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

import numpy as np
import pymeshlab

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
warnings.filterwarnings("ignore", message="the MeshLab plugin")
import anchors  # noqa: E402
import labelled_clouds as lc  # noqa: E402
from results import replace_section  # noqa: E402
from scores import distance_to_surface, pymeshlab_samples, source_meshes, surface_sample  # noqa: E402

from pymeshlab_ext import pipelines  # noqa: E402

N_SURFACE = 30000
TUNING = ("box ×1", "box ×10", "bunny ×1")
TUNING_GAPS = (1.5, 2.0, 3.0, 4.0, 6.0)
TUNING_POINT_WEIGHTS = (4.0, 10.0, 20.0, 40.0, 80.0)  # MeshLab's default 4
CHOSEN_GAP = 4.0  # the default of pipelines.reconstruct_pipeline
PICTURED = ("box ×30", "thin plate", "airplane")  # held out
MESHLAB_ORIENTATION = "ours, MeshLab's orientation"
NOISE_FREE = "noise-free inliers (floor)"
INPUTS = {"poisson": ("raw", "PCL SOR", "ours", MESHLAB_ORIENTATION, NOISE_FREE), "ball_pivoting": ("ours", NOISE_FREE)}
"""The clouds each method reconstructs."""
SCANS = {"street, coarse, seed 4": ("street", "coarse", 4), "facade, coarse, seed 5": ("facade", "coarse", 5),
         "objects, medium, seed 6": ("objects", "medium", 6)}
"""Scans of benchmarks/scanner_scenes.py, one station each."""
SCAN_TUNING = ("street, coarse, seed 4",)
"""Looked at while choosing pipelines.poisson_depth (depths 8, 11 and 13 tried)."""
OLD_DEPTH = "ours, depth ⌈log2 √N⌉"
PICTURED_SCAN = "facade, coarse, seed 5"


def clouds() -> dict:
    """name -> (vertices, faces, spec, seen), ``seen(true_points)`` the mask of the true surface the
    scan sees (None: all of it)."""
    meshes = source_meshes()
    out = {}
    for name in ("bunny", "box"):
        for ratio in (1, 10, 30):
            out[f"{name} ×{ratio}"] = (*meshes[name], lc.CloudSpec(n_surface=N_SURFACE, density_ratio=float(ratio),
                                                                   seed=3000 + ratio), None)
    v, f = meshes["bunny"]
    middle = 0.5 * (v[:, 1].min() + v[:, 1].max())
    out["bunny open (upper half seen)"] = (v, f, lc.CloudSpec(n_surface=N_SURFACE, seed=3100),
                                           lambda p: p[:, 1] > middle)
    out["thin plate"] = (*lc.plate_mesh(), lc.CloudSpec(n_surface=N_SURFACE, seed=3200), None)
    out["airplane"] = (*pymeshlab_samples("airplane.obj")["airplane"], lc.CloudSpec(n_surface=N_SURFACE, seed=3300),
                       None)
    return out


def noise_sigma(vertices, faces, spec) -> float:
    tri = np.asarray(vertices)[np.asarray(faces)]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1).sum()
    return spec.noise_sigma * np.sqrt(area / spec.n_surface)


def make_cloud(vertices, faces, spec, seen):
    """The cloud, the noise-free positions of its inliers and every point's label."""
    points, labels, true_points = lc.labelled_cloud(vertices, faces, spec)
    if seen is not None:  # unseen surface points were never scanned; outliers stay
        on_surface = ~np.isnan(true_points[:, 0])
        keep = ~on_surface
        keep[on_surface] = seen(true_points[on_surface])
        points, labels, true_points = points[keep], labels[keep], true_points[keep]
    return points, true_points[labels == lc.INLIER], labels


def surface_mesh(points: np.ndarray, method: str, orient_sheets: bool = True, depth=None,
                 point_weight: float = pipelines.POISSON_POINT_WEIGHT) -> pymeshlab.MeshSet:
    """The reconstruction steps of reconstruct_pipeline, without cleaning and without a trim (and
    Poisson at ``depth``, if given): the surface is the current mesh."""
    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(vertex_matrix=points))
    skip = {s.label for s in pipelines.clean_pipeline().steps}
    steps = [s for s in pipelines.reconstruct_pipeline(method, max_gap=0, orient_sheets=orient_sheets,
                                                       point_weight=point_weight).steps
             if s.label not in skip and s.when is None]
    surface = pipelines.Pipeline("surface only", steps)
    if depth is not None:
        surface = surface.with_params(pipelines.POISSON, depth=depth)
    surface.run(ms)
    return ms


def trimmed(ms: pymeshlab.MeshSet, cloud: np.ndarray, trim) -> tuple[np.ndarray, np.ndarray]:
    """The surface's (the current mesh's) vertices and faces after a trim: None, ("density", q) or
    ("gap", g) against ``cloud``."""
    mesh = ms.current_mesh()
    vertices, faces = mesh.vertex_matrix(), mesh.face_matrix()
    if trim is None:
        return vertices, faces
    if trim[0] == "density":
        quality = mesh.vertex_scalar_array()
        remove = quality < np.quantile(quality, trim[1])
    else:
        remove = pipelines.supported_gap(cloud, vertices, faces, trim[1], pipelines.MIN_PIECE_POINTS) > trim[1]
    keep_face = ~remove[faces].any(axis=1)
    return vertices, faces[keep_face]


def measures(vertices, faces, truth_v, truth_f, truth_sample, sigma, distance=distance_to_surface) -> dict:
    """Distances in noise σ: a number, or a function of the points (a scan's σ grows with range)."""
    if len(faces) == 0:
        return {"out_p99": np.inf, "out_max": np.inf, "back_p99": np.inf, "within_3": 0.0}
    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(vertex_matrix=vertices, face_matrix=faces))
    ms.generate_sampling_montecarlo(samplenum=100000)
    on_mesh = np.vstack([ms.current_mesh().vertex_matrix(), vertices[np.unique(faces)]])
    scale = sigma if callable(sigma) else (lambda points: sigma)
    out = distance(on_mesh, truth_v, truth_f) / scale(on_mesh)
    back = distance(truth_sample, vertices, faces) / scale(truth_sample)
    return {"out_p99": float(np.percentile(out, 99)), "out_max": float(out.max()),
            "back_p99": float(np.percentile(back, 99)), "within_3": float(np.mean(back <= 3.0))}


def detached_left(labels) -> int:
    """How many detached outliers (sparse points and clusters) a cloud with these labels holds."""
    return int(np.count_nonzero((labels == lc.SPARSE) | (labels == lc.CLUSTER)))


def run(names, gaps, methods=("poisson", "ball_pivoting"), pictured=None,
        point_weight: float = pipelines.POISSON_POINT_WEIGHT, only=None, left=None) -> list[dict]:
    """The table's rows; ``pictured`` (if given) receives, for the PICTURED clouds, the Poisson
    vertices of our cleaned cloud and which of them the default trim removes, and ``left`` (if given), per
    cloud, how many detached outliers there were and how many PCL SOR's and our cleaned clouds keep.
    Poisson at the screening weight ``point_weight``; only the inputs named in ``only`` (None: all of
    INPUTS)."""
    pictured = {} if pictured is None else pictured
    left = {} if left is None else left
    rows = []
    for name, (v, f, spec, seen) in clouds().items():
        if name not in names:
            continue
        v, f = np.asarray(v, float), np.asarray(f, np.int32)
        sigma = noise_sigma(v, f, spec)
        points, exact, labels = make_cloud(v, f, spec, seen)
        truth = surface_sample(v, f, 100000, seed=spec.seed + 1)
        if seen is not None:
            truth = truth[seen(truth)]
        ours = pymeshlab.MeshSet()
        ours.add_mesh(pymeshlab.Mesh(vertex_matrix=points))
        ours.current_mesh().add_vertex_custom_scalar_attribute(labels.astype(float), "truth_label")
        pipelines.clean_pipeline().run(ours)
        removed, _ = anchors.pcl_sor(points)
        cleaned = ours.current_mesh().vertex_matrix()
        cleaned_labels = ours.current_mesh().vertex_custom_scalar_attribute_array("truth_label").astype(int)
        left[name] = {"there": detached_left(labels), "PCL SOR": detached_left(labels[~removed]),
                      "ours": detached_left(cleaned_labels)}
        inputs = {"raw": points, "PCL SOR": points[~removed], "ours": cleaned, MESHLAB_ORIENTATION: cleaned,
                  NOISE_FREE: exact}
        for method in methods:
            for label, cloud in inputs.items():
                if label not in INPUTS[method] or (only and label not in only):
                    continue
                ms = surface_mesh(cloud, method, orient_sheets=label != MESHLAB_ORIENTATION, point_weight=point_weight)
                if label == "ours" and method == "poisson" and name in PICTURED:
                    pictured[name] = (ms.current_mesh().vertex_matrix().copy(),
                                      pipelines.supported_gap(cloud, ms.current_mesh().vertex_matrix(),
                                                              ms.current_mesh().face_matrix(), CHOSEN_GAP,
                                                              pipelines.MIN_PIECE_POINTS) > CHOSEN_GAP)
                trims = [None] + ([("density", 0.05)] if method == "poisson" else []) + [("gap", g) for g in gaps]
                for trim in trims:
                    row = {"cloud": name, "held_out": name not in TUNING, "method": method, "input": label,
                           "pointweight": point_weight,
                           "trim": "none" if trim is None else f"{trim[0]} {trim[1]:g}",
                           **measures(*trimmed(ms, cloud, trim), v, f, truth, sigma)}
                    rows.append(row)
                    print(" | ".join(f"{row[k]:.2f}" if isinstance(row[k], float) else str(row[k])
                                     for k in row), file=sys.stderr, flush=True)
    return rows


def default_depth(points: np.ndarray) -> int:
    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(vertex_matrix=points))
    return pipelines.poisson_depth(ms)


def run_scans(pictured) -> list[dict]:
    """Rows for the SCANS: distances in the scan's range noise σ at each point's range; completeness
    over the scan's own surface returns (noisy: about 99.7 % lie within 3 σ of a perfect mesh)."""
    import scanner_scenes as ss

    rows = []
    for name, (scene, setting_name, seed) in SCANS.items():
        scan = ss.scan(scene, ss.SETTINGS[setting_name], seed)
        truth_v, truth_f = ss.truth_mesh(scene, seed)
        setting = ss.SETTINGS[setting_name]
        sigma = lambda q: setting.noise_m + setting.noise_per_m * np.linalg.norm(q - scan.viewpoint, axis=1)  # noqa: E731
        returns = scan.points[scan.labels == ss.SURFACE]
        ours = pymeshlab.MeshSet()
        ours.add_mesh(pymeshlab.Mesh(vertex_matrix=scan.points))
        pipelines.clean_pipeline().run(ours)
        cleaned = ours.current_mesh().vertex_matrix()
        removed, _ = anchors.pcl_sor(scan.points)
        old_depth = int(min(11, max(6, np.ceil(np.log2(np.sqrt(len(cleaned)))))))
        runs = [("poisson", "raw", scan.points, None), ("poisson", "PCL SOR", scan.points[~removed], None),
                ("poisson", "ours", cleaned, None), ("poisson", OLD_DEPTH, cleaned, old_depth),
                ("ball_pivoting", "ours", cleaned, None)]
        for method, label, cloud, depth in runs:
            ms = surface_mesh(cloud, method, depth=depth)
            if name == PICTURED_SCAN and method == "poisson" and label == "ours":
                vertices = ms.current_mesh().vertex_matrix().copy()
                pictured[name] = (vertices, pipelines.supported_gap(
                    cloud, vertices, ms.current_mesh().face_matrix(), CHOSEN_GAP, pipelines.MIN_PIECE_POINTS) > CHOSEN_GAP)
            used = depth if depth is not None else default_depth(cloud) if method == "poisson" else "–"
            for trim in (None, ("gap", CHOSEN_GAP)):
                row = {"cloud": name, "held_out": name not in SCAN_TUNING, "method": method, "input": label,
                       "depth": used, "trim": "none" if trim is None else f"{trim[0]} {trim[1]:g}",
                       **measures(*trimmed(ms, cloud, trim), truth_v, truth_f, returns, sigma, ss.distance_to_mesh)}
                rows.append(row)
                print(" | ".join(str(row[k]) for k in row), file=sys.stderr, flush=True)
    return rows


def table(rows, kind: str = "cloud") -> str:
    """The rows as a Markdown table; scans (``kind`` "scan") also give Poisson's depth."""
    scans = kind == "scan"
    sample = "returns" if scans else "truth"
    lines = [f"| {kind} | held out | method | input | {'depth | ' if scans else ''}trim | mesh → truth p99 | max | "
             f"{sample} → mesh p99 | {sample} within 3 σ |", "|---" * (10 if scans else 9) + "|"]
    for r in rows:
        lines.append(f"| {r['cloud']} | {'yes' if r['held_out'] else 'no'} | {r['method']} | {r['input']} | "
                     + (f"{r['depth']} | " if scans else "") + f"{r['trim']} | {r['out_p99']:.1f} | {r['out_max']:.1f} | "
                     f"{r['back_p99']:.1f} | {100 * r['within_3']:.1f} % |")
    return "\n".join(lines)


def left_table(left: dict) -> str:
    """Per cloud: the detached outliers there were, and how many PCL SOR's and our cleaned clouds keep."""
    lines = ["| cloud | detached outliers | PCL SOR keeps | ours keeps |", "|---|---|---|---|"]
    lines += [f"| {name} | {r['there']} | {r['PCL SOR']} | {r['ours']} |" for name, r in left.items()]
    return "\n".join(lines)


def picture(pictured: dict) -> None:
    """Screened Poisson's vertices from our cleaned clouds: kept grey, removed by the trim red."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = (len(pictured) + 1) // 2
    fig, axes = plt.subplots(rows, 2, figsize=(12, 5.5 * rows))
    for ax in np.ravel(axes)[len(pictured):]:
        ax.set_axis_off()
    for ax, (name, (vertices, removed)) in zip(np.ravel(axes), pictured.items()):
        a, b = np.argsort(np.ptp(vertices, axis=0))[::-1][:2]
        ax.scatter(vertices[~removed, a], vertices[~removed, b], s=0.1, c="0.6", linewidths=0, rasterized=True)
        ax.scatter(vertices[removed, a], vertices[removed, b], s=0.5, c="red", linewidths=0, rasterized=True)
        ax.set_title(f"{name}: {removed.sum()} of {len(removed)} Poisson vertices trimmed", fontsize=9)
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])
    fig.tight_layout()
    fig.savefig(HERE / "reconstruction.png", dpi=80)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tuning", action="store_true", help="the tuning clouds, several gaps, no report")
    args = parser.parse_args()
    if args.tuning:
        run(TUNING, TUNING_GAPS)
        for weight in TUNING_POINT_WEIGHTS:
            if weight != pipelines.POISSON_POINT_WEIGHT:
                run(TUNING, (CHOSEN_GAP,), methods=("poisson",), point_weight=weight, only=("ours", NOISE_FREE))
        return
    pictured, left = {}, {}
    rows = run([name for name in clouds()], (CHOSEN_GAP,), pictured=pictured, left=left)
    scan_rows = run_scans(pictured)
    picture(pictured)
    body = (f"{__doc__.split(chr(10) + chr(10))[2]}\n\nTuning clouds (looked at while choosing the gap "
            f"{CHOSEN_GAP:g} among {', '.join(f'{g:g}' for g in TUNING_GAPS)} and Poisson's screening weight "
            f"{pipelines.POISSON_POINT_WEIGHT:g} among {', '.join(f'{w:g}' for w in TUNING_POINT_WEIGHTS)}): "
            f"{', '.join(TUNING)}; the others were held out. Distances in σ.\n\n" + table(rows)
            + "\n\nThe detached outliers (sparse points and clusters) that each cleaned cloud keeps: where they "
            "gather, Poisson grows surface.\n\n" + left_table(left)
            + f"\n\n### Scans\n\n{__doc__.split(chr(10) + chr(10))[3]}\n\n" + table(scan_rows, "scan"))
    replace_section(HERE / "RESULTS.md", "reconstruction", body,
                    "Regenerate with `.venv/bin/python benchmarks/reconstruction.py`.")


if __name__ == "__main__":
    main()

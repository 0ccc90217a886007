# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
"""Cleaning quality on labelled clouds: ours against PCL, Open3D and MeshLab's Select Outliers.

    .venv/bin/python benchmarks/quality.py      (about 10 minutes on 2 cores)

Rewrites the quality section of benchmarks/RESULTS.md and the figure benchmarks/quality.png.
Needs the benchmark extras: pip install -r benchmarks/requirements.txt, and Debian's pcl-tools.
"""
from __future__ import annotations

import itertools
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import anchors  # noqa: E402
import labelled_clouds as lc  # noqa: E402
from results import replace_section  # noqa: E402
from scores import reconstruction_measures, removal_scores, source_meshes, surface_sample, distance_to_surface  # noqa: E402

from pymeshlab_ext import pipelines, reference as ref  # noqa: E402

DENSITY_RATIOS = (1, 10, 30)
N_SURFACE = 30000


def clouds():
    """(name, ratio, points, labels, true_points, vertices, faces) for every benchmark cloud."""
    for name, (v, f) in source_meshes().items():
        for ratio in DENSITY_RATIOS:
            spec = lc.CloudSpec(n_surface=N_SURFACE, density_ratio=float(ratio), seed=1000 + ratio)
            points, labels, true_points = lc.labelled_cloud(v, f, spec)
            yield name, ratio, points, labels, true_points, v, f


def diagonal(points):
    return float(np.linalg.norm(np.ptp(points, axis=0)))


# Settings users reach for: the libraries' tutorials and defaults. The radius filters have no
# scale-free default; their radius is a share of the cloud's bounding-box diagonal.
DOCUMENTED = {
    "ours": {},
    "pcl_sor": {"mean_k": 50, "std_dev_mul": 1.0},                 # PCL tutorial
    "pcl_ror": {"radius_diag": 0.01, "min_pts": 2},                 # PCL tutorial's min_pts
    "open3d_sor": {"nb_neighbors": 20, "std_ratio": 2.0},           # Open3D tutorial
    "open3d_ror": {"radius_diag": 0.01, "nb_points": 16},           # Open3D tutorial's nb_points
    "meshlab_loop": {"knearest": 32, "propthreshold": 0.8},         # MeshLab's dialog defaults
}
GRIDS = {
    "pcl_sor": {"mean_k": [10, 20, 30, 50, 80], "std_dev_mul": [0.5, 1.0, 1.5, 2.0, 3.0]},
    "pcl_ror": {"radius_diag": [0.005, 0.01, 0.02, 0.04], "min_pts": [2, 4, 8, 16, 32]},
    "open3d_sor": {"nb_neighbors": [10, 20, 30, 50, 80], "std_ratio": [0.5, 1.0, 1.5, 2.0, 3.0]},
    "open3d_ror": {"radius_diag": [0.005, 0.01, 0.02, 0.04], "nb_points": [2, 4, 8, 16, 32]},
    "meshlab_loop": {"knearest": [16, 32, 64], "propthreshold": [0.3, 0.5, 0.7, 0.8, 0.9]},
}
VARIANTS = {  # ours, read differently
    "ours, paper literal (Point, δ = 0.1, no components)": {"density_scale": "Point", "prob_threshold": 0.1,
                                                            "min_component_size": 0},
    "ours, Point scale, automatic δ, no components": {"density_scale": "Point", "min_component_size": 0},
    "ours, density score only (no components)": {"min_component_size": 0},
}


def run(method, points, params):
    params = dict(params)
    if "radius_diag" in params:
        params["radius"] = params.pop("radius_diag") * diagonal(points)
    return anchors.METHODS[method](points, **params)


def label(params):
    return ", ".join(f"{k} {v}" for k, v in params.items()) or "defaults"


def main() -> None:
    data = list(clouds())
    lines = []
    f1 = {}  # (method row, cloud) -> F1, for the figure

    def evaluate(row, method, params):
        scores = []
        for name, ratio, points, labels, *_ in data:
            removed, _ = run(method, points, params)
            s = removal_scores(removed, labels)
            f1[row, (name, ratio)] = s["f1"]
            scores.append(s)
        return scores

    print("grid search ...", file=sys.stderr)
    best = {}
    for method, grid in GRIDS.items():
        settings = [dict(zip(grid, values)) for values in itertools.product(*grid.values())]
        mean_f1 = []
        for params in settings:
            mean_f1.append(np.mean([removal_scores(run(method, p, params)[0], lab)["f1"]
                                    for _, _, p, lab, *_ in data]))
        best[method] = settings[int(np.argmax(mean_f1))]

    rows = [(f"{m} (documented: {label(p)})", m, p) for m, p in DOCUMENTED.items()]
    rows += [(f"{m} (grid-tuned: {label(best[m])})", m, best[m]) for m in GRIDS]
    rows += [(name, "ours", params) for name, params in VARIANTS.items()]

    header = " | ".join(f"{n} ×{r}" for n, r, *_ in data)
    lines += ["### F1 of removing sparse + cluster outliers, per cloud", "",
              f"| method | {header} | mean | inlier loss (max) |", "|---" * (len(data) + 3) + "|"]
    for row, method, params in rows:
        scores = evaluate(row, method, params)
        cells = " | ".join(f"{s['f1']:.3f}" for s in scores)
        lines.append(f"| {row} | {cells} | {np.mean([s['f1'] for s in scores]):.3f} | "
                     f"{max(s['inlier_loss'] for s in scores):.2%} |")

    lines += ["", "### Recall per outlier type and inlier loss, averaged over the clouds", "",
              "| method | precision | recall | sparse recall | cluster recall | non-isolated removed | inlier loss |",
              "|---|---|---|---|---|---|---|"]
    for row, method, params in rows[: len(DOCUMENTED) + len(GRIDS)]:
        scores = [removal_scores(run(method, p, params)[0], lab) for _, _, p, lab, *_ in data]
        mean = {k: np.mean([s[k] for s in scores]) for k in scores[0]}
        lines.append(f"| {row} | {mean['precision']:.3f} | {mean['recall']:.3f} | {mean['recall_sparse']:.3f} | "
                     f"{mean['recall_cluster']:.3f} | {mean['removed_non_isolated']:.3f} | {mean['inlier_loss']:.2%} |")

    lines += ["", "### The scanner position: none in clouds sampled by area", "",
              "Spread of log(nearest gap / range) from the best-fitting station (a station is used at 5 % or "
              "less, with ranges varying at least ×2; pymeshlab_ext.reference.estimate_viewpoint, which the "
              "filter matches):", "", "| cloud | station estimated | spread | range ratio |", "|---|---|---|---|"]
    for name, ratio, points, *_ in data:
        estimate = ref.estimate_viewpoint(points)
        lines.append(f"| {name} ×{ratio} | {'yes' if estimate['found'] else 'no'} | {100 * estimate['spread']:.1f} % | "
                     f"{estimate['range_ratio']:.2f} |")

    lines += stage2_and_pipeline(data, best)
    figure(data, f1, rows)
    replace_section(HERE / "RESULTS.md", "quality", "\n".join(lines),
                    "Regenerate with `.venv/bin/python benchmarks/quality.py` (figure: `benchmarks/quality.png`).")


def stage2_and_pipeline(data, best):
    import pymeshlab

    lines = ["", "### Stage 2 on what stage 1 kept: distances to the true surface, in noise σ", "",
             "| cloud | stage 2 | non-isolated median before → after | inlier 90th pct before → after | "
             "edge inliers mean before → after |", "|---|---|---|---|---|"]
    table1 = ["", "### Table 1 of the paper, for our clouds (two-stage filter at its defaults)", "",
              "| cloud | N | after stage 1 | after stage 2 | time (s) | P_c (% removed) |", "|---|---|---|---|---|---|"]
    table2 = ["", "### Table 2 of the paper: the cleaned cloud against the true surface (lengths in h)", "",
              "| cloud | method | accuracy (90 %) | completeness (≤ 2 h) | Chamfer |", "|---|---|---|---|---|"]
    for name, ratio, points, labels, true_points, v, f in data:
        h = np.sqrt(lc_area(v, f) / N_SURFACE)
        sigma = lc.CloudSpec().noise_sigma * h
        keep = ~ref.select_outliers(points, 50)["selected"]  # what stage 1 keeps (no station: sampled by area)
        kept, kept_labels, kept_true = points[keep], labels[keep], true_points[keep]
        before = distance_to_surface(kept, v, f)
        edge = (kept_labels == lc.INLIER) & near_sharp_edge(kept_true, v, f, 2 * h) if name == "box" else None
        for guard_name, params in (("paper (every point, k = 10)", pipelines.PAPER_PROJECTION), ("default", {})):
            after = distance_to_surface(ref.project_to_local_planes(kept, 10, **params), v, f)
            ni, inl = kept_labels == lc.NON_ISOLATED, kept_labels == lc.INLIER
            edge_cell = (f"{before[edge].mean() / sigma:.2f} → {after[edge].mean() / sigma:.2f}"
                         if edge is not None else "–")
            lines.append(f"| {name} ×{ratio} | {guard_name} | {np.median(before[ni]) / sigma:.2f} → "
                         f"{np.median(after[ni]) / sigma:.2f} | {np.percentile(before[inl], 90) / sigma:.2f} → "
                         f"{np.percentile(after[inl], 90) / sigma:.2f} | {edge_cell} |")

        ms = pymeshlab.MeshSet()
        ms.add_mesh(pymeshlab.Mesh(vertex_matrix=points))
        start = time.perf_counter()
        result = ms.meshing_remove_point_cloud_outliers_two_stage()
        seconds = time.perf_counter() - start
        table1.append(f"| {name} ×{ratio} | {result['input_vertex_number']} | {result['stage1_vertex_number']} | "
                      f"{result['stage2_vertex_number']} | {seconds:.3f} | {result['removed_percentage']:.2f} |")
        truth = surface_sample(v, f, 200000, seed=ratio)
        outputs = {"raw input": points, "ours (two-stage, defaults)": ms.current_mesh().vertex_matrix()}
        for method in ("pcl_sor", "open3d_sor", "meshlab_loop"):
            removed, _ = run(method, points, DOCUMENTED[method])
            outputs[f"{method} (documented)"] = points[~removed]
        removed, _ = run("pcl_sor", points, best["pcl_sor"])
        outputs["pcl_sor (grid-tuned)"] = points[~removed]
        for method, output in outputs.items():
            m = reconstruction_measures(output, v, f, truth, 2 * h)
            table2.append(f"| {name} ×{ratio} | {method} | {m['accuracy'] / h:.3f} | {m['completeness']:.3f} | "
                          f"{m['chamfer'] / h:.3f} |")
    return lines + table1 + table2


def lc_area(v, f):
    tri = np.asarray(v)[np.asarray(f)]
    return 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1).sum()


def near_sharp_edge(true_points, v, f, within):
    """Box samples within ``within`` of one of its 12 edges (the box spans [0, size])."""
    size = np.asarray(v).max(axis=0)
    d = np.sort(np.minimum(np.abs(true_points), np.abs(size - true_points)), axis=1)
    return np.hypot(d[:, 0], d[:, 1]) < within


def figure(data, f1, rows):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5))
    for ax, mesh in zip(axes[:2], ("bunny", "box")):
        for row, _, _ in rows[: len(DOCUMENTED)]:
            ax.plot(DENSITY_RATIOS, [f1[row, (mesh, r)] for r in DENSITY_RATIOS], marker="o", label=row)
        ax.set_xscale("log")
        ax.set_xticks(DENSITY_RATIOS, [str(r) for r in DENSITY_RATIOS])
        ax.set_xlabel("density ratio across the model")
        ax.set_ylabel("F1 (sparse + cluster outliers)")
        ax.set_ylim(0, 1.02)
        ax.set_title(f"{mesh}, documented settings")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, loc="lower left")
    name, ratio, points, labels, *_ = data[0]
    pro, _ = ref.local_density(points, 50)
    delta = ref.automatic_threshold(pro)
    bins = np.linspace(0, 1, 101)
    for lab, colour in ((lc.INLIER, "tab:blue"), (lc.SPARSE, "tab:red"), (lc.CLUSTER, "tab:orange"),
                        (lc.NON_ISOLATED, "tab:green")):
        axes[2].hist(pro[labels == lab], bins=bins, color=colour, alpha=0.6, label=lc.LABEL_NAMES[lab], log=True)
    axes[2].axvline(delta, color="k", linestyle="--", label=f"automatic δ = {delta:.3f}")
    axes[2].set_xlabel("pro = 1 − LD (Neighborhood scale, k = 50)")
    axes[2].set_title(f"{name} ×{ratio}: pro per label")
    axes[2].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(HERE / "quality.png", dpi=110)


if __name__ == "__main__":
    main()

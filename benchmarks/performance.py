# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
"""Speed and memory on large clouds: ours against the kNN floor, PCL, Open3D and MeshLab's LoOP.

    .venv/bin/python benchmarks/performance.py [--sizes 100000 1000000 ...] [--k 50]

Each run is a fresh process (benchmarks/perf_worker.py), so its peak resident memory is its own.
Rewrites the performance section of benchmarks/RESULTS.md and benchmarks/performance.png.
Clouds: the bunny's surface sampled with scanner noise plus 3 % uniform outliers in its box.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import labelled_clouds as lc  # noqa: E402
from results import replace_section  # noqa: E402
from scores import source_meshes  # noqa: E402

METHODS = ("ours", "core", "floor", "floor_sorted", "pcl_sor", "open3d_sor", "meshlab_loop")
DESCRIPTIONS = {
    "ours": "our two-stage filter through pymeshlab (both stages, deletion included)",
    "core": "our core alone (pco::removeOutliersTwoStage)",
    "floor": "bare nanoflann kNN pass, points in the order given",
    "floor_sorted": "bare nanoflann kNN pass through pco::KnnIndex (Morton-ordered points)",
    "pcl_sor": "PCL 1.13 StatisticalOutlierRemoval (pcl_outlier_removal; its own timing, single thread)",
    "open3d_sor": "Open3D 0.20 remove_statistical_outlier",
    "meshlab_loop": "MeshLab's Select Outliers (LoOP) through pymeshlab",
}
TIMEOUT_SECONDS = 1800


def make_cloud(n: int, path: Path) -> None:
    v, f = source_meshes()["bunny"]
    n_surface = int(n / 1.03)
    spec = lc.CloudSpec(n_surface=n_surface, seed=n)
    rng = np.random.default_rng(n)
    surface, normals, area = lc._sample_triangles(np.asarray(v, float), np.asarray(f), n_surface, rng, 1.0)
    surface += rng.normal(0, spec.noise_sigma * np.sqrt(area / n_surface), (n_surface, 1)) * normals
    lo, hi = surface.min(axis=0), surface.max(axis=0)
    outliers = rng.uniform(lo - 0.1 * (hi - lo), hi + 0.1 * (hi - lo), (n - n_surface, 3))
    points = np.concatenate([surface, outliers])
    points[rng.permutation(n)].tofile(path)  # shuffled, as a merged scan would be


def run(method: str, path: Path, k: int) -> dict | None:
    try:
        out = subprocess.run([sys.executable, "-W", "ignore", str(HERE / "perf_worker.py"), method, str(path), str(k)],
                             capture_output=True, text=True, timeout=TIMEOUT_SECONDS)
    except subprocess.TimeoutExpired:
        return {"timeout": True}
    if out.returncode != 0:
        print(f"{method} failed: {out.stderr[-2000:]}", file=sys.stderr)
        return None
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--sizes", type=int, nargs="+", default=[100_000, 1_000_000, 5_000_000, 10_000_000, 20_000_000])
    parser.add_argument("--k", type=int, default=50)
    parser.add_argument("--skip", nargs="*", default=[], help="method:size pairs not to run, e.g. meshlab_loop:20000000")
    args = parser.parse_args()
    results: dict[tuple[str, int], dict] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for n in args.sizes:
            path = Path(tmp, f"cloud_{n}.f64")
            make_cloud(n, path)
            for method in METHODS:
                if f"{method}:{n}" in args.skip:
                    results[method, n] = {"skipped": True}
                    continue
                print(f"{n} {method} ...", file=sys.stderr, flush=True)
                results[method, n] = run(method, path, args.k)
            path.unlink()
    write_report(results, args.sizes, args.k, " ".join([".venv/bin/python", "benchmarks/performance.py", *sys.argv[1:]]))


def cell(result, key="seconds"):
    if result is None:
        return "failed"
    if result.get("skipped"):
        return "not run"
    if result.get("timeout"):
        return f"> {TIMEOUT_SECONDS} s"
    return f"{result[key]:.2f}"


def write_report(results, sizes, k, command: str) -> None:
    lines = [f"All methods k = {k}, all cores (PCL is single-threaded). Seconds of filtering (loading excluded).", ""]
    lines += ["| method | " + " | ".join(f"{n:,}" for n in sizes) + " |", "|---" * (len(sizes) + 1) + "|"]
    for method in METHODS:
        lines.append(f"| {method}: {DESCRIPTIONS[method]} | " +
                     " | ".join(cell(results.get((method, n))) for n in sizes) + " |")

    def ratio(a, b, n):
        ra, rb = results.get((a, n)), results.get((b, n))
        if not ra or not rb or any(r.get("timeout") or r.get("skipped") for r in (ra, rb)) or not np.isfinite(rb["seconds"]):
            return "–"
        return f"{ra['seconds'] / rb['seconds']:.2f}"

    lines += ["", "### Ratios (lower is better for ours)", "",
              "| ratio | " + " | ".join(f"{n:,}" for n in sizes) + " |", "|---" * (len(sizes) + 1) + "|"]
    for a, b in (("ours", "floor"), ("ours", "floor_sorted"), ("core", "floor_sorted"), ("ours", "pcl_sor"),
                 ("ours", "open3d_sor"), ("ours", "meshlab_loop")):
        lines.append(f"| {a} ÷ {b} | " + " | ".join(ratio(a, b, n) for n in sizes) + " |")

    lines += ["", "### Memory of the filtering itself, bytes per point", "",
              "Peak resident memory during the filter minus the resident memory just before it (the process's",
              "peak is reset after loading, through /proc/self/clear_refs). For PCL, which is a separate",
              "process, the whole process's peak, loading included.", "",
              "| method | " + " | ".join(f"{n:,}" for n in sizes) + " |", "|---" * (len(sizes) + 1) + "|"]
    for method in METHODS:
        row = []
        for n in sizes:
            r = results.get((method, n))
            if not r or r.get("timeout") or r.get("skipped"):
                row.append("–")
            else:
                extra = r["peak_rss_kb"] - r.get("rss_before_kb", 0)
                row.append(f"{extra * 1024 / n:.0f}")
        lines.append(f"| {method} | " + " | ".join(row) + " |")
    lines += ["", "![time against N](performance.png)"]
    figure(results, sizes)
    replace_section(HERE / "RESULTS.md", "performance", "\n".join(lines),
                    f"Regenerate with `{command}`.")


def figure(results, sizes) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 5))
    for method in METHODS:
        points = [(n, results[method, n]["seconds"]) for n in sizes
                  if results.get((method, n)) and not results[method, n].get("timeout")
                  and not results[method, n].get("skipped")
                  and np.isfinite(results[method, n]["seconds"])]
        if points:
            ax.loglog(*zip(*points), marker="o", label=method)
    ns = np.array(sizes, dtype=float)
    ref = results.get(("floor_sorted", sizes[0]))
    if ref and not ref.get("timeout"):
        ax.loglog(ns, ref["seconds"] * ns * np.log(ns) / (ns[0] * np.log(ns[0])), "k:", label="N log N")
    ax.set_xlabel("points")
    ax.set_ylabel("seconds")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(HERE / "performance.png", dpi=110)


if __name__ == "__main__":
    main()

# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
"""Does cleaning help reconstruction? Screened Poisson meshes from the raw cloud, from our cleaned
cloud and from a PCL-SOR-cleaned cloud, measured against the true surface with MeshLab's
Hausdorff distance (both directions).

    .venv/bin/python benchmarks/reconstruction.py

Rewrites the reconstruction section of benchmarks/RESULTS.md.
"""
from __future__ import annotations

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
from scores import source_meshes  # noqa: E402

from pymeshlab_ext import pipelines  # noqa: E402

DENSITY_RATIOS = (1, 10)
N_SURFACE = 30000


def reconstruct(points: np.ndarray) -> pymeshlab.MeshSet:
    """normals, Screened Poisson and the density trim of reconstruct_pipeline, without its cleaning."""
    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(vertex_matrix=points))
    steps = [s for s in pipelines.reconstruct_pipeline().steps if s.label not in
             {st.label for st in pipelines.clean_pipeline().steps}]
    pipelines.Pipeline("reconstruct only", steps).run(ms)
    return ms


def hausdorff(ms: pymeshlab.MeshSet, sampled: int, target: int, samples: int) -> dict:
    diagonal = ms.mesh(target).bounding_box().diagonal()
    return ms.get_hausdorff_distance(sampledmesh=sampled, targetmesh=target, samplevert=False, sampleface=True,
                                     samplenum=samples, maxdist=pymeshlab.PureValue(diagonal))


def main() -> None:
    lines = ["Distances between the Screened Poisson mesh and the true surface, in mean sample spacings h",
             "(mesh → truth: how far the reconstruction strays, e.g. blobs grown around outliers;",
             "truth → mesh: how well it covers the surface). 100 000 samples each way.", "",
             "| cloud | input to Poisson | points | mesh → truth mean | mesh → truth max | truth → mesh mean | "
             "truth → mesh max |", "|---|---|---|---|---|---|---|"]
    for name, (v, f) in source_meshes().items():
        for ratio in DENSITY_RATIOS:
            points, _, _ = lc.labelled_cloud(v, f, lc.CloudSpec(n_surface=N_SURFACE, density_ratio=float(ratio),
                                                                seed=2000 + ratio))
            area = 0.5 * np.linalg.norm(np.cross(v[f][:, 1] - v[f][:, 0], v[f][:, 2] - v[f][:, 0]), axis=1).sum()
            h = np.sqrt(area / N_SURFACE)
            ours = pymeshlab.MeshSet()
            ours.add_mesh(pymeshlab.Mesh(vertex_matrix=points))
            pipelines.clean_pipeline().run(ours)
            removed, _ = anchors.pcl_sor(points)
            inputs = {"raw": points, "ours (clean pipeline)": ours.current_mesh().vertex_matrix(),
                      "PCL SOR (50, 1.0)": points[~removed]}
            for label, cloud in inputs.items():
                ms = reconstruct(cloud)
                ms.add_mesh(pymeshlab.Mesh(vertex_matrix=np.asarray(v, float), face_matrix=np.asarray(f, np.int32)))
                mesh, truth = ms.mesh_number() - 2, ms.mesh_number() - 1
                out = hausdorff(ms, mesh, truth, 100000)
                back = hausdorff(ms, truth, mesh, 100000)
                lines.append(f"| {name} ×{ratio} | {label} | {len(cloud)} | {out['mean'] / h:.3f} | "
                             f"{out['max'] / h:.2f} | {back['mean'] / h:.3f} | {back['max'] / h:.2f} |")
                print(lines[-1], file=sys.stderr)
    replace_section(HERE / "RESULTS.md", "reconstruction", "\n".join(lines),
                    "Regenerate with `.venv/bin/python benchmarks/reconstruction.py`.")


if __name__ == "__main__":
    main()

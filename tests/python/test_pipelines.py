# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
import numpy as np
import pymeshlab
import pytest

from pymeshlab_ext import pipelines

from conftest import load_sample, mesh_set


def test_clean_pipeline_reports_each_step_and_equals_the_two_stage_filter(plugin):
    _, points, _ = load_sample("box_noisy")
    doubled = np.vstack([points, points[:500]])
    ms = mesh_set(doubled)
    steps = pipelines.clean_point_cloud(ms)
    assert [s.filter for s in steps] == ["meshing_remove_duplicate_vertices", plugin.SELECT_BY_DENSITY,
                                         "meshing_remove_selected_vertices", plugin.PLANE_PROJECTION,
                                         "meshing_remove_unreferenced_vertices"]
    assert steps[0].vertices_before - steps[0].vertices_after == 500
    assert steps[-1].skipped  # a point cloud has no faces: unreferenced-vertex removal would empty it
    one_filter = mesh_set(points)
    one_filter.meshing_remove_point_cloud_outliers_two_stage()
    np.testing.assert_allclose(ms.current_mesh().vertex_matrix(), one_filter.current_mesh().vertex_matrix(),
                               atol=1e-12)


def test_parameters_are_overridable_by_filter_name(plugin):
    pipeline = pipelines.clean_pipeline().with_params(plugin.SELECT_BY_DENSITY, k_neighbors=30)
    assert pipeline.steps[1].params["k_neighbors"] == 30
    assert pipelines.clean_pipeline().steps[1].params["k_neighbors"] == 50
    with pytest.raises(ValueError, match="no step"):
        pipeline.with_params("generate_surface_reconstruction_ball_pivoting", ballradius=1)


def test_user_defined_pipeline(plugin):
    custom = pipelines.Pipeline("mine", [
        pipelines.Step(plugin.SELECT_BY_DENSITY, {"k_neighbors": 20}),
        pipelines.Step("meshing_remove_selected_vertices"),
    ])
    _, points, labels = load_sample("bunny_noisy")
    ms = mesh_set(points)
    pipelines.tag_original_indices(ms)
    custom.run(ms)
    kept = pipelines.original_indices(ms)
    assert (labels[kept] == 1).mean() < 0.015  # most sparse outliers go (3 % of the input were)


@pytest.mark.parametrize("method", ["poisson", "ball_pivoting"])
def test_reconstruct_makes_a_mesh(plugin, method):
    _, points, _ = load_sample("box_noisy")
    ms = mesh_set(points)
    steps = pipelines.reconstruct_pipeline(method).run(ms)
    mesh = ms.current_mesh()
    assert mesh.face_number() > 1000
    if method == "poisson":
        assert steps[-2].params["maxq"] > steps[-2].params["minq"]
        assert steps[-1].vertices_after < steps[-1].vertices_before  # low-density vertices went
    # The mesh hugs the box; ball pivoting may bridge to a stray the cleaning kept (it prefers keeping).
    vertices = mesh.vertex_matrix()
    inside = np.all((vertices > -0.05) & (vertices < np.array([1, 0.6, 0.4]) + 0.05), axis=1)
    assert inside.mean() >= (1.0 if method == "poisson" else 0.99)


def test_filter_script_round_trip(plugin, tmp_path):
    _, points, _ = load_sample("box_noisy")
    ms = mesh_set(points)
    pipelines.clean_pipeline(k_neighbors=40).run(ms)
    script = pipelines.save_filter_script(ms, tmp_path / "clean.mlx")
    text = script.read_text()
    assert "Select Outliers by Local Density" in text and "Project Points onto Local Fitting Planes" in text
    replay = mesh_set(points)
    pipelines.apply_filter_script(replay, script)
    np.testing.assert_allclose(replay.current_mesh().vertex_matrix(), ms.current_mesh().vertex_matrix(), atol=1e-12)
    with pytest.raises(FileExistsError):
        pipelines.save_filter_script(ms, script)


def test_bad_arguments_are_rejected_before_pymeshlab(plugin):
    with pytest.raises(ValueError, match="density_scale"):
        pipelines.clean_pipeline(density_scale="Nope")
    with pytest.raises(ValueError, match="method"):
        pipelines.reconstruct_pipeline("marching")
    with pytest.raises(ValueError, match="no vertices"):
        pipelines.clean_pipeline().run(pymeshlab.MeshSet())


def test_outputs_get_the_permissions_of_the_umask(plugin, tmp_path):
    import os

    ms = mesh_set(load_sample("box_noisy")[1])
    old = os.umask(0o022)
    try:
        target = pipelines.save_atomically(ms, tmp_path / "shared.ply")
    finally:
        os.umask(old)
    assert target.stat().st_mode & 0o777 == 0o644


def test_save_atomically_refuses_to_overwrite(plugin, tmp_path):
    ms = mesh_set(np.random.rand(50, 3))
    target = pipelines.save_atomically(ms, tmp_path / "out.ply")
    before = target.read_bytes()
    with pytest.raises(FileExistsError):
        pipelines.save_atomically(ms, target)
    assert target.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["out.ply"]  # no temporary left behind

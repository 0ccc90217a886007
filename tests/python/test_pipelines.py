# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
import numpy as np
import pymeshlab
import pytest

from pymeshlab_ext import pipelines

from conftest import load_sample, mesh_set


def test_clean_pipeline_reports_each_step_and_equals_the_filters_step_by_step(plugin):
    """One filter call for both stages gives what stage 1, deletion and stage 2 give as three filters."""
    _, points, _ = load_sample("box_noisy")
    doubled = np.vstack([points, points[:500]])
    ms = mesh_set(doubled)
    steps = pipelines.clean_point_cloud(ms)
    assert [s.filter for s in steps] == ["meshing_remove_duplicate_vertices", plugin.TWO_STAGE,
                                         "meshing_remove_selected_vertices", "meshing_remove_unreferenced_vertices"]
    assert steps[0].vertices_before - steps[0].vertices_after == 500
    assert steps[1].vertices_after == steps[1].vertices_before  # outliers only selected ...
    assert steps[2].vertices_before - steps[2].vertices_after == steps[1].result["outlier_number"] > 0  # ... then deleted
    assert steps[-1].skipped  # a point cloud has no faces: unreferenced-vertex removal would empty it
    step_by_step = mesh_set(points)
    step_by_step.compute_selection_point_cloud_outliers_by_density()
    step_by_step.meshing_remove_selected_vertices()
    step_by_step.apply_coord_point_cloud_plane_projection()
    np.testing.assert_allclose(ms.current_mesh().vertex_matrix(), step_by_step.current_mesh().vertex_matrix(),
                               atol=1e-12)


def test_two_stage_filter_can_leave_the_outliers_selected(plugin):
    """delete_outliers=False: the outliers stay where they were, selected, with their reasons; the
    others move as when the outliers are deleted."""
    _, points, _ = load_sample("box_noisy")
    deleted = mesh_set(points)
    deleted.meshing_remove_point_cloud_outliers_two_stage()
    kept = mesh_set(points)
    result = kept.meshing_remove_point_cloud_outliers_two_stage(delete_outliers=False)
    mesh = kept.current_mesh()
    selected = mesh.vertex_selection_array()
    reasons = mesh.vertex_custom_scalar_attribute_array(pipelines.OUTLIER_REASON)
    assert selected.sum() == result["outlier_number"] == len(points) - deleted.current_mesh().vertex_number()
    np.testing.assert_array_equal(selected, reasons > 0)
    np.testing.assert_array_equal(mesh.vertex_matrix()[selected], points[selected])
    np.testing.assert_allclose(mesh.vertex_matrix()[~selected], deleted.current_mesh().vertex_matrix(), atol=0)


def test_parameters_are_overridable_by_filter_name(plugin):
    pipeline = pipelines.clean_pipeline().with_params(plugin.TWO_STAGE, k_neighbors=30)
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
    assert steps[-2].params == {"condselect": f"{pipelines.SUPPORT} > 4"}
    gaps = mesh.vertex_custom_scalar_attribute_array(pipelines.SUPPORT)
    assert gaps.max() <= 4.0  # what is left lies within 4 local spacings of the cleaned cloud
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
    assert "Remove Outliers: Density then Plane Projection" in text and "Delete Selected Vertices" in text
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
    with pytest.raises(ValueError, match="point_weight"):
        pipelines.reconstruct_pipeline(point_weight=-1.0)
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


def test_support_gap_is_in_local_spacings_whatever_the_density():
    """A vertex between samples scores about the same on a dense and on a sparse grid; one far off
    the patch, or next to a lone stray above it, scores high."""
    for step in (0.01, 0.3):
        g = np.arange(30) * step
        grid = np.array(np.meshgrid(g, g, [0.0])).reshape(3, -1).T
        stray = np.array([[15 * step, 15 * step, 8 * step]])
        cloud = np.vstack([grid, stray])
        between = [10.5 * step, 10.5 * step, 0.0]
        off = [50 * step, 10 * step, 0.0]
        around_stray = [15 * step, 15 * step, 7 * step]
        gaps = pipelines.support_gap(cloud, np.array([between, off, around_stray]))
        assert 1.2 < gaps[0] < 1.6  # 6th nearest 1.58 steps away, interior spacing 1.14 steps
        assert gaps[1] > 10 and gaps[2] > 5  # 21 steps off the edge; 7 steps below the stray


def test_trim_keeps_a_sparse_part_and_cuts_what_closes_an_unseen_side(plugin):
    """A hemisphere sampled 30 times more sparsely on one side: Poisson closes the open side; the
    trim removes that cap and keeps the sparse side."""
    rng = np.random.default_rng(5)
    direction = rng.normal(size=(60000, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    upper = direction[direction[:, 2] > 0]
    sparse_side = upper[:, 0] > 0
    keep = ~sparse_side | (rng.random(len(upper)) < 1 / 30)
    cloud = upper[keep]
    ms = mesh_set(cloud)
    pipelines.reconstruct_pipeline(max_gap=3.0, project=False).run(ms)
    mesh = ms.current_mesh()
    vertices = mesh.vertex_matrix()
    assert vertices[:, 2].min() > -0.2  # the surface closing the open side (down to z = -1) is gone
    # The sparse side is still covered: the true sphere there lies on the mesh.
    truth = rng.normal(size=(20000, 3))
    truth /= np.linalg.norm(truth, axis=1, keepdims=True)
    truth = truth[(truth[:, 0] > 0.2) & (truth[:, 2] > 0.2)]
    assert np.percentile(distances_to(mesh, truth), 99) < 0.05


def distances_to(mesh: pymeshlab.Mesh, points: np.ndarray) -> np.ndarray:
    """Each of ``points``' distance to the surface of ``mesh``."""
    check = mesh_set(mesh.vertex_matrix())
    check.add_mesh(pymeshlab.Mesh(vertex_matrix=mesh.vertex_matrix(), face_matrix=mesh.face_matrix()))
    check.add_mesh(pymeshlab.Mesh(vertex_matrix=points))
    check.compute_scalar_by_distance_from_another_mesh_per_vertex(measuremesh=2, refmesh=1, signeddist=False,
                                                                  maxdist=pymeshlab.PureValue(10.0))
    return check.mesh(2).vertex_scalar_array()


def test_poisson_follows_a_sparse_side_more_closely_than_at_meshlabs_screening_weight(plugin):
    """A cube sampled 10 times more sparsely on one side: at MeshLab's default screening weight (4)
    Poisson rounds that side's edges off between the samples; the pipeline's weight keeps the mesh
    closer to them."""
    rng = np.random.default_rng(7)

    def on_cube(n):
        points = rng.uniform(-1, 1, size=(n, 3))
        points[np.arange(n), rng.integers(0, 3, n)] = rng.choice([-1.0, 1.0], n)
        return points

    cloud = on_cube(30000)
    cloud = cloud[(cloud[:, 0] < 0) | (rng.random(len(cloud)) < 0.1)]
    truth = on_cube(40000)
    truth = truth[truth[:, 0] > 0.1]
    p99 = {}
    for weight in (pipelines.POISSON_POINT_WEIGHT, 4.0):
        ms = mesh_set(cloud)
        pipelines.reconstruct_pipeline(max_gap=0, point_weight=weight, project=False).run(ms)
        p99[weight] = np.percentile(distances_to(ms.current_mesh(), truth), 99)
    assert p99[pipelines.POISSON_POINT_WEIGHT] < 0.9 * p99[4.0]


def test_poisson_depth_follows_the_spacing_not_the_point_count():
    """One octree cell per median spacing along the diagonal: a patch 100 spacings wide gets 7
    (2^7 cells over its 141-spacing diagonal); the same patch with a few points 100 m off (a scan's
    far returns) needs 2^13 cells and gets the highest depth, 12; a handful of points the lowest."""
    g = np.arange(100) * 0.01
    patch = np.array(np.meshgrid(g, g, [0.0])).reshape(3, -1).T
    assert pipelines.poisson_depth(mesh_set(patch)) == 7
    far = np.vstack([patch, np.array([[100.0, 0, 0]]) + np.random.default_rng(0).random((10, 3))])
    assert pipelines.poisson_depth(mesh_set(far)) == pipelines.POISSON_DEPTHS[1] == 12
    assert pipelines.poisson_depth(mesh_set(patch[:5])) == pipelines.POISSON_DEPTHS[0]

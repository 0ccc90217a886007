# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
"""The plugin, run through PyMeshLab, agrees with the NumPy reference.

Both compute in double: probabilities agree to 1e-9 and projected coordinates to 1e-9 of the
cloud's size; the selected sets are identical.
"""
import numpy as np
import pytest

from pymeshlab_ext import pipelines, reference as ref
from pymeshlab_ext.pipelines import DENSITY_SCALE_NAMES

from conftest import (SAMPLE_NAMES, canopy_before_wall, dashed_wire_over_a_plane, ground_with_crowns, load_sample, mesh_set,
                      random_plane_with_strays, scan_with_lone_pairs, scan_with_veil, sphere_with_dense_cap, station_scan,
                      strays_over_plane, wall_through_a_slot)


def random_clouds():
    rng = np.random.default_rng(20)
    cube = rng.random((3000, 3))
    sphere = rng.normal(size=(2500, 3))
    sphere /= np.linalg.norm(sphere, axis=1, keepdims=True)
    doubled = np.vstack([sphere, sphere[:800]])  # exact duplicates: zero distances in Eq 2
    g = np.arange(40) / 40.0
    grid = np.array(np.meshgrid(g, g, [0.0])).reshape(3, -1).T  # equal distances everywhere: ties
    grid = np.vstack([grid, [[0.5, 0.5, 0.3], [0.1, 0.9, -0.4]]])
    # Both faces of a plate thinner than their spacing (0.65 of it), noisy, a few points pushed between them: stage 2's
    # look at a thin part's faces (pco::detail::ontoThinPartFace).
    plate = np.column_stack([rng.random((5000, 2)), np.repeat([0.0, 0.013], 2500) + rng.normal(0, 0.0014, 5000)])
    plate[::97, 2] = 0.0065
    return {"cube": cube, "thin_plate": plate, "sphere_with_duplicates": doubled, "grid_with_ties": grid,
            "ground_with_crowns": ground_with_crowns(), "scan_with_veil": scan_with_veil()[0],
            "strays_over_plane": strays_over_plane(), "sphere_with_dense_cap": sphere_with_dense_cap(),
            "random_plane_with_strays": random_plane_with_strays(), "canopy_before_wall": canopy_before_wall()[0],
            "scan_with_lone_pairs": scan_with_lone_pairs()[0], "wall_through_a_slot": wall_through_a_slot(),
            "wire_ending_by_a_post": dashed_wire_over_a_plane(pole=True)}


CLOUDS = random_clouds()


def cloud(name):
    if name in CLOUDS:
        return CLOUDS[name]
    return load_sample(name)[1]


def plugin_stage1(points, **params):
    ms = mesh_set(points)
    result = ms.compute_selection_point_cloud_outliers_by_density(**params)
    mesh = ms.current_mesh()
    return mesh.vertex_scalar_array(), mesh.vertex_selection_array(), result


# On a grid, many neighbours tie at the k-th distance and which of them a kd-tree returns is
# implementation-defined. The Global and Point scales depend only on the distances, so they agree
# anyway; the Neighborhood scale averages the chosen neighbours' own d̄ and may not (README).
CASES = [(name, scale) for name in [*SAMPLE_NAMES, *CLOUDS] for scale in range(4)
         if not (name == "grid_with_ties" and scale == 0)]


@pytest.mark.parametrize("name, scale", CASES)
def test_stage1_probabilities_and_selection(plugin, name, scale):
    points = cloud(name)
    k = 30 if name == "grid_with_ties" else 50
    pro, selected, result = plugin_stage1(points, k_neighbors=k, density_scale=scale)
    expected = ref.select_outliers(points, k, ref.DENSITY_SCALES[scale])
    threshold = expected["threshold"]
    assert result["prob_threshold"] == pytest.approx(threshold, rel=1e-9)
    np.testing.assert_array_equal(selected, expected["selected"])
    # Quality is pro, and 1 for the detached points pro alone would keep.
    np.testing.assert_allclose(pro, ref.outlier_score(expected["pro"], expected["selected"], threshold), rtol=1e-9,
                               atol=1e-12)
    assert result["outlier_number"] == selected.sum()
    assert result["detached_number"] == expected["detached"].sum()
    assert result["structure_number"] == expected["structure"].sum()
    assert result["among_strays_number"] == (expected["reasons"] == 4).sum()


@pytest.mark.parametrize("name", ["bunny_noisy", "box_noisy", "cube", "scan_with_veil", "canopy_before_wall",
                                  "scan_with_lone_pairs", "wall_through_a_slot"])
def test_viewpoint_veil_points_and_reasons(plugin, name):
    points = cloud(name)
    # A position travels as float32 through pymeshlab, like δ: start from a float32 value.
    viewpoint = (np.zeros(3) if name in ("scan_with_veil", "canopy_before_wall", "scan_with_lone_pairs",
                                         "wall_through_a_slot")
                 else (points.mean(axis=0) + 2 * np.ptp(points, axis=0)).astype(np.float32).astype(np.float64))
    pro, selected, result = plugin_stage1(points, use_viewpoint=True, viewpoint=viewpoint)
    expected = ref.select_outliers(points, 50, viewpoint=viewpoint)
    assert result["angular_step"] == pytest.approx(expected["angular_step"], rel=1e-9)
    np.testing.assert_array_equal(selected, expected["selected"])
    for code, key in ((1, "sparse_number"), (2, "small_group_number"), (3, "veil_number"), (4, "among_strays_number")):
        assert result[key] == (expected["reasons"] == code).sum()
    assert result["structure_number"] == expected["structure"].sum()
    # The samples' sparse outliers are veil points seen from afar; nothing is a veil point through the slot.
    assert expected["veil"].any() == (name not in ("cube", "wall_through_a_slot"))


@pytest.mark.parametrize("name", ["station_scan", "cube", "bunny_noisy", "scan_with_veil"])
def test_estimated_viewpoint_and_its_veil_points(plugin, name):
    points = station_scan()[0] if name == "station_scan" else cloud(name)
    pro, selected, result = plugin_stage1(points)
    estimate = ref.estimate_viewpoint(points)
    assert result["viewpoint_estimated"] == estimate["found"] == (name == "station_scan")
    size = np.linalg.norm(np.ptp(points, axis=0))
    np.testing.assert_allclose(np.asarray(result["estimated_viewpoint"]), estimate["position"], rtol=0, atol=1e-9 * size)
    expected = ref.select_outliers(points, 50, viewpoint=estimate["position"] if estimate["found"] else None)
    np.testing.assert_array_equal(selected, expected["selected"])
    assert (result["veil_number"] > 0) == estimate["found"]


@pytest.mark.parametrize("name", ["bunny_noisy", "cube"])
def test_explicit_threshold_selects_pro_at_or_above_it(plugin, name):
    points = cloud(name)
    pro, selected, result = plugin_stage1(points, prob_threshold=0.7, min_component_size=0)
    # δ travels as float32 through pymeshlab; the plugin applies the value it received.
    assert result["prob_threshold"] == pytest.approx(0.7, abs=1e-7)
    # Every point at or above it, but those on a line (structure_points).
    structure = ref.select_outliers(points, 50, min_component_size=0, prob_threshold=result["prob_threshold"])["structure"]
    np.testing.assert_array_equal(selected, (pro >= result["prob_threshold"]) & ~structure)


def test_small_groups_attach_to_what_the_threshold_keeps(plugin):
    points = cloud("ground_with_crowns")
    for threshold in (0.0, 0.5):  # at 0.5 every ground point is sparse: no crown has a part to attach to
        _, selected, result = plugin_stage1(points, prob_threshold=threshold)
        expected = ref.select_outliers(points, 50, prob_threshold=threshold)
        np.testing.assert_array_equal(selected, expected["selected"])
        assert result["detached_number"] == expected["detached"].sum()


@pytest.mark.parametrize("name", ["bunny_noisy", "box_noisy", "cube", "sphere_with_duplicates", "grid_with_ties",
                                  "thin_plate"])
@pytest.mark.parametrize("variation", [None, 0.05, 1.0])
def test_plane_projection(plugin, name, variation):
    points = cloud(name)
    ms = mesh_set(points)
    if variation is None:
        ms.apply_coord_point_cloud_plane_projection()
        expected = ref.project_to_local_planes(points)
    else:
        ms.apply_coord_point_cloud_plane_projection(k_neighbors=12, max_surface_variation=variation)
        # Float parameters reach the plugin as float32.
        expected = ref.project_to_local_planes(points, 12, float(np.float32(variation)))
    size = np.ptp(points, axis=0).max()
    np.testing.assert_allclose(ms.current_mesh().vertex_matrix(), expected, rtol=0, atol=1e-9 * size)


@pytest.mark.parametrize("name", ["bunny_noisy", "box_noisy", "cube", "sphere_with_duplicates", "grid_with_ties"])
def test_plane_projection_with_planes_alone(plugin, name):
    points = cloud(name)
    ms = mesh_set(points)
    ms.apply_coord_point_cloud_plane_projection(**pipelines.PLANES)
    expected = ref.project_to_local_planes(points, **{**pipelines.PLANES, "max_surface_variation": float(np.float32(0.02))})
    size = np.ptp(points, axis=0).max()
    np.testing.assert_allclose(ms.current_mesh().vertex_matrix(), expected, rtol=0, atol=1e-9 * size)


@pytest.mark.parametrize("name", ["bunny_noisy", "box_noisy", "thin_plate"])
def test_plane_projection_with_the_quadric_guard_alone(plugin, name):
    """Without the plane guard the plugin still matches the reference, and on the box's edges the guard is what
    keeps some points in place."""
    points = cloud(name)
    placed = {}
    for factor in (0.0, 5.0):
        ms = mesh_set(points)
        result = ms.apply_coord_point_cloud_plane_projection(plane_guard_factor=factor)
        placed[factor] = ms.current_mesh().vertex_matrix()
        expected = ref.project_to_local_planes(points, plane_guard_factor=factor)
        size = np.ptp(points, axis=0).max()
        np.testing.assert_allclose(placed[factor], expected, rtol=0, atol=1e-9 * size)
        assert np.isinf(result["plane_variation_guard"]) == (factor == 0.0)
    if name == "box_noisy":
        assert np.any(placed[0.0] != placed[5.0])


def test_two_stage_equals_stage1_then_projection_of_the_survivors(plugin):
    _, points, _ = load_sample("bunny_noisy")
    keep = ~ref.select_outliers(points, 50)["selected"]
    expected = ref.project_to_local_planes(points[keep], 10)
    ms = mesh_set(points)
    result = ms.meshing_remove_point_cloud_outliers_two_stage()
    assert result["input_vertex_number"] == len(points)
    assert result["stage1_vertex_number"] == keep.sum()
    np.testing.assert_allclose(ms.current_mesh().vertex_matrix(), expected, rtol=0, atol=1e-9)


def test_density_scale_names_are_the_plugins(plugin):
    points = cloud("cube")
    for index, name in enumerate(DENSITY_SCALE_NAMES):
        by_index = plugin_stage1(points, density_scale=index)[0]
        by_name = plugin_stage1(points, density_scale=name)[0]
        np.testing.assert_array_equal(by_index, by_name)
    with pytest.raises(Exception):
        plugin_stage1(points, density_scale="surroundings")  # the names are the dialog's, capitalized

# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
"""Degenerate and awkward inputs: a clear error or a correct, documented result."""
import numpy as np
import pymeshlab
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from pymeshlab_ext import reference as ref

from conftest import load_sample, mesh_set

DENSITY = "compute_selection_point_cloud_outliers_by_density"
PROJECT = "apply_coord_point_cloud_plane_projection"
TWO_STAGE = "meshing_remove_point_cloud_outliers_two_stage"


def stage1(points, **params):
    ms = mesh_set(points)
    result = ms.apply_filter(DENSITY, **params)
    return ms.current_mesh().vertex_scalar_array(), ms.current_mesh().vertex_selection_array(), result


def test_georeferenced_offsets_give_the_results_of_the_cloud_at_the_origin(plugin):
    _, points, _ = load_sample("box_noisy")
    points = points * 50.0  # a 50 m box sampled every 35 cm, noise 3.5 cm
    offset = np.array([4.5e5, 5.2e6, 1.2e3])
    pro, selected, _ = stage1(points)
    pro_far, selected_far, _ = stage1(points + offset)
    np.testing.assert_allclose(pro_far, pro, atol=1e-7)
    np.testing.assert_array_equal(selected_far, selected)
    near, far = mesh_set(points), mesh_set(points + offset)
    near.apply_filter(PROJECT)
    far.apply_filter(PROJECT)
    np.testing.assert_allclose(far.current_mesh().vertex_matrix() - offset, near.current_mesh().vertex_matrix(),
                               atol=1e-6)  # a micrometre on coordinates of 5e6 m


def test_one_point_is_an_error_and_two_points_work(plugin):
    with pytest.raises(pymeshlab.PyMeshLabException, match="has 1 vertex;"):
        stage1([[1.0, 2.0, 3.0]])
    pro, selected, _ = stage1([[0, 0, 0], [1, 0, 0]], k_neighbors=1)
    assert pro.shape == (2,) and not selected.any()


def test_all_points_identical(plugin):
    points = np.tile([[3.0, -1.0, 7.0]], (200, 1))
    pro, selected, _ = stage1(points, k_neighbors=20)
    assert (pro == 0).all() and not selected.any()
    ms = mesh_set(points)
    result = ms.apply_filter(TWO_STAGE, k_neighbors=20)
    assert result["stage1_vertex_number"] == 200
    np.testing.assert_array_equal(ms.current_mesh().vertex_matrix(), points)


def assert_matches_reference(quality, selected, expected):
    np.testing.assert_array_equal(selected, expected["selected"])
    np.testing.assert_allclose(quality, ref.outlier_score(expected["pro"], expected["selected"], expected["threshold"]),
                               rtol=1e-9, atol=1e-12)


def test_many_exact_duplicates_match_the_reference(plugin):
    rng = np.random.default_rng(40)
    base = rng.normal(size=(400, 3))
    points = base[rng.integers(0, 400, size=3000)]  # every point repeated about 7 times
    quality, selected, _ = stage1(points, k_neighbors=30)
    assert_matches_reference(quality, selected, ref.select_outliers(points, 30))


@pytest.mark.parametrize("shape", ["collinear", "coplanar"])
def test_degenerate_clouds_project_to_themselves(plugin, shape):
    t = np.linspace(0, 1, 500)
    rng = np.random.default_rng(41)
    if shape == "collinear":
        points = np.c_[t, 2 * t, -t]
    else:
        uv = rng.random((500, 2))
        points = np.c_[uv[:, 0], uv[:, 1], 0.3 * uv[:, 0] - 0.2 * uv[:, 1] + 1]
    ms = mesh_set(points)
    ms.apply_filter(PROJECT)
    np.testing.assert_allclose(ms.current_mesh().vertex_matrix(), points, atol=1e-12)
    stage1(points, k_neighbors=10)  # and stage 1 runs


def test_faces_using_removed_vertices_are_deleted_and_the_mesh_stays_valid(plugin):
    ms = pymeshlab.MeshSet()
    ms.create_sphere(subdiv=4)  # 2562 vertices, 5120 faces
    sphere = ms.current_mesh()
    far = np.array([[5.0, 5.0, 5.0], [5.01, 5.0, 5.0], [5.0, 5.01, 5.0], [5.0, 5.0, 5.01]])
    vertices = np.vstack([sphere.vertex_matrix(), far])
    n = len(sphere.vertex_matrix())
    faces = np.vstack([sphere.face_matrix(), [[n, n + 1, n + 2], [n, n + 2, n + 3]]])
    ms.add_mesh(pymeshlab.Mesh(vertex_matrix=vertices, face_matrix=faces))
    result = ms.apply_filter(TWO_STAGE, k_neighbors=20)
    mesh = ms.current_mesh()
    assert result["deleted_face_number"] == 2
    assert mesh.vertex_number() == n and mesh.face_number() == len(sphere.face_matrix())
    assert mesh.face_matrix().max() < mesh.vertex_number()
    # Recomputed from the faces, as MeshLab does (angle-weighted, not unit length): outward on a sphere.
    normals = mesh.vertex_normal_matrix()
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    positions = mesh.vertex_matrix() / np.linalg.norm(mesh.vertex_matrix(), axis=1, keepdims=True)
    assert np.einsum("ij,ij->i", normals, positions).min() > 0.99


def test_vertex_attributes_stay_with_their_points(plugin):
    _, points, _ = load_sample("box_noisy")
    rng = np.random.default_rng(42)
    colours = np.c_[rng.random((len(points), 3)), np.ones(len(points))]
    normals = rng.normal(size=(len(points), 3))
    tag = np.arange(len(points), dtype=np.float64)
    ms = pymeshlab.MeshSet()
    mesh = pymeshlab.Mesh(vertex_matrix=points, v_color_matrix=colours, v_normals_matrix=normals)
    mesh.add_vertex_custom_scalar_attribute(tag, "original_index")
    ms.add_mesh(mesh)
    ms.apply_filter(TWO_STAGE, project=False)
    out = ms.current_mesh()
    kept = out.vertex_custom_scalar_attribute_array("original_index").astype(int)
    assert 0 < len(kept) < len(points) and len(np.unique(kept)) == len(kept)
    np.testing.assert_array_equal(out.vertex_matrix(), points[kept])
    np.testing.assert_allclose(out.vertex_color_matrix(), colours[kept], atol=1 / 255)
    np.testing.assert_allclose(out.vertex_normal_matrix(), normals[kept], atol=1e-6)


@st.composite
def clouds(draw):
    n = draw(st.integers(12, 300))
    scale = draw(st.sampled_from([1e-6, 1.0, 1e6]))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    points = rng.random((n, 3)) * scale
    duplicates = draw(st.integers(0, n // 2))
    if duplicates:
        points[rng.integers(0, n, duplicates)] = points[rng.integers(0, n, duplicates)]
    if draw(st.booleans()):
        points[:, 2] = 0.0  # planar
    return points


# Twelve planar points on which the plugin once fitted a scanner station (and judged two of them veil
# points) where the reference fitted none: pco::kViewpointMinFitPoints.
FITTED_A_STATION = np.c_[[6.28603938e-07, 7.32371749e-07, 7.51830201e-07, 3.79811422e-07, 4.42055121e-07, 5.14860237e-07,
                          4.59483125e-07, 9.05218011e-08, 1.50676619e-07, 6.67843336e-07, 7.13459483e-07, 8.56292294e-07],
                         [1.14936761e-07, 4.38098422e-07, 5.43289253e-07, 5.20389221e-07, 2.34271221e-07, 3.64664016e-07,
                          1.08122072e-07, 1.04576838e-07, 8.35058568e-07, 5.52682708e-07, 4.38079755e-07, 2.91438496e-07],
                         np.zeros(12)]


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(points=clouds(), k=st.integers(1, 11), scale=st.integers(0, 3))
@example(points=FITTED_A_STATION, k=3, scale=0)
def test_property_plugin_equals_reference(plugin, points, k, scale):
    quality, selected, _ = stage1(points, k_neighbors=k, density_scale=scale)
    # Exact ties are implementation-defined for the Neighborhood scale (README); random points have none.
    assert_matches_reference(quality, selected, ref.select_outliers(points, k, ref.DENSITY_SCALES[scale]))


def test_a_few_points_fit_no_station(plugin):
    # Before pco::kViewpointMinFitPoints the core fitted a station to such clouds of 12 points about once in 20.
    rng = np.random.default_rng(7)
    for _ in range(200):
        points = rng.random((12, 3))
        result = mesh_set(points).apply_filter(DENSITY, k_neighbors=10)
        assert result["viewpoint_estimated"] is False and result["veil_number"] == 0
        assert not ref.estimate_viewpoint(points)["found"]


def test_a_cloud_too_large_for_memory_is_refused_before_anything_changes(plugin, monkeypatch):
    _, points, _ = load_sample("box_noisy")
    ms = mesh_set(points)
    monkeypatch.setenv("PCO_MEMORY_LIMIT_BYTES", str(2 << 20))  # 2 MB for 21 000 points: too little
    for name in (DENSITY, PROJECT, TWO_STAGE):
        with pytest.raises(pymeshlab.PyMeshLabException, match=r"21000 vertices need about \d+ MB of memory"):
            ms.apply_filter(name)
    np.testing.assert_array_equal(ms.current_mesh().vertex_matrix(), points)
    monkeypatch.setenv("PCO_MEMORY_LIMIT_BYTES", str(64 << 20))
    ms.apply_filter(TWO_STAGE)

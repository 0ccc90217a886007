# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
"""Bad parameters and inputs give a PyMeshLabException with a message, and leave the mesh usable."""
import numpy as np
import pymeshlab
import pytest

from conftest import mesh_set

DENSITY = "compute_selection_point_cloud_outliers_by_density"
PROJECT = "apply_coord_point_cloud_plane_projection"
TWO_STAGE = "meshing_remove_point_cloud_outliers_two_stage"


def small_cloud(n=60):
    return np.random.default_rng(30).random((n, 3))


@pytest.mark.parametrize("name, params, message", [
    (DENSITY, {"k_neighbors": 60}, r"k_neighbors must be in \[1, 59\] for 60 points, got 60"),
    (DENSITY, {"k_neighbors": 0}, "k_neighbors must be in"),
    (DENSITY, {"k_neighbors": -5}, "k_neighbors must be in"),
    (DENSITY, {"k_neighbors": 10, "prob_threshold": 1.5}, r"prob_threshold must be in \[0, 1\]"),
    (DENSITY, {"k_neighbors": 10, "prob_threshold": -0.1}, r"prob_threshold must be in \[0, 1\]"),
    (DENSITY, {"k_neighbors": 10, "min_component_size": -1}, "min_component_size must be >= 0"),
    (DENSITY, {"k_neighbors": 10, "use_viewpoint": True, "viewpoint": [np.nan, 0, 0]}, "viewpoint must be finite"),
    (TWO_STAGE, {"k_neighbors": 10, "use_viewpoint": True, "viewpoint": [0, np.inf, 0]}, "viewpoint must be finite"),
    (PROJECT, {"k_neighbors": 2}, r"k_neighbors must be in \[3, 59\]"),
    (PROJECT, {"k_neighbors": 100}, "k_neighbors must be in"),
    (PROJECT, {"max_surface_variation": 0.0}, r"max_surface_variation must be in \(0, 1\]"),
    (TWO_STAGE, {"k_neighbors": 10, "max_surface_variation": 2.0}, "max_surface_variation must be in"),
    (TWO_STAGE, {"k_neighbors": 10, "plane_k_neighbors": 1000}, "plane_k_neighbors"),
])
def test_bad_parameters(plugin, name, params, message):
    points = small_cloud()
    ms = mesh_set(points)
    with pytest.raises(pymeshlab.PyMeshLabException, match=message):
        ms.apply_filter(name, **params)
    np.testing.assert_array_equal(ms.current_mesh().vertex_matrix(), points)  # untouched
    ms.apply_filter(DENSITY, k_neighbors=10)  # and still usable


@pytest.mark.parametrize("name", [DENSITY, PROJECT, TWO_STAGE])
def test_empty_mesh(plugin, name):
    ms = mesh_set(small_cloud())
    ms.set_selection_all()
    ms.meshing_remove_selected_vertices()
    assert ms.current_mesh().vertex_number() == 0
    with pytest.raises(pymeshlab.PyMeshLabException, match="has 0 vertices"):
        ms.apply_filter(name)


def test_non_finite_coordinates_are_reported_with_their_count(plugin):
    points = small_cloud()
    points[4, 2] = np.nan
    points[9, 0] = np.inf
    ms = mesh_set(points)
    with pytest.raises(pymeshlab.PyMeshLabException, match="2 coordinates are NaN or infinite"):
        ms.apply_filter(DENSITY, k_neighbors=10)


@pytest.mark.parametrize("name, needed", [(TWO_STAGE, 2), (PROJECT, 4)])
def test_too_few_vertices_are_counted_in_words(plugin, name, needed):
    ms = mesh_set(np.zeros((1, 3)))
    with pytest.raises(pymeshlab.PyMeshLabException, match=f"The mesh has 1 vertex; .* at least {needed}"):
        ms.apply_filter(name)
    ms = mesh_set(small_cloud(3))
    with pytest.raises(pymeshlab.PyMeshLabException, match="The mesh has 3 vertices; "):
        ms.apply_filter(PROJECT)

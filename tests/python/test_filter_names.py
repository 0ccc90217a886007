# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
"""The filters are registered under PyMeshLab-style names, with the documented parameters."""
import pymeshlab
import pytest

# pymeshlab reports an enum default by its index: 3 is "Surroundings".
EXPECTED_PARAMETERS = {
    "compute_selection_point_cloud_outliers_by_density": {
        "k_neighbors": 50, "prob_threshold": 0.0, "density_scale": 3, "min_component_size": 30},
    "apply_coord_point_cloud_plane_projection": {"k_neighbors": 10, "max_surface_variation": 0.02},
    "meshing_remove_point_cloud_outliers_two_stage": {
        "k_neighbors": 50, "prob_threshold": 0.0, "density_scale": 3, "min_component_size": 30,
        "plane_k_neighbors": 10, "max_surface_variation": 0.02, "project": True},
}


def test_filters_are_listed_beside_meshlabs_own_select_outliers(plugin):
    names = pymeshlab.filter_list()
    for name in plugin.FILTER_NAMES:
        assert name in names
    assert "compute_selection_point_cloud_outliers" in names  # the built-in LoOP filter is untouched
    assert len(set(plugin.FILTER_NAMES)) == 3


@pytest.mark.parametrize("name", sorted(EXPECTED_PARAMETERS))
def test_parameters_and_defaults(plugin, name):
    ms = pymeshlab.MeshSet()
    ms.create_sphere_points()
    values = ms.filter_parameter_values(name)
    assert {key: values[key] for key in EXPECTED_PARAMETERS[name]} == pytest.approx(EXPECTED_PARAMETERS[name])
    assert set(values) == set(EXPECTED_PARAMETERS[name])


def test_filters_are_bound_as_meshset_methods(plugin):
    for name in plugin.FILTER_NAMES:
        assert callable(getattr(pymeshlab.MeshSet, name))

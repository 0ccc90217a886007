# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
"""The filters are registered under PyMeshLab-style names, with the documented parameters."""
from pathlib import Path

import numpy as np
import pymeshlab
import pytest

RANGE_MAP = Path(pymeshlab.__file__).parent / "tests" / "sample_meshes" / "rangemaps" / "face000.ply"

# pymeshlab reports an enum default by its index: 3 is "Surroundings".
EXPECTED_PARAMETERS = {
    "compute_selection_point_cloud_outliers_by_density": {
        "k_neighbors": 50, "prob_threshold": 0.0, "density_scale": 3, "min_component_size": 30,
        "use_viewpoint": False, "estimate_viewpoint": True},
    "apply_coord_point_cloud_plane_projection": {"k_neighbors": 10, "max_surface_variation": 0.002,
                                                 "noise_guard_factor": 3.0, "plane_guard_factor": 5.0,
                                                 "plane_scales": 3, "min_deviation_sigmas": 2.0,
                                                 "fit_quadrics": True, "thin_parts": True,
                                                 "neighbour_surfaces": True},
    "meshing_remove_point_cloud_outliers_two_stage": {
        "k_neighbors": 50, "prob_threshold": 0.0, "density_scale": 3, "min_component_size": 30,
        "use_viewpoint": False, "estimate_viewpoint": True, "plane_k_neighbors": 10, "max_surface_variation": 0.002, "noise_guard_factor": 3.0,
        "plane_guard_factor": 5.0, "plane_scales": 3, "min_deviation_sigmas": 2.0, "fit_quadrics": True, "thin_parts": True,
        "neighbour_surfaces": True, "project": True, "delete_outliers": True},
    "meshing_remove_custom_vertex_attributes": {"attribute_names": ""},
}


def test_filters_are_listed_beside_meshlabs_own_select_outliers(plugin):
    names = pymeshlab.filter_list()
    for name in plugin.FILTER_NAMES:
        assert name in names
    assert "compute_selection_point_cloud_outliers" in names  # the built-in LoOP filter is untouched
    assert len(set(plugin.FILTER_NAMES)) == 4


@pytest.mark.parametrize("name", sorted(EXPECTED_PARAMETERS))
def test_parameters_and_defaults(plugin, name):
    ms = pymeshlab.MeshSet()
    ms.create_sphere_points()
    values = ms.filter_parameter_values(name)
    assert {key: values[key] for key in EXPECTED_PARAMETERS[name]} == pytest.approx(EXPECTED_PARAMETERS[name])
    with_viewpoint = "use_viewpoint" in EXPECTED_PARAMETERS[name]
    assert set(values) == set(EXPECTED_PARAMETERS[name]) | ({"viewpoint"} if with_viewpoint else set())
    if with_viewpoint:  # a mesh without a camera: the origin, unused
        assert list(values["viewpoint"]) == [0, 0, 0]


@pytest.mark.parametrize("name", [n for n in sorted(EXPECTED_PARAMETERS) if "use_viewpoint" in EXPECTED_PARAMETERS[n]])
def test_a_range_map_with_a_camera_uses_it_by_default(plugin, name):
    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(str(RANGE_MAP))
    values = ms.filter_parameter_values(name)
    assert values["use_viewpoint"] is True
    assert values["viewpoint"][2] > 10  # face000's camera stands in front of the face, along z


def test_filters_are_bound_as_meshset_methods(plugin):
    for name in plugin.FILTER_NAMES:
        assert callable(getattr(pymeshlab.MeshSet, name))


def test_custom_attributes_are_removed_by_name_or_all(plugin):
    ms = pymeshlab.MeshSet()
    ms.create_sphere_points()
    mesh = ms.current_mesh()
    for name in ("a", "b", "c"):
        mesh.add_vertex_custom_scalar_attribute(np.arange(mesh.vertex_number(), dtype=float), name)
    assert ms.meshing_remove_custom_vertex_attributes(attribute_names=" b, b ")["removed_number"] == 1
    with pytest.raises(pymeshlab.PyMeshLabException):
        ms.current_mesh().vertex_custom_scalar_attribute_array("b")
    np.testing.assert_array_equal(ms.current_mesh().vertex_custom_scalar_attribute_array("c"),
                                  np.arange(mesh.vertex_number()))
    with pytest.raises(pymeshlab.PyMeshLabException, match="no custom per-vertex attribute named 'b'"):
        ms.meshing_remove_custom_vertex_attributes(attribute_names="b")
    assert ms.meshing_remove_custom_vertex_attributes()["removed_number"] == 2
    with pytest.raises(pymeshlab.PyMeshLabException):
        ms.current_mesh().vertex_custom_scalar_attribute_array("a")

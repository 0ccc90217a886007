# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
"""With default parameters the labelled sample clouds lose their detached outliers, not their surface."""
import numpy as np
import pymeshlab
import pytest

from conftest import SAMPLE_NAMES, SAMPLES, load_sample

INLIER, SPARSE, CLUSTER, NON_ISOLATED = 0, 1, 2, 3


@pytest.mark.parametrize("name", SAMPLE_NAMES)
def test_defaults_remove_sparse_outliers_and_keep_the_surface(plugin, name):
    ms, _, labels = load_sample(name)
    ms.compute_selection_point_cloud_outliers_by_density()
    selected = ms.current_mesh().vertex_selection_array()
    # Precision first (README, "Reading the paper"): sparse outliers whose neighbours are other sparse
    # outliers look like a sparse surface to their density; most of them go as lying among strays (reason 4),
    # without which the box kept more than a tenth.
    assert selected[labels == SPARSE].mean() >= 0.9
    assert selected[labels == INLIER].mean() <= 0.005


@pytest.mark.parametrize("name", SAMPLE_NAMES)
def test_defaults_remove_isolated_clusters(plugin, name):
    ms, _, labels = load_sample(name)
    ms.compute_selection_point_cloud_outliers_by_density()
    # Blobs of 5-30 points whose shape is as flat as what a scanner sees of a small object (surface
    # variation below 0.1, README "Scans") are kept: some clusters stay.
    assert ms.current_mesh().vertex_selection_array()[labels == CLUSTER].mean() >= 0.70


def test_the_literal_reading_cannot_tell_outliers_apart(plugin):
    """Why Point is not the default: pro is squeezed below 1 − 1/e, so the paper's δ (0.0015–0.1)
    selects every point, and sparse outliers sit within a few hundredths of the surface."""
    ms, _, labels = load_sample("bunny_noisy")
    ms.compute_selection_point_cloud_outliers_by_density(density_scale="Point", min_component_size=0,
                                                        prob_threshold=0.1)
    mesh = ms.current_mesh()
    pro = mesh.vertex_scalar_array()
    assert pro.max() <= 1 - np.exp(-1) + 1e-9
    assert mesh.vertex_selection_array().all()
    literal_gap = np.median(pro[labels == SPARSE]) - np.median(pro[labels == INLIER])
    ms.compute_selection_point_cloud_outliers_by_density(min_component_size=0, density_scale="Neighborhood")
    pro = ms.current_mesh().vertex_scalar_array()
    neighborhood_gap = np.median(pro[labels == SPARSE]) - np.median(pro[labels == INLIER])
    assert literal_gap < 0.03 < 0.2 < neighborhood_gap


def test_projection_brings_non_isolated_outliers_back(plugin):
    ms, points, labels = load_sample("box_noisy")
    ms.apply_coord_point_cloud_plane_projection()
    moved = ms.current_mesh().vertex_matrix()

    def distance_to_box(p):  # the box spans [0,1]x[0,0.6]x[0,0.4]
        size = np.array([1.0, 0.6, 0.4])
        inside = np.minimum(p, size - p).min(axis=1)
        outside = np.linalg.norm(np.maximum(np.maximum(-p, p - size), 0), axis=1)
        return np.where(outside > 0, outside, inside)

    pushed = labels == NON_ISOLATED
    assert np.median(distance_to_box(moved[pushed])) < 0.3 * np.median(distance_to_box(points[pushed]))
    # Inliers within their own noise stay (min_deviation_sigmas): the surface gets no rougher.
    inliers = labels == INLIER
    assert np.percentile(distance_to_box(moved[inliers]), 90) <= np.percentile(distance_to_box(points[inliers]), 90)
    assert np.mean(np.any(moved[inliers] != points[inliers], axis=1)) < 0.25


def test_the_sample_scan_gets_its_station_and_loses_its_veils_not_its_surface(plugin):
    """sample_meshes/street_scan.ply, one station at (0, 0, 1.5): the estimate finds it and the veil test
    from there removes mixed pixels and dust that density alone keeps, and no more surface."""
    classes = np.load(SAMPLES / "street_scan.classes.npy")
    surface, mixed, dust = classes == 0, classes == 1, classes == 2
    selected, results = {}, {}
    for estimate in (True, False):
        ms = pymeshlab.MeshSet()
        ms.load_new_mesh(str(SAMPLES / "street_scan.ply"))
        results[estimate] = ms.compute_selection_point_cloud_outliers_by_density(estimate_viewpoint=estimate)
        selected[estimate] = ms.current_mesh().vertex_selection_array()
    assert results[True]["viewpoint_estimated"] and not results[False]["viewpoint_estimated"]
    assert np.linalg.norm(np.subtract(results[True]["estimated_viewpoint"], [0.0, 0.0, 1.5])) < 1.5
    assert selected[True][mixed].mean() >= selected[False][mixed].mean() + 0.1  # 0.62 against 0.45
    assert selected[True][dust].mean() >= 0.9
    assert selected[True][surface].sum() <= selected[False][surface].sum() + 5
    assert selected[True][surface].mean() <= 0.001

# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
import numpy as np
import pymeshlab

from pymeshlab_ext import pipelines
from pymeshlab_ext.orientation import consistent_signs

from conftest import mesh_set

PLATE = np.array([1.0, 0.6, 0.015])  # 2.3 spacings thick at 20 000 samples


def plate_cloud(n=20000, seed=8):
    """Points on a thin box's surface (uniform by area, noise 0.1 spacing) and the outward normal of
    the face each lies on."""
    rng = np.random.default_rng(seed)
    areas = np.array([PLATE[1] * PLATE[2], PLATE[0] * PLATE[2], PLATE[0] * PLATE[1]]).repeat(2)
    face = rng.choice(6, size=n, p=areas / areas.sum())
    axis, high = face // 2, face % 2 == 1
    points = rng.random((n, 3)) * PLATE
    points[np.arange(n), axis] = np.where(high, PLATE[axis], 0.0)
    normals = np.zeros((n, 3))
    normals[np.arange(n), axis] = np.where(high, 1.0, -1.0)
    spacing = np.sqrt(2 * areas.sum() / n)
    return points + normals * rng.normal(0, 0.1 * spacing, (n, 1)), normals


def meshlab_normals(points, k=10):
    ms = mesh_set(points)
    ms.compute_normal_for_point_clouds(k=k, smoothiter=0)
    return ms.current_mesh().vertex_normal_matrix()


def test_both_sheets_of_a_thin_plate_face_outwards():
    """MeshLab's propagation crosses the plate and faces both sheets one way; the sheet-aware one
    turns round the rim."""
    points, truth = plate_cloud()
    normals = meshlab_normals(points)
    sheets = truth[:, 2] != 0
    outward = lambda n: np.mean(np.einsum("ij,ij->i", n, truth)[sheets] > 0)  # noqa: E731
    assert outward(normals) < 0.7 and outward(-normals) < 0.7
    assert outward(normals * consistent_signs(points, normals)[:, None]) > 0.95


def test_each_separate_part_faces_outwards_whatever_the_signs_given():
    rng = np.random.default_rng(3)
    spheres = []
    for centre in ([0, 0, 0], [5, 0, 0], [0, 7, 1]):
        d = rng.normal(size=(3000, 3))
        spheres.append(d / np.linalg.norm(d, axis=1, keepdims=True) + centre)
    points = np.vstack(spheres)
    radial = points - np.repeat([[0, 0, 0], [5, 0, 0], [0, 7, 1]], 3000, axis=0)
    given = radial * rng.choice([-1.0, 1.0], size=(len(points), 1))
    signs = consistent_signs(points, given)
    assert np.all(np.einsum("ij,ij->i", given * signs[:, None], radial) > 0)
    assert set(np.unique(signs)) == {-1.0, 1.0}
    np.testing.assert_array_equal(consistent_signs(points[::-1], given[::-1]), signs[::-1])  # order-free


def test_tiny_clouds_get_signs():
    assert consistent_signs(np.zeros((1, 3)), np.array([[0.0, 0.0, 1.0]])).tolist() == [1.0]
    two = consistent_signs(np.array([[0.0, 0, 0], [1.0, 0, 0]]), np.array([[0.0, 0, 1.0], [0.0, 0, -1.0]]))
    assert two[0] == -two[1]  # made to agree


def test_poisson_keeps_both_sides_of_a_thin_plate(plugin):
    """The reconstruction covers both faces of the plate; with MeshLab's orientation alone the two
    sheets cancel out and most of the plate is missing."""
    points, _ = plate_cloud()
    rng = np.random.default_rng(1)
    truth, _ = plate_cloud(40000, seed=2)
    spacing = np.sqrt(2 * 0.6 / len(points))

    def share_on_mesh(orient_sheets):
        ms = mesh_set(points)
        steps = pipelines.reconstruct_pipeline(orient_sheets=orient_sheets, project=False).run(ms)
        mesh = ms.current_mesh()
        check = mesh_set(mesh.vertex_matrix())
        check.add_mesh(pymeshlab.Mesh(vertex_matrix=mesh.vertex_matrix(), face_matrix=mesh.face_matrix()))
        check.add_mesh(pymeshlab.Mesh(vertex_matrix=truth[rng.random(len(truth)) < 0.5]))
        check.compute_scalar_by_distance_from_another_mesh_per_vertex(measuremesh=2, refmesh=1, signeddist=False,
                                                                      maxdist=pymeshlab.PureValue(10.0))
        return np.mean(check.mesh(2).vertex_scalar_array() < 0.5 * spacing), [s.label for s in steps]

    sheet_aware, labels = share_on_mesh(True)
    assert "orient the normals along each sheet" in labels
    meshlab_only, labels = share_on_mesh(False)
    assert "orient the normals along each sheet" not in labels
    assert sheet_aware > 0.95 and meshlab_only < 0.6

# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
import numpy as np
import pymeshlab
import pytest

from pymeshlab_ext import pipelines

from conftest import load_sample, mesh_set


def test_clean_point_cloud_reports_each_step(plugin):
    ms, points, _ = load_sample("box_noisy")
    doubled = np.vstack([points, points[:500]])
    ms = mesh_set(doubled)
    report = pipelines.clean_point_cloud(ms)
    assert report.input_vertex_number == len(doubled)
    assert report.duplicates_removed == 500
    assert report.two_stage["input_vertex_number"] == len(points)
    assert report.output_vertex_number == report.two_stage["stage1_vertex_number"] < len(points)


def test_clean_point_cloud_rejects_bad_arguments_before_pymeshlab(plugin):
    with pytest.raises(ValueError, match="density_scale"):
        pipelines.clean_point_cloud(mesh_set(np.random.rand(100, 3)), density_scale="Nope")
    with pytest.raises(ValueError, match="no vertices"):
        pipelines.clean_point_cloud(pymeshlab.MeshSet())


def test_save_atomically_refuses_to_overwrite(plugin, tmp_path):
    ms = mesh_set(np.random.rand(50, 3))
    target = pipelines.save_atomically(ms, tmp_path / "out.ply")
    assert target.is_file()
    before = target.read_bytes()
    with pytest.raises(FileExistsError):
        pipelines.save_atomically(ms, target)
    assert target.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["out.ply"]  # no temporary left behind

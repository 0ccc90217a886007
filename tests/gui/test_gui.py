# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
"""Our filters in a real MeshLab 2025.07 GUI under Xvfb: opened from the filter search, applied,
and checked against the same filters run through pymeshlab. Writes screenshots/*.png as it goes.

Needs `make gui-build` (MeshLab built in build/meshlab-gui) and Debian's xvfb, xdotool, imagemagick.
"""
import re
import shutil
from pathlib import Path

import numpy as np
import pymeshlab
import pytest

import meshlab_gui as gui

SAMPLE = gui.REPO / "sample_meshes" / "bunny_noisy.ply"
SCREENSHOTS = gui.REPO / "screenshots"
SELECT = "Select Outliers by Local Density"
PROJECT = "Project Points onto Local Fitting Planes"
TWO_STAGE = "Remove Outliers: Density then Plane Projection"


@pytest.fixture(scope="module")
def expected():
    """The same filters through pymeshlab, on the same file."""
    import pymeshlab_ext  # noqa: F401

    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(str(SAMPLE))
    selected = ms.compute_selection_point_cloud_outliers_by_density()
    two_stage = ms.meshing_remove_point_cloud_outliers_two_stage()
    return {"selected": selected["outlier_number"], "two_stage": two_stage,
            "cleaned": ms.current_mesh().vertex_matrix().copy()}


@pytest.fixture(scope="module")
def meshlab(tmp_path_factory):
    assert gui.MESHLAB.is_file(), f"{gui.MESHLAB} missing: run `make gui-build` first"
    gui.install_plugin()
    workdir = tmp_path_factory.mktemp("meshlab")
    scan = workdir / SAMPLE.name
    shutil.copy(SAMPLE, scan)
    session = gui.MeshLabGui(workdir)
    try:
        session.start(scan)
        yield session
    finally:
        session.stop()


def no_error_windows(session):
    titles = list(session.windows().values())
    assert not [t for t in titles if "rror" in t], titles


def test_meshlab_starts_with_our_plugin_and_no_load_error(meshlab):
    assert meshlab.alive()
    no_error_windows(meshlab)
    assert "Error while loading plugins" not in meshlab.log()
    meshlab.screenshot(SCREENSHOTS / "01_scan_loaded.png")


def test_select_by_density_selects_what_pymeshlab_selects(meshlab, expected):
    dialog = meshlab.open_filter(SELECT)
    meshlab.screenshot(SCREENSHOTS / "02_dialog_select_by_density.png")
    meshlab.apply(dialog, SELECT)
    assert meshlab.alive()
    match = re.findall(r"Selected (\d+) of 31500 vertices as outliers", meshlab.log())
    assert match and int(match[-1]) == expected["selected"]
    meshlab.park(dialog)
    meshlab.screenshot(SCREENSHOTS / "03_stage1_selection.png")


def test_quality_holds_pro_for_the_colour_map(meshlab):
    dialog = meshlab.open_filter("Colorize by vertex Quality")
    meshlab.apply(dialog, "Colorize by vertex Quality")
    assert meshlab.alive()
    meshlab.park(dialog)
    meshlab.screenshot(SCREENSHOTS / "04_pro_as_quality_colours.png")


def test_two_stage_removal_matches_pymeshlab(meshlab, expected, tmp_path):
    dialog = meshlab.open_filter(TWO_STAGE)
    meshlab.screenshot(SCREENSHOTS / "05_dialog_two_stage.png")
    meshlab.apply(dialog, TWO_STAGE)
    assert meshlab.alive()
    stage = expected["two_stage"]
    line = f"{stage['input_vertex_number']} -> {stage['stage1_vertex_number']} vertices"
    assert line in meshlab.log()
    meshlab.park(dialog)
    meshlab.screenshot(SCREENSHOTS / "06_cleaned.png")
    output = tmp_path / "cleaned.ply"
    meshlab.export_mesh(output)
    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(str(output))
    np.testing.assert_allclose(ms.current_mesh().vertex_matrix(), expected["cleaned"], atol=1e-6)


def test_projection_filter_runs_from_its_dialog(meshlab):
    dialog = meshlab.open_filter(PROJECT)
    meshlab.screenshot(SCREENSHOTS / "07_dialog_projection.png")
    meshlab.apply(dialog, PROJECT)
    assert meshlab.alive()
    assert re.search(r"Projected \d+ of \d+ vertices onto their local planes", meshlab.log())
    no_error_windows(meshlab)

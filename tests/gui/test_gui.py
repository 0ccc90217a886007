# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
"""Our filters in a real MeshLab 2025.07 GUI under Xvfb: opened from the filter search, applied,
and checked against the same filters run through pymeshlab. Writes its screenshots to
$PCO_SCREENSHOTS (build/screenshots by default; `make screenshots` writes the committed ones).

Needs `make gui-build` (MeshLab built in build/meshlab-gui) and Debian's xvfb, xdotool, imagemagick.
"""
import os
import re
import shutil
import time
from pathlib import Path

import numpy as np
import pymeshlab
import pytest

import meshlab_gui as gui

SAMPLE = gui.REPO / "sample_meshes" / "bunny_noisy.ply"
SCREENSHOTS = Path(os.environ.get("PCO_SCREENSHOTS", gui.REPO / "build" / "screenshots"))
SELECT = "Select Outliers by Local Density"
PROJECT = "Project Points onto Local Fitting Planes"
TWO_STAGE = "Remove Outliers: Density then Plane Projection"
# A column of the two-stage dialog that crosses its fields, and where Apply, the right-hand button of its
# bottom row, is from the dialog's bottom-right corner (Debian's DejaVu fonts).
FIELD_COLUMN = 480
APPLY_FROM_BOTTOM_RIGHT = (140, 22)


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
    assert re.search(r"Projected \d+ of \d+ vertices onto their local quadrics", meshlab.log())
    no_error_windows(meshlab)


def test_a_bad_k_typed_in_the_dialog_gives_an_error_box_and_leaves_the_mesh_alone(meshlab, tmp_path):
    before, after = tmp_path / "before.ply", tmp_path / "after.ply"
    meshlab.export_mesh(before)
    dialog = meshlab.open_filter(TWO_STAGE)
    meshlab.click(dialog, FIELD_COLUMN, meshlab.first_field(dialog, FIELD_COLUMN))  # k, the first field
    meshlab.keys("ctrl+a")
    meshlab.type("0")
    width, height = meshlab.size(dialog)
    meshlab.click(dialog, width - APPLY_FROM_BOTTOM_RIGHT[0], height - APPLY_FROM_BOTTOM_RIGHT[1])
    box = gui.wait_for(lambda: meshlab.find_window("Filter Failure"), 30, "MeshLab's error box")
    assert meshlab.alive()
    meshlab.screenshot(SCREENSHOTS / "08_bad_parameter_error.png")
    meshlab.focus(box)
    meshlab.keys("Return")
    gui.wait_for(lambda: not meshlab.find_window("Filter Failure"), 10, "the error box to close")
    assert meshlab.alive()
    # MeshLab logs the failure once the box is closed.
    assert re.search(rf"{TWO_STAGE} failed: .*k_neighbors must be in \[1, \d+\] for \d+ points, got 0", meshlab.log())
    meshlab.park(dialog)
    meshlab.export_mesh(after)
    unchanged = [pymeshlab.MeshSet() for _ in range(2)]
    for ms, path in zip(unchanged, (before, after)):
        ms.load_new_mesh(str(path))
    np.testing.assert_array_equal(unchanged[0].current_mesh().vertex_matrix(),
                                  unchanged[1].current_mesh().vertex_matrix())


def write_sphere_cloud(path, n, seed=1):
    """n points: a noisy unit sphere and 3 % uniform outliers around it, saved as binary PLY."""
    rng = np.random.default_rng(seed)
    points = rng.normal(size=(n, 3))
    points /= np.linalg.norm(points, axis=1, keepdims=True)
    points *= 1 + 0.002 * rng.normal(size=(n, 1))
    points[: n // 33] = rng.uniform(-1.2, 1.2, (n // 33, 3))
    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(vertex_matrix=points))
    ms.save_current_mesh(str(path), binary=True, save_vertex_normal=False, save_vertex_color=False,
                         save_vertex_quality=False)


@pytest.fixture(scope="module")
def meshlab_10m(tmp_path_factory):
    workdir = tmp_path_factory.mktemp("meshlab_10m")
    cloud = workdir / "sphere_10m.ply"
    write_sphere_cloud(cloud, 10_000_000)
    session = gui.MeshLabGui(workdir)
    try:
        session.start(cloud)
        gui.wait_for(lambda: "All files opened" in session.log() or not session.alive(), 300, "the 10 M cloud to load")
        yield session
    finally:
        session.stop()


def progress_fill(session) -> int:
    """How many columns of the status bar's progress bar are filled (its highlight blue)."""
    strip = session.grab(0, 960, 1600, 40).astype(int)
    blue = (strip[..., 2] > 150) & (strip[..., 0] < 120) & (strip[..., 1] > 100)
    return int(blue.any(axis=0).sum())


def test_progress_bar_moves_while_two_stage_runs_on_10m_points(meshlab_10m):
    assert meshlab_10m.alive()
    dialog = meshlab_10m.open_filter(TWO_STAGE)
    meshlab_10m.xdo("windowmove", dialog, str(gui.DIALOG_AT[0]), "0")  # off the status bar's progress bar
    time.sleep(0.5)
    meshlab_10m.focus(dialog)
    meshlab_10m.keys("Return")
    fills, shot = [], False
    done = f"Applied filter: {TWO_STAGE}"
    deadline = time.monotonic() + 600
    while done not in meshlab_10m.log() and meshlab_10m.alive() and time.monotonic() < deadline:
        fills.append(progress_fill(meshlab_10m))
        if not shot and fills[-1] > 200:
            meshlab_10m.screenshot(SCREENSHOTS / "09_progress_on_10m_points.png")
            shot = True
        time.sleep(0.5)
    assert meshlab_10m.alive()
    assert done in meshlab_10m.log()
    assert "10000000 -> " in meshlab_10m.log()
    moving = sorted(set(f for f in fills if f > 0))
    assert len(moving) >= 10, fills  # the bar filled step by step, not only at the end
    assert moving[-1] > 400, fills  # and got far (the bar is ~800 columns wide)
    assert sum(b < a for a, b in zip(fills, fills[1:]) if b > 0) <= 2, fills  # and went one way

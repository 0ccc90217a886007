# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
import json
import shutil
import subprocess
import sys

import numpy as np
import pymeshlab
import pytest

from pymeshlab_ext import pipelines

from conftest import REPO, SAMPLES, mesh_set, station_scan


def run(*args, cwd=REPO):
    return subprocess.run([sys.executable, "-m", "pymeshlab_ext", *map(str, args)], cwd=cwd,
                          capture_output=True, text=True, timeout=600)


def vertex_count(path):
    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(str(path))
    return ms.current_mesh().vertex_number()


def test_clean_writes_output_report_and_progress(tmp_path):
    result = run("clean", SAMPLES / "box_noisy.ply", "-o", tmp_path)
    assert result.returncode == 0, result.stderr
    assert "delete the outliers" in result.stdout and "[2/4] delete the outliers" in result.stderr
    assert "[1/1 files]" in result.stderr  # stderr is a pipe here: lines, no bars
    assert 19000 < vertex_count(tmp_path / "box_noisy_clean.ply") < 21000
    report = json.loads((tmp_path / "box_noisy_clean.report.json").read_text())
    assert report["points_in"] == 21000 and report["prob_threshold"] == pytest.approx(1 - np.exp(-4))
    assert (tmp_path / "box_noisy_clean.report_pro.png").stat().st_size > 1000
    assert "box_noisy_clean.report_views.png" in (tmp_path / "box_noisy_clean.report.md").read_text()


def test_several_files_in_parallel(tmp_path):
    result = run("clean", SAMPLES / "box_noisy.ply", SAMPLES / "bunny_noisy.ply", "-o", tmp_path, "--jobs", "2",
                 "--no-report")
    assert result.returncode == 0, result.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["box_noisy_clean.ply", "bunny_noisy_clean.ply"]


def test_reconstruct_to_a_named_file(tmp_path):
    result = run("reconstruct", SAMPLES / "box_noisy.ply", "-o", tmp_path / "box.ply")
    assert result.returncode == 0, result.stderr
    report = json.loads((tmp_path / "box.report.json").read_text())
    # The box is closed and evenly sampled: the mesh covers the cleaned cloud.
    assert report["cloud_off_mesh_share"] < 0.01 and report["cloud_to_mesh_p99_spacings"] < 3
    assert "lie more than 3 local spacings from the mesh" in (tmp_path / "box.report.md").read_text()
    holes = run("reconstruct", SAMPLES / "box_noisy.ply", "-o", tmp_path / "holes.ply", "--max-gap", "0.5",
                "--point-weight", "4")
    assert holes.returncode == 0, holes.stderr
    holes_report = json.loads((tmp_path / "holes.report.json").read_text())
    assert holes_report["cloud_off_mesh_share"] > 0.05  # a trim too tight shows
    screening = {name: next(s["params"]["pointweight"] for s in r["steps"] if s["filter"] == pipelines.POISSON)
                 for name, r in (("default", report), ("given", holes_report))}
    assert screening == {"default": pipelines.POISSON_POINT_WEIGHT, "given": 4.0}
    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(str(tmp_path / "box.ply"))
    assert ms.current_mesh().face_number() > 1000


def test_refuses_to_overwrite_outputs_and_inputs(tmp_path):
    source = tmp_path / "scan.ply"
    shutil.copy(SAMPLES / "box_noisy.ply", source)
    assert run("clean", source, "-o", tmp_path, "--no-report").returncode == 0
    again = run("clean", source, "-o", tmp_path)
    assert again.returncode == 1 and "exists" in again.stderr
    same = run("clean", source, "-o", tmp_path, "--suffix", "")
    assert same.returncode == 1 and "overwrite its input" in same.stderr
    assert source.read_bytes() == (SAMPLES / "box_noisy.ply").read_bytes()


@pytest.mark.parametrize("suffix", [".ply", ".las"])
def test_truncated_inputs_are_clear_errors_and_the_batch_goes_on(tmp_path, suffix):
    broken = tmp_path / f"broken{suffix}"
    if suffix == ".ply":
        broken.write_bytes((SAMPLES / "box_noisy.ply").read_bytes()[:700])
    else:
        broken.write_bytes(b"LASF" + b"\0" * 50)
    result = run("clean", broken, tmp_path / "missing.ply", SAMPLES / "box_noisy.ply", "-o", tmp_path / "out",
                 "--no-report")
    assert result.returncode == 1
    assert f"broken{suffix}" in result.stderr and "missing.ply" in result.stderr
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["box_noisy_clean.ply"]


def test_unwritable_output_folder(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    result = run("clean", SAMPLES / "box_noisy.ply", "-o", blocker / "out")
    assert result.returncode == 1 and "cannot create output folder" in result.stderr


def test_usage_errors_exit_2():
    assert run("clean").returncode == 2
    assert run("clean", "x.ply", "-o", "out", "--k-neighbors", "many").returncode == 2
    assert run("clean", "x.ply", "-o", "out", "--jobs", "0").returncode == 2


@pytest.mark.parametrize("suffix", [".las", ".laz"])
def test_las_round_trip_keeps_scales_offsets_and_attributes(tmp_path, suffix):
    import laspy

    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(str(SAMPLES / "box_noisy.ply"))
    local = ms.current_mesh().vertex_matrix() * 100.0  # a 100 m box
    offset = np.array([456000.0, 5234000.0, 120.0])
    header = laspy.LasHeader(point_format=3, version="1.2")
    header.offsets = offset
    header.scales = np.array([0.001, 0.001, 0.001])
    las = laspy.LasData(header)
    las.x, las.y, las.z = (local + offset).T
    las.intensity = np.arange(len(local), dtype=np.uint16)
    source = tmp_path / f"tile{suffix}"
    las.write(str(source))

    result = run("clean", source, "-o", tmp_path / "out", "--no-report")
    assert result.returncode == 0, result.stderr
    cleaned = laspy.read(str(tmp_path / "out" / f"tile_clean{suffix}"))
    np.testing.assert_allclose(cleaned.header.offsets, offset)
    np.testing.assert_allclose(cleaned.header.scales, [0.001] * 3)
    assert 19000 < len(cleaned.points) < 21000
    original = laspy.read(str(source))
    kept = np.asarray(cleaned.intensity, dtype=np.int64)  # intensity carried each point's index
    # The same pipeline on the same float64 coordinates, in Python: equal up to LAS's 1 mm quantum.
    from pymeshlab_ext import pipelines

    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(vertex_matrix=np.c_[original.x, original.y, original.z]))
    pipelines.tag_original_indices(ms)
    pipelines.clean_pipeline().run(ms)
    np.testing.assert_array_equal(kept, pipelines.original_indices(ms))
    np.testing.assert_allclose(np.c_[cleaned.x, cleaned.y, cleaned.z], ms.current_mesh().vertex_matrix(),
                               rtol=0, atol=0.0005 + 1e-9)


def test_defaults_are_the_filters_own(plugin):
    """The command line passes on only what is given; the pipelines write the filter's defaults into
    their steps, except those that come from the mesh (its camera)."""
    from pymeshlab_ext import cli, pipelines

    args = cli._parser().parse_args(["clean", "in.ply", "-o", "out"])
    assert cli._given_clean_params(args) == {}
    args = cli._parser().parse_args(["clean", "in.ply", "-o", "out", "--k-neighbors", "20", "--no-project",
                                     "--viewpoint", "1", "2", "3"])
    assert cli._given_clean_params(args) == {"k_neighbors": 20, "project": False, "use_viewpoint": True,
                                             "viewpoint": [1.0, 2.0, 3.0]}
    args = cli._parser().parse_args(["clean", "in.ply", "-o", "out", "--max-surface-variation", "1",
                                     "--plane-scales", "1", "--min-deviation-sigmas", "0",
                                     "--no-fit-quadrics", "--no-thin-parts", "--no-neighbour-surfaces",
                                     "--plane-guard-factor", "0"])  # the paper's
    assert cli._given_clean_params(args) == pipelines.PAPER_PROJECTION
    steps = pipelines.clean_pipeline(plane_k_neighbors=12).steps
    defaults = pipelines.two_stage_defaults()
    both_stages = next(s.params for s in steps if s.filter == plugin.TWO_STAGE)
    expected = {k: v for k, v in defaults.items() if k not in pipelines.MESH_DEPENDENT}
    assert both_stages == {**expected, "plane_k_neighbors": 12, "delete_outliers": False}


def test_clean_with_a_viewpoint_counts_veil_points(tmp_path):
    result = run("clean", SAMPLES / "box_noisy.ply", "-o", tmp_path, "--viewpoint", "0.5", "0.3", "3")
    assert result.returncode == 0, result.stderr
    report = json.loads((tmp_path / "box_noisy_clean.report.json").read_text())
    stage1 = next(s for s in report["steps"] if s["filter"] == "meshing_remove_point_cloud_outliers_two_stage")
    assert stage1["params"]["use_viewpoint"] is True and stage1["params"]["viewpoint"] == [0.5, 0.3, 3.0]
    assert stage1["result"]["angular_step"] > 0
    assert sum(report["removed_by_reason"].values()) == stage1["result"]["outlier_number"] > 0
    assert report["removed_by_reason"]["veil"] == stage1["result"]["veil_number"]
    page = (tmp_path / "box_noisy_clean.report.md").read_text()
    assert f"veil {stage1['result']['veil_number']}" in page


def test_clean_estimates_the_station_of_a_scan_and_says_so(tmp_path):
    scan = tmp_path / "scan.ply"
    mesh_set(station_scan((3.0, -2.0, 1.0))[0]).save_current_mesh(str(scan))
    result = run("clean", scan, "-o", tmp_path / "out")
    assert result.returncode == 0, result.stderr
    report = json.loads((tmp_path / "out" / "scan_clean.report.json").read_text())
    assert np.linalg.norm(np.subtract(report["estimated_viewpoint"], [3.0, -2.0, 1.0])) < 1.0
    assert report["removed_by_reason"]["veil"] > 0
    assert "Scanner position estimated" in (tmp_path / "out" / "scan_clean.report.md").read_text()
    assert "scanner position estimated at (" in result.stdout
    result = run("clean", scan, "-o", tmp_path / "off", "--no-estimate-viewpoint")
    assert result.returncode == 0, result.stderr
    report = json.loads((tmp_path / "off" / "scan_clean.report.json").read_text())
    assert "estimated_viewpoint" not in report and report["removed_by_reason"]["veil"] == 0


def test_progress_bars_on_a_terminal_and_silence_when_quiet(tmp_path):
    """On a terminal stderr shows bars (redrawn with carriage returns) instead of lines; --quiet
    shows neither."""
    import fcntl
    import os
    import pty
    import struct
    import termios

    leader, follower = pty.openpty()
    fcntl.ioctl(follower, termios.TIOCSWINSZ, struct.pack("HHHH", 30, 120, 0, 0))  # a terminal has a size
    with open(follower, "wb", buffering=0) as terminal:
        process = subprocess.Popen([sys.executable, "-m", "pymeshlab_ext", "clean", str(SAMPLES / "box_noisy.ply"),
                                    "-o", str(tmp_path), "--no-report"], cwd=REPO, stdout=subprocess.PIPE,
                                   stderr=terminal)
    shown = b""
    while True:
        try:
            chunk = os.read(leader, 4096)
        except OSError:  # the terminal closes when the process ends
            break
        if not chunk:
            break
        shown += chunk
    assert process.wait(timeout=600) == 0
    os.close(leader)
    text = shown.decode(errors="replace")
    assert "\r" in text and "files" in text and "1/1" in text and "steps" in text
    assert "[1/1 files]" not in text  # the lines are for files and pipes
    quiet = run("clean", SAMPLES / "box_noisy.ply", "-o", tmp_path / "quiet", "--no-report", "--quiet")
    assert quiet.returncode == 0 and quiet.stderr == ""


def write_two_station_e57(path):
    """The box sample seen from two stations: each scan in its own frame (station at the origin, the
    second one turned 30° about z), its pose mapping it back; intensity numbers the points."""
    import pye57
    from scipy.spatial.transform import Rotation

    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(str(SAMPLES / "box_noisy.ply"))
    box = ms.current_mesh().vertex_matrix()
    stations = [(np.array([0.5, 0.3, 3.0]), Rotation.identity()),
                (np.array([2.5, -1.0, 1.0]), Rotation.from_euler("z", 30, degrees=True))]
    file = pye57.E57(str(path), mode="w")
    scans = []
    for number, (station, turn) in enumerate(stations):
        local = turn.inv().apply(box - station)
        x, y, z, w = turn.as_quat()
        file.write_scan_raw({"cartesianX": local[:, 0], "cartesianY": local[:, 1], "cartesianZ": local[:, 2],
                             "intensity": np.arange(len(local), dtype=np.float32)},
                            name=f"station {number}", rotation=np.array([w, x, y, z]), translation=station)
        scans.append((local, station, np.array([w, x, y, z])))
    file.close()
    return scans


def test_e57_scans_are_cleaned_each_from_its_own_pose(tmp_path):
    import pye57
    from pymeshlab_ext import pipelines

    source = tmp_path / "two_stations.e57"
    scans = write_two_station_e57(source)
    result = run("clean", source, "-o", tmp_path / "out.e57", "--quiet")
    assert result.returncode == 0, result.stderr
    cleaned = pye57.E57(str(tmp_path / "out.e57"))
    assert cleaned.scan_count == 2
    for index, (local, station, rotation) in enumerate(scans):
        header = cleaned.get_header(index)
        assert header["name"].value() == f"station {index}"
        np.testing.assert_allclose(header.translation, station)
        np.testing.assert_allclose(header.rotation, rotation, atol=1e-12)
        data = cleaned.read_scan_raw(index)
        kept = data["intensity"].astype(np.int64)  # which input points are left
        # The same as cleaning the scan alone, in its own frame, with the scanner at its origin (on the
        # coordinates as stored: pye57 writes them in single precision).
        stored = pye57.E57(str(source)).read_scan_raw(index)
        ms = pymeshlab.MeshSet()
        ms.add_mesh(pymeshlab.Mesh(vertex_matrix=np.c_[stored["cartesianX"], stored["cartesianY"],
                                                       stored["cartesianZ"]].astype(np.float64)))
        pipelines.tag_original_indices(ms)
        pipelines.clean_pipeline(use_viewpoint=True, viewpoint=[0.0, 0.0, 0.0]).run(ms)
        np.testing.assert_array_equal(kept, pipelines.original_indices(ms))
        np.testing.assert_allclose(np.c_[data["cartesianX"], data["cartesianY"], data["cartesianZ"]],
                                   ms.current_mesh().vertex_matrix(), rtol=0, atol=1e-6 * np.abs(local).max())
    report = json.loads((tmp_path / "out.report.json").read_text())
    assert report["points_in"] == sum(len(local) for local, _, _ in scans)
    assert report["removed_by_reason"]["veil"] > 0
    # Without the poses, fewer points go: the veil test is what the stations add.
    plain = run("clean", source, "-o", tmp_path / "plain.e57", "--quiet", "--no-viewpoint")
    assert plain.returncode == 0, plain.stderr
    plain_report = json.loads((tmp_path / "plain.report.json").read_text())
    assert plain_report["removed_by_reason"]["veil"] == 0
    assert plain_report["points_out"] > report["points_out"]


def test_e57_reconstructs_from_all_scans_in_the_file_frame(tmp_path):
    source = tmp_path / "two_stations.e57"
    write_two_station_e57(source)
    result = run("reconstruct", source, "-o", tmp_path, "--no-report", "--quiet")
    assert result.returncode == 0, result.stderr
    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(str(tmp_path / "two_stations_mesh.ply"))
    vertices = ms.current_mesh().vertex_matrix()
    # Around the box sample, not in a scan's own frame (the stations stand 1-3 m away).
    inside = np.all((vertices > -0.05) & (vertices < np.array([1, 0.6, 0.4]) + 0.05), axis=1)
    assert inside.mean() > 0.99

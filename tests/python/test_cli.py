# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
import shutil
import subprocess
import sys

import pymeshlab

from conftest import REPO, SAMPLES


def run(*args, cwd=REPO):
    return subprocess.run([sys.executable, "-m", "pymeshlab_ext", *map(str, args)], cwd=cwd,
                          capture_output=True, text=True, timeout=300)


def test_clean_writes_output_and_reports_stages(tmp_path):
    result = run("clean", SAMPLES / "box_noisy.ply", "-o", tmp_path)
    assert result.returncode == 0, result.stderr
    assert "stage 1 (local density) 21000 ->" in result.stdout
    output = tmp_path / "box_noisy_clean.ply"
    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(str(output))
    assert 19000 < ms.current_mesh().vertex_number() < 21000


def test_refuses_to_overwrite_outputs_and_inputs(tmp_path):
    source = tmp_path / "scan.ply"
    shutil.copy(SAMPLES / "box_noisy.ply", source)
    assert run("clean", source, "-o", tmp_path).returncode == 0
    again = run("clean", source, "-o", tmp_path)
    assert again.returncode == 1 and "exists" in again.stderr
    same = run("clean", source, "-o", tmp_path, "--suffix", "")
    assert same.returncode == 1 and "overwrite its input" in same.stderr
    assert source.read_bytes() == (SAMPLES / "box_noisy.ply").read_bytes()


def test_bad_input_file_is_a_clear_error_and_the_batch_goes_on(tmp_path):
    broken = tmp_path / "broken.ply"
    broken.write_bytes((SAMPLES / "box_noisy.ply").read_bytes()[:700])
    result = run("clean", broken, tmp_path / "missing.ply", SAMPLES / "box_noisy.ply", "-o", tmp_path / "out")
    assert result.returncode == 1
    assert "broken.ply" in result.stderr and "missing.ply" in result.stderr
    assert (tmp_path / "out" / "box_noisy_clean.ply").is_file()
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["box_noisy_clean.ply"]


def test_usage_errors_exit_2():
    assert run("clean").returncode == 2
    assert run("clean", "x.ply", "-o", "out", "--k-neighbors", "many").returncode == 2

# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
"""`pip wheel .` builds the plugin into the package; the wheel, installed into a fresh virtual
environment, cleans a sample scan with its own `pymeshlab-ext` and its own plugin.

Slow (a plugin build and two environments): run by `make test` as test-packaging."""
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pymeshlab

REPO = Path(__file__).resolve().parents[2]
PLUGIN = "pymeshlab_ext/lib/libfilter_pc_outlier.so"


def run(*command, cwd, env=None):
    result = subprocess.run([str(c) for c in command], cwd=cwd, env=env, capture_output=True, text=True,
                            timeout=1800)
    assert result.returncode == 0, f"{command}:\n{result.stdout[-3000:]}\n{result.stderr[-3000:]}"
    return result.stdout


def test_the_built_wheel_installs_and_cleans_a_scan(tmp_path):
    dist = tmp_path / "dist"
    run(sys.executable, "-m", "pip", "wheel", REPO, "--no-deps", "-w", dist, cwd=tmp_path)
    wheel, = dist.glob("pymeshlab_ext-*.whl")
    assert wheel.name.endswith("-py3-none-linux_x86_64.whl")
    assert PLUGIN in zipfile.ZipFile(wheel).namelist()

    venv = tmp_path / "venv"
    run(sys.executable, "-m", "venv", venv, cwd=tmp_path)
    run(venv / "bin" / "python", "-m", "pip", "install", "-q", "--constraint", REPO / "requirements.lock", wheel,
        cwd=tmp_path)
    env = {k: v for k, v in os.environ.items() if k not in ("PYMESHLAB_EXT_PLUGIN", "PYTHONPATH")}
    # Outside the repository, so that nothing of the checkout is imported.
    loaded = run(venv / "bin" / "python", "-c", "import pymeshlab_ext; print(pymeshlab_ext.load())",
                 cwd=tmp_path, env=env).strip()
    assert Path(loaded).is_relative_to(venv) and loaded.endswith(PLUGIN)
    out = tmp_path / "out"
    run(venv / "bin" / "pymeshlab-ext", "clean", REPO / "sample_meshes" / "box_noisy.ply", "-o", out, "--quiet",
        cwd=tmp_path, env=env)
    cleaned = pymeshlab.MeshSet()
    cleaned.load_new_mesh(str(out / "box_noisy_clean.ply"))
    assert 19000 < cleaned.current_mesh().vertex_number() < 21000  # 21000 in, 5 % outliers
    assert (out / "box_noisy_clean.report.md").is_file()

# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
"""Drives a real MeshLab 2025.07 under Xvfb with xdotool, as a user would with a keyboard."""
from __future__ import annotations

import os
import shutil
import subprocess
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
MESHLAB_PREFIX = REPO / "build" / "meshlab-gui" / "install"
MESHLAB = MESHLAB_PREFIX / "bin" / "meshlab"
DIALOG_AT = (560, 180)  # where open_filter puts a filter dialog on the screen
PLUGIN_DIR = MESHLAB_PREFIX / "lib" / "meshlab" / "plugins"
OUR_PLUGIN = REPO / "pymeshlab_ext" / "lib" / "libfilter_pc_outlier.so"


def wait_for(condition, timeout, what):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        time.sleep(0.25)
    raise TimeoutError(f"timed out after {timeout} s waiting for {what}")


class MeshLabGui:
    """One MeshLab process on its own X display, HOME and settings."""

    def __init__(self, workdir: Path):
        self.workdir = Path(workdir)
        self.display = None
        self.home = self.workdir / "home"
        self.runtime = self.workdir / "runtime"
        self.env = {**os.environ, "HOME": str(self.home), "QT_QPA_PLATFORM": "xcb",
                    "XDG_RUNTIME_DIR": str(self.runtime), "XDG_CONFIG_HOME": str(self.home / ".config"),
                    "XDG_DATA_HOME": str(self.home / ".local" / "share"), "LIBGL_ALWAYS_SOFTWARE": "1"}
        self.xvfb = self.meshlab = None
        self.log_file = self.workdir / "meshlab.log"

    def start(self, mesh: Path) -> None:
        self.runtime.mkdir(parents=True, exist_ok=True)
        self.runtime.chmod(0o700)
        config = self.home / ".config" / "VCG"
        config.mkdir(parents=True, exist_ok=True)
        # Without this the first-run statistics dialog blocks the main window.
        (config / "MeshLab_64bit_dp.conf").write_text("[General]\ninformativeShown=true\n")
        for attempt in range(3):  # a busy machine occasionally loses the first X connection
            self._start_x()
            self.meshlab = subprocess.Popen([str(MESHLAB), str(mesh)], env=self.env,
                                            stdout=open(self.log_file, "w"), stderr=subprocess.STDOUT)
            try:
                self.main_window = wait_for(lambda: self.find_window("MeshLab 2025") or not self.alive(), 60,
                                            "MeshLab's main window")
            except TimeoutError:
                self.main_window = None
            if self.alive() and self.main_window not in (None, True):
                break
            self.stop()
        else:
            raise RuntimeError("MeshLab did not start:\n" + self.log())
        self.xdo("windowsize", self.main_window, "1600", "1000")
        self.xdo("windowmove", self.main_window, "0", "0")
        time.sleep(2)

    def _start_x(self) -> None:
        """Xvfb on a display it picks itself (-displayfd), so that parallel runs cannot collide."""
        read_end, write_end = os.pipe()
        self.xvfb = subprocess.Popen(["Xvfb", "-displayfd", str(write_end), "-screen", "0", "1600x1200x24",
                                      "-nolisten", "tcp"], pass_fds=(write_end,),
                                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        os.close(write_end)
        with os.fdopen(read_end) as announced:
            number = announced.readline().strip()
        if not number:
            raise RuntimeError("Xvfb did not start")
        self.display = f":{number}"
        self.env["DISPLAY"] = self.display
        wait_for(lambda: subprocess.run(["xdpyinfo"], env=self.env, capture_output=True).returncode == 0, 20,
                 "the X server")

    def stop(self) -> None:
        for process in (self.meshlab, self.xvfb):
            if process and process.poll() is None:
                process.terminate()
                try:
                    process.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    process.kill()

    def alive(self) -> bool:
        return self.meshlab is not None and self.meshlab.poll() is None

    def xdo(self, *args) -> str:
        run = subprocess.run(["xdotool", *map(str, args)], env=self.env, capture_output=True, text=True)
        return run.stdout.strip()

    def windows(self) -> dict[str, str]:
        """Visible top-level windows: id -> title."""
        ids = self.xdo("search", "--onlyvisible", "--name", ".").split()
        return {w: self.xdo("getwindowname", w) for w in ids}

    def find_window(self, title_part: str) -> str | None:
        for window, title in self.windows().items():
            if title_part in title:
                return window
        return None

    def focus(self, window: str) -> None:
        self.xdo("windowfocus", "--sync", window)
        time.sleep(0.3)

    def keys(self, *keys: str) -> None:
        self.xdo("key", "--clearmodifiers", *keys)
        time.sleep(0.3)

    def click(self, window: str, x: int, y: int) -> None:
        """A left click at (x, y) inside ``window``."""
        self.xdo("mousemove", "--window", window, x, y)
        time.sleep(0.2)
        self.xdo("click", "1")
        time.sleep(0.3)

    def size(self, window: str) -> tuple[int, int]:
        """Width and height of ``window``."""
        values = dict(line.split("=") for line in self.xdo("getwindowgeometry", "--shell", window).splitlines())
        return int(values["WIDTH"]), int(values["HEIGHT"])

    def type(self, text: str) -> None:
        self.xdo("type", "--delay", "40", text)
        time.sleep(0.3)

    def screenshot(self, path: Path, window: str = "root") -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        subprocess.run(["import", "-window", window, str(path)], env=self.env, check=True, capture_output=True)

    def grab(self, x: int, y: int, width: int, height: int):
        """The screen's pixels in a rectangle, as a height × width × 3 uint8 array."""
        raw = subprocess.run(["import", "-window", "root", "-crop", f"{width}x{height}+{x}+{y}", "-depth", "8",
                              "rgb:-"], env=self.env, check=True, capture_output=True).stdout
        return np.frombuffer(raw, np.uint8).reshape(height, width, 3)

    def first_field(self, dialog: str, x: int) -> int:
        """The height, inside an opened filter dialog, of the middle of its first input field crossed by
        column ``x`` (the first run of white pixels at least 14 high): robust to the help text's length."""
        _, height = self.size(dialog)
        column = self.grab(DIALOG_AT[0] + x, DIALOG_AT[1], 1, height)[:, 0, :]
        white = np.all(column >= 250, axis=1)
        run = 0
        for y, is_white in enumerate(white):
            run = run + 1 if is_white else 0
            if run == 14:
                return y - 7
        raise RuntimeError(f"no input field in column {x} of the dialog")

    def open_filter(self, name: str) -> str:
        """Opens a filter's dialog through MeshLab's filter search (Ctrl+F); returns the dialog window."""
        for attempt in range(2):  # on a busy machine the search box sometimes misses the first keys
            self.focus(self.main_window)
            self.keys("ctrl+f")
            self.type(name)
            time.sleep(1)
            self.keys("Down")
            self.keys("Return")
            try:
                dialog = wait_for(lambda: self.dialog(name), 20, f"the dialog of {name!r}")
                break
            except TimeoutError:
                if attempt:
                    raise
                self.keys("Escape")
        self.xdo("windowmove", dialog, *map(str, DIALOG_AT))
        time.sleep(0.5)
        return dialog

    def park(self, dialog: str) -> None:
        """Moves a dialog off the screen, so that a screenshot shows the view behind it."""
        self.xdo("windowmove", dialog, "1700", "0")
        time.sleep(1)

    def dialog(self, name: str) -> str | None:
        for window, title in self.windows().items():
            if title.strip() == name and window != self.main_window:
                return window
        return None

    def apply(self, dialog: str, filter_name: str, timeout: float = 120) -> None:
        """Presses Apply (the dialog's default button) and waits for MeshLab to log the filter's end."""
        done = f"Applied filter: {filter_name}"
        before = self.log().count(done)
        self.focus(dialog)
        self.keys("Return")
        wait_for(lambda: self.log().count(done) > before or not self.alive(), timeout, f"{filter_name} to finish")
        time.sleep(1.5)  # let the view redraw before a screenshot

    def log(self) -> str:
        """What MeshLab has written to its log so far (it echoes the log panel on stdout)."""
        return self.log_file.read_text(errors="replace")

    def export_mesh(self, path: Path) -> None:
        """File › Export Mesh As (Ctrl+Shift+E) to ``path``, accepting the default save options."""
        self.focus(self.main_window)
        self.keys("ctrl+shift+e")
        file_dialog = wait_for(lambda: self.find_window("Save"), 20, "the export dialog")
        self.focus(file_dialog)
        self.keys("ctrl+a")
        self.type(str(path))
        self.keys("Return")
        options = wait_for(lambda: self.find_window("Choose Saving Options"), 20, "the saving options")
        self.focus(options)
        self.keys("Return")
        wait_for(lambda: path.exists() and path.stat().st_size > 0, 30, f"{path} to be written")
        time.sleep(1)


def install_plugin() -> Path:
    """Puts our plugin where the MeshLab built here loads plugins from."""
    target = PLUGIN_DIR / OUR_PLUGIN.name
    shutil.copy2(OUR_PLUGIN, target)
    return target

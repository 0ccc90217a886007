# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
"""What the command line shows while it works, on stderr: progress bars on a terminal (over the
files, and per file through its steps, with the time running during a long filter), plain lines
when stderr is a file or a pipe, nothing when quiet."""
from __future__ import annotations

import sys
import threading
from contextlib import contextmanager

from tqdm import tqdm

BARS, LINES, QUIET = "bars", "lines", "quiet"


def mode_for(quiet: bool, stream=None) -> str:
    stream = stream or sys.stderr
    if quiet:
        return QUIET
    return BARS if stream.isatty() else LINES


class FileProgress:
    """One file's steps: ``step(done, total, label)`` is a pipeline's ``progress`` callback."""

    def __init__(self, name: str, mode: str):
        self.name, self.mode = name, mode
        self._bar: tqdm | None = None
        self._ticker: threading.Thread | None = None
        self._finished = threading.Event()

    def step(self, done: int, total: int, label: str) -> None:
        if self.mode == LINES:
            print(f"  {self.name}: [{done}/{total}] {label}", file=sys.stderr, flush=True)
        elif self.mode == BARS:
            if self._bar is None:
                self._bar = tqdm(total=total, unit="step", position=1, leave=False, file=sys.stderr,
                                 bar_format="{desc} {n}/{total} steps |{bar:20}| {elapsed}")
                self._ticker = threading.Thread(target=self._tick, daemon=True)
                self._ticker.start()
            self._bar.n = done
            self._bar.set_description_str(f"{self.name}: {label:<50.50}")

    def _tick(self) -> None:
        # pymeshlab releases the GIL inside a filter, so the elapsed time keeps running on screen.
        while not self._finished.wait(0.5):
            self._bar.refresh()

    def close(self) -> None:
        self._finished.set()
        if self._ticker is not None:
            self._ticker.join()
        if self._bar is not None:
            self._bar.close()


@contextmanager
def file_progress(name: str, mode: str):
    progress = FileProgress(name, mode)
    try:
        yield progress
    finally:
        progress.close()


class BatchProgress:
    """The files done out of all; results are printed above the bar."""

    def __init__(self, total: int, mode: str):
        self.total, self.mode, self.done = total, mode, 0
        self._bar = (tqdm(total=total, desc="files", unit="file", position=0, file=sys.stderr)
                     if mode == BARS else None)

    def file_done(self, text: str, ok: bool) -> None:
        self.done += 1
        stream = sys.stdout if ok else sys.stderr
        if self._bar is not None:
            self._bar.write(text, file=stream)
            self._bar.update(1)
            return
        if self.mode == LINES:
            print(f"[{self.done}/{self.total} files]", file=sys.stderr, flush=True)
        print(text, file=stream, flush=True)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()

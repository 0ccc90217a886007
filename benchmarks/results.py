# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
"""Keeps benchmarks/RESULTS.md as sections, each rewritten by the benchmark that owns it."""
from __future__ import annotations

import platform
import re
import time
from pathlib import Path


def replace_section(path: Path, name: str, body: str, how: str) -> None:
    begin, end = f"<!-- {name}:begin -->", f"<!-- {name}:end -->"
    stamp = f"_{how} Last run {time.strftime('%Y-%m-%d')} on {platform.machine()}, {_cores()} cores._"
    block = f"{begin}\n{stamp}\n\n{body}\n{end}"
    text = path.read_text() if path.exists() else "# Benchmark results\n"
    if begin in text:
        text = re.sub(re.escape(begin) + ".*?" + re.escape(end), lambda _: block, text, flags=re.S)
    else:
        text = text.rstrip("\n") + f"\n\n## {name.capitalize()}\n\n{block}\n"
    path.write_text(text)


def _cores() -> int:
    import os

    return os.cpu_count() or 1

# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
"""Writing outputs safely: through a temporary file in the target's folder, renamed when complete."""
from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Callable


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_atomically(path: str | os.PathLike, write: Callable[[str], None], overwrite: bool = False) -> Path:
    """Calls ``write(temporary_path)`` and renames the result onto ``path``: a failure never leaves
    a half-written file, and an existing file is only replaced when ``overwrite`` is set. The file
    gets the permissions the user's umask gives any new file."""
    target = Path(path)
    if target.exists() and not overwrite:
        raise FileExistsError(f"{target} exists; refusing to overwrite it")
    if not target.parent.is_dir():
        raise FileNotFoundError(f"output folder {target.parent} does not exist")
    handle, temporary = tempfile.mkstemp(prefix=f".{target.stem}.", suffix=target.suffix, dir=target.parent)
    os.close(handle)
    try:
        write(temporary)
        os.chmod(temporary, 0o666 & ~_umask())  # mkstemp makes it private (0600)
        os.replace(temporary, target)
    finally:
        if os.path.exists(temporary):
            os.remove(temporary)
    return target

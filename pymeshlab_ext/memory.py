# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
"""The C allocator's policy for batch processes (glibc's malloc; elsewhere both calls do nothing)."""
from __future__ import annotations

import ctypes
import gc

_M_TRIM_THRESHOLD, _M_MMAP_MAX = -1, -4  # mallopt's parameters (glibc's malloc.h)


def _glibc():
    try:
        libc = ctypes.CDLL("libc.so.6")
    except OSError:
        return None
    return libc if hasattr(libc, "mallopt") and hasattr(libc, "malloc_trim") else None


def reuse_freed_memory() -> None:
    """Serves large blocks from the heap and keeps what is freed there (until :func:`release_freed_memory`), rather
    than mapping fresh memory for each block: the filters allocate and free arrays the size of the cloud step after
    step, and the kernel zeroes every page of a fresh mapping again (15–17 % of an interior tile's clean under perf).
    For processes that clean in their main thread: the command line's files. Other threads allocate from arenas of
    their own, whose blocks larger than their 64 MB heaps glibc maps afresh whatever the policy: a process whose
    work runs in other threads takes it from WORKER_ENVIRONMENT when it starts."""
    libc = _glibc()
    if libc is not None:
        libc.mallopt(_M_MMAP_MAX, 0)
        libc.mallopt(_M_TRIM_THRESHOLD, -1)  # -1: never trimmed on free


WORKER_ENVIRONMENT = {"MALLOC_ARENA_MAX": "1", "MALLOC_MMAP_MAX_": "0", "MALLOC_TRIM_THRESHOLD_": str(2**64 - 1)}
"""reuse_freed_memory's policy for a process about to start whose work runs in threads other than the main one (a
Dask worker's tasks): one arena for all threads, so that they too allocate from the heap. Read by glibc at start."""


def release_freed_memory() -> None:
    """Hands what earlier work freed back to the system, so that a long-lived worker's footprint does not creep up
    task after task towards its memory limit."""
    gc.collect()
    libc = _glibc()
    if libc is not None:
        libc.malloc_trim(0)

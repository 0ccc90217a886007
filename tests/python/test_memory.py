# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
"""The allocator's policy for batch processes (pymeshlab_ext.memory), in fresh interpreters."""
import subprocess
import sys

# Page faults of allocating and filling a 200 MB array once one of that size was freed, then the resident set after
# release_freed_memory, in MB.
SCRIPT = """
import resource, sys
import numpy as np
from pymeshlab_ext import memory
if sys.argv[1] == "reuse":
    memory.reuse_freed_memory()
def resident_mb():
    with open("/proc/self/statm") as statm:
        return int(statm.read().split()[1]) * resource.getpagesize() / 2**20
block = np.ones(25_000_000); del block
before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
block = np.ones(25_000_000); del block
faults = resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before
held = resident_mb()
memory.release_freed_memory()
print(faults, held, resident_mb())
"""


def _run(policy: str) -> tuple[int, float, float]:
    out = subprocess.run([sys.executable, "-c", SCRIPT, policy], capture_output=True, text=True, check=True).stdout
    faults, held, released = out.split()
    return int(faults), float(held), float(released)


def test_freed_memory_is_reused_and_handed_back_on_release():
    faults_default, _, _ = _run("default")
    faults_reused, held, released = _run("reuse")
    assert faults_default > 100  # a fresh mapping for the second block, its pages zeroed and faulted in again
    assert faults_reused < faults_default / 10  # the first block's pages, kept
    assert held > 150 and released < held - 150  # kept until released


def test_local_cluster_workers_start_with_the_reuse_policy():
    from distributed import Client

    from pymeshlab_ext import memory, tiles

    def environment():
        import os
        return {name: os.environ.get(name) for name in memory.WORKER_ENVIRONMENT}

    with tiles.local_cluster(1, "1GB") as cluster, Client(cluster) as client:
        (seen,) = client.run(environment).values()
    assert seen == memory.WORKER_ENVIRONMENT

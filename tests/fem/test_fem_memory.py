"""fem.memory: after keep_freed_memory, a freed large array's pages are reused, not faulted in
(and zeroed by the kernel) again. Run in a fresh interpreter: the setting is per process."""

from __future__ import annotations

import json
import platform
import subprocess
import sys

import pytest

SCRIPT = r"""
import json, resource, sys
import numpy as np

SIZE, N = int(sys.argv[2]), int(sys.argv[3])  # doubles per array, arrays per count

def faults(n=N):
    f0 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    for _ in range(n):
        a = np.empty(SIZE)
        a[:] = 1.0
        del a
    return resource.getrusage(resource.RUSAGE_SELF).ru_minflt - f0

out = {"before": faults() if N > 2 else None}  # (not counted for the few large arrays)
if sys.argv[1] == "keep":
    from fem.memory import keep_freed_memory
    out["set"] = keep_freed_memory()
    faults(1)  # the first allocation after the switch maps its pages once
out["after"] = faults()
out["hugepage"] = bool(np._core.multiarray._get_madvise_hugepage())
print(json.dumps(out))
"""


def _run(mode, size=5_000_000, n=8):
    run = subprocess.run(
        [sys.executable, "-c", SCRIPT, mode, str(size), str(n)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 0, run.stderr
    return json.loads(run.stdout)


@pytest.mark.skipif(
    platform.system() != "Linux" or platform.libc_ver()[0] != "glibc", reason="glibc only"
)
def test_freed_memory_is_reused_without_page_faults():
    plain, kept = _run("plain"), _run("keep")  # 40 MB arrays, above glibc's mmap threshold
    assert kept["set"] == {"numpy_hugepage": False, "glibc": True}
    assert not kept["hugepage"] and plain["hugepage"] in (True, False)
    # 8 x 40 MB: the plain process faults every array in again (at least 4 kB pages of 2 MB
    # each: >= 8 * 20 faults); the kept one reuses the pages
    assert plain["after"] >= 8 * 20
    assert kept["after"] <= plain["after"] / 20


@pytest.mark.skipif(
    platform.system() != "Linux" or platform.libc_ver()[0] != "glibc", reason="glibc only"
)
def test_a_freed_block_larger_than_2_gib_stays_mapped():
    """The heap's top is never trimmed: a free block above 2 GiB (SuperLU's factors at 200k
    DOFs and the arrays beside them) is reused, not given back and faulted in again. With
    M_TRIM_THRESHOLD at the int maximum (2 GiB) glibc gave it back at every free."""
    kept = _run("keep", size=290_000_000, n=2)  # 2.32 GB
    # 2.32 GB in 4 kB pages is 566,000 faults per allocation when given back
    assert kept["after"] <= 2 * 1000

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

def faults(n=8):
    f0 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    for _ in range(n):
        a = np.empty(5_000_000)  # 40 MB, above glibc's mmap threshold
        a[:] = 1.0
        del a
    return resource.getrusage(resource.RUSAGE_SELF).ru_minflt - f0

out = {"before": faults()}
if sys.argv[1] == "keep":
    from fem.memory import keep_freed_memory
    out["set"] = keep_freed_memory()
    faults(1)  # the first allocation after the switch maps its pages once
out["after"] = faults()
out["hugepage"] = bool(np._core.multiarray._get_madvise_hugepage())
print(json.dumps(out))
"""


def _run(mode):
    run = subprocess.run(
        [sys.executable, "-c", SCRIPT, mode], capture_output=True, text=True, timeout=120
    )
    assert run.returncode == 0, run.stderr
    return json.loads(run.stdout)


@pytest.mark.skipif(
    platform.system() != "Linux" or platform.libc_ver()[0] != "glibc", reason="glibc only"
)
def test_freed_memory_is_reused_without_page_faults():
    plain, kept = _run("plain"), _run("keep")
    assert kept["set"] == {"numpy_hugepage": False, "glibc": True}
    assert not kept["hugepage"] and plain["hugepage"] in (True, False)
    # 8 x 40 MB: the plain process faults every array in again (at least 4 kB pages of 2 MB
    # each: >= 8 * 20 faults); the kept one reuses the pages
    assert plain["after"] >= 8 * 20
    assert kept["after"] <= plain["after"] / 20

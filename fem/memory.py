r"""Keep the memory a run frees in the process, for the next iteration to reuse.

A Newton iteration allocates and frees the same large arrays every time: the element
matrices, the matrix entries, their condensed and permuted copies, SuperLU's factors, the
material update's outputs (20-30 MB each at 80k DOFs). By default glibc returns such blocks to
the kernel when they are freed (``mmap``/``munmap`` above its threshold, and a trim of the heap's
top), and numpy asks for transparent huge pages on every large array (``madvise``). The kernel
must then zero every page again at the next allocation's first touch, 2 MB at a time: on the
project's 2-core VM ``clear_page_erms`` was 40 % of the CPU time of the FE benchmark
(``perf record``) and the process spent 19 of its 45 s in the kernel.

:func:`keep_freed_memory` turns both off for the calling process: numpy's huge-page advice (its
documented switch, the one the environment variable ``NUMPY_MADVISE_HUGEPAGE=0`` sets at
import), and glibc's ``mmap`` of large blocks and trim of the heap (``mallopt`` with
``M_MMAP_MAX = 0`` and ``M_TRIM_THRESHOLD = -1``, no trim at all: any positive threshold is at
most 2 GiB, less than the free top of the heap at 200k DOFs). The memory the process has freed
then stays mapped, and its resident size stays near its peak. Where the C library is not glibc
only numpy's switch applies. ``BREAKMAT_KEEP_MEMORY=0`` in the environment turns it off. A
:class:`~fem.solver.NewtonSolver` calls it first thing when it is built, and an
:class:`~fem.oedometer.Oedometer` before it builds its bases (so every FE run, ``breakmat
oedometer`` included), and so do the material update's worker processes
(:mod:`fem.update_pool`). Called before the first large arrays, it also spares the set-up the
huge pages' zeroing (``docs/performance.md``).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import functools
import os
import platform

import numpy as np

__all__ = ["ENV", "keep_freed_memory"]

ENV = "BREAKMAT_KEEP_MEMORY"
"""Set to ``0`` to leave the process's allocator as it is."""

_M_TRIM_THRESHOLD = -1
_M_MMAP_MAX = -4
_TRIM = -1  # mallopt(3): "Setting M_TRIM_THRESHOLD to -1 disables trimming completely"


@functools.cache
def keep_freed_memory() -> dict:
    """Keep this process's freed memory mapped (module docstring); once per process. Returns
    what was set: ``{"numpy_hugepage": False, "glibc": True}`` where both applied."""
    done = {}
    if os.environ.get(ENV, "").strip() == "0":
        return done
    core = getattr(np, "_core", None) or getattr(np, "core", None)
    switch = getattr(getattr(core, "multiarray", None), "_set_madvise_hugepage", None)
    if switch is not None:
        switch(False)
        done["numpy_hugepage"] = False
    if platform.system() == "Linux" and platform.libc_ver()[0] == "glibc":
        try:
            libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
            ok = libc.mallopt(_M_MMAP_MAX, 0) == 1 and libc.mallopt(_M_TRIM_THRESHOLD, _TRIM) == 1
        except (OSError, AttributeError):
            ok = False
        done["glibc"] = ok
    return done

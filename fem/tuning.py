r"""The process settings an FE run is tuned for, in one place: applied by the application.

No constructor of :mod:`fem` (nor of :mod:`breakmat`) changes the process it runs in. The
``breakmat`` command applies the settings below around the commands that run the FE host
(``breakmat oedometer``, the FE runs of ``breakmat sweep``); a Python caller who wants what the
command gets enters the context::

    from fem.tuning import process_tuning

    with process_tuning():
        result = fem.run.run(cfg, "results")

Memory (``BREAKMAT_KEEP_MEMORY=0`` leaves it as it is)
    A Newton iteration allocates and frees the same large arrays every time: the element
    matrices, the matrix entries, their condensed and permuted copies, SuperLU's factors, the
    material update's outputs (20-30 MB each at 80k DOFs). By default glibc returns such blocks
    to the kernel when they are freed (``mmap``/``munmap`` above its threshold, and a trim of
    the heap's top), and numpy asks for transparent huge pages on every large array
    (``madvise``); the kernel then zeroes every page again at the next allocation's first touch.
    Inside the context the process keeps the memory it frees: numpy's huge-page advice is off
    (its documented switch, the one ``NUMPY_MADVISE_HUGEPAGE=0`` sets at import), and glibc
    neither maps large blocks on their own nor trims its heap (``mallopt`` with
    ``M_MMAP_MAX = 0`` and ``M_TRIM_THRESHOLD = -1``: no trim at all; any positive threshold
    is at most 2 GiB, less than the heap's free top at 200k DOFs). The resident size stays near
    its peak. Where the C library is not glibc only numpy's switch applies. On exit numpy's
    previous advice is restored and glibc's two options are set back to its documented defaults
    (``M_MMAP_MAX = 65536``, ``M_TRIM_THRESHOLD = 128 KiB``; glibc's dynamic mmap threshold
    stays off once either option has been set, mallopt(3)). Enter the context before the first
    large arrays: it spares the set-up the huge pages' zeroing too.

MKL's threads
    ``KMP_BLOCKTIME=0`` in the environment unless it is set: MKL's OpenMP threads (PARDISO's)
    sleep as soon as a call ends instead of spinning for Intel OpenMP's default 200 ms on the
    cores the material update's worker process and the assembly's second thread need next.
    Intel OpenMP reads it once, when it starts (at the first PARDISO call), so a PARDISO first
    called inside the context keeps it for the process's life; the environment is restored on
    exit. It changes the speed only.

The material update's workers (:mod:`fem.update_pool`) are processes of the pool: a pool
started inside the context tunes its workers' memory the same way, one started outside leaves
them as they are. The measured effect of each setting is in ``docs/performance.md``; every
environment variable the project reads is listed in ``docs/environment.md``.

Two settings are not process tuning, and stay with the code whose answer they fix:

- :func:`one_blas_thread`, OpenBLAS on one thread within each Newton step
  (:meth:`fem.solver.NewtonSolver.solve_step` enters it; ``BREAKMAT_ONE_BLAS_THREAD=0`` leaves
  OpenBLAS alone). OpenBLAS splits its sums (GMRES's inner products and norms) among its
  threads, so its thread count is in the last bits of the answer; with the limit a run gives
  the same bits on any machine's core count, as the bitwise resume and the update pool's
  bitwise split assume. It is scoped: the previous thread count is back when the step returns
  or raises, so it does not change the process. It also keeps OpenBLAS's spinning threads off
  the cores the update's worker and the assembly need.
- MKL's conditional numerical reproducibility, which the PARDISO back end of :mod:`fem.direct`
  asks for (``MKL_CBWR`` or ``BREAKMAT_MKL_REPRODUCIBLE=0`` decide otherwise): without it MKL's factorisation on two threads changes in the last bits from call
  to call, and a resumed run would not be the uninterrupted one. MKL offers it only for the
  whole process and only before its first computation, so it cannot be scoped; it is set when a
  caller asks for a PARDISO back end, never by the import of a module.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import functools
import os
import platform
import threading

import numpy as np

__all__ = [
    "BLAS_ENV",
    "MEMORY_ENV",
    "active",
    "keep_freed_memory",
    "one_blas_thread",
    "process_tuning",
]

MEMORY_ENV = "BREAKMAT_KEEP_MEMORY"
"""Set to ``0`` to leave the process's allocator and numpy's huge-page advice as they are."""

BLAS_ENV = "BREAKMAT_ONE_BLAS_THREAD"
"""Set to ``0`` to leave OpenBLAS's thread count alone during the Newton steps."""

_M_TRIM_THRESHOLD = -1
_M_MMAP_MAX = -4
_TRIM_OFF = -1  # mallopt(3): "Setting M_TRIM_THRESHOLD to -1 disables trimming completely"
_GLIBC_DEFAULTS = ((_M_MMAP_MAX, 65536), (_M_TRIM_THRESHOLD, 128 * 1024))  # mallopt(3)

_lock = threading.Lock()
_depth = 0
_undo: list = []
_applied: dict = {}


def _numpy_hugepage_switch():
    core = getattr(np, "_core", None) or getattr(np, "core", None)
    return getattr(getattr(core, "multiarray", None), "_set_madvise_hugepage", None)


def _mallopt(settings) -> bool:
    """Set glibc's ``mallopt`` options ``settings`` (pairs); False where that is not possible."""
    if platform.system() != "Linux" or platform.libc_ver()[0] != "glibc":
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        return all(libc.mallopt(option, value) == 1 for option, value in settings)
    except (OSError, AttributeError):
        return False


def keep_freed_memory() -> tuple[dict, list]:
    """Apply the memory settings (module docstring) unless ``BREAKMAT_KEEP_MEMORY=0``:
    ``(what was set, undo callables)``. :func:`process_tuning` calls it and undoes it on exit;
    a worker process of :mod:`fem.update_pool` started inside it calls it for its whole life."""
    done, undo = {}, []
    if os.environ.get(MEMORY_ENV, "").strip() == "0":
        return done, undo
    switch = _numpy_hugepage_switch()
    if switch is not None:
        before = switch(False)
        undo.append(lambda: switch(before))
        done["numpy_hugepage"] = False
    if platform.system() == "Linux" and platform.libc_ver()[0] == "glibc":
        done["glibc"] = _mallopt(((_M_MMAP_MAX, 0), (_M_TRIM_THRESHOLD, _TRIM_OFF)))
        if done["glibc"]:
            undo.append(lambda: _mallopt(_GLIBC_DEFAULTS))
    return done, undo


def _apply() -> tuple[dict, list]:
    done, undo = keep_freed_memory()
    if "KMP_BLOCKTIME" not in os.environ:
        os.environ["KMP_BLOCKTIME"] = "0"
        undo.append(lambda: os.environ.pop("KMP_BLOCKTIME", None))
        done["KMP_BLOCKTIME"] = "0"
    return done, undo


@contextlib.contextmanager
def process_tuning():
    """Within the block the process runs with the FE host's settings (module docstring); on
    exit they are undone. Yields what was set, e.g. ``{"numpy_hugepage": False, "glibc":
    True, "KMP_BLOCKTIME": "0"}`` (empty where nothing applied). Nested and concurrent entries
    share one application: the settings are applied at the first entry and undone at the
    last exit."""
    global _depth
    with _lock:
        if _depth == 0:
            done, undo = _apply()
            _applied.clear()
            _applied.update(done)
            _undo[:] = undo
        _depth += 1
    try:
        yield dict(_applied)
    finally:
        with _lock:
            _depth -= 1
            if _depth == 0:
                for step in reversed(_undo):
                    step()
                _undo.clear()
                _applied.clear()


def active() -> bool:
    """True while the process is inside :func:`process_tuning`."""
    return _depth > 0


@functools.cache
def _openblas():
    """threadpoolctl's selection of the OpenBLAS libraries loaded now (None if there are none);
    found once per process: ``fem`` imports scipy's sparse and dense linear algebra, so both
    wheels' OpenBLAS are loaded before the first Newton step."""
    from threadpoolctl import ThreadpoolController

    found = ThreadpoolController().select(internal_api="openblas")
    return found if len(found.lib_controllers) else None


@contextlib.contextmanager
def one_blas_thread():
    """Within the block every loaded OpenBLAS computes on one thread, unless
    ``BREAKMAT_ONE_BLAS_THREAD=0``; the previous count is restored after it (module docstring:
    why this is the solver's, not process tuning). MKL's threads and a BLAS other than OpenBLAS
    are not touched. Entering it costs tens of microseconds once the libraries are found."""
    found = None if os.environ.get(BLAS_ENV, "").strip() == "0" else _openblas()
    with contextlib.nullcontext() if found is None else found.limit(limits=1):
        yield

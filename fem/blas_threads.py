r"""numpy's and scipy's OpenBLAS on one thread while the FE host iterates.

The FE host runs its own parallelism: the material update on worker processes
(:mod:`fem.update_pool`), the assembly on threads (:mod:`fem.assembly`), PARDISO on MKL's
threads. OpenBLAS, which the numpy and scipy wheels bundle and which starts one thread per
core, only sees vector operations in a Newton iteration (the Gram-Schmidt products and norms of
GMRES, the residual norms), long enough on 200k unknowns for it to run them on every core. Its
threads then spin for a while after each call and take the cores the other workers need. On
the 200k-DOF Coulomb ring one GMRES solve of two iterations with PARDISO's substitution took
160-210 ms with OpenBLAS on two threads and 105-109 ms on one; the substitution alone took
27-34 ms either way.

:func:`one_blas_thread` limits every OpenBLAS loaded in the process to one thread within its
``with`` block (through threadpoolctl, 26 microseconds per entry once the libraries are
found) and restores the previous count after it; :meth:`fem.solver.NewtonSolver.solve_step`
runs inside it, so every Newton iteration of a run or of a caller's script does. MKL, whose
threads PARDISO uses, is not touched; nor is a BLAS other than OpenBLAS (an MKL-linked numpy
keeps its threads). ``BREAKMAT_ONE_BLAS_THREAD=0`` in the environment leaves OpenBLAS as it
is.

The limit also takes OpenBLAS's thread count out of the answer: its sums (GMRES's inner
products and norms) are split among its threads, so the same run on OpenBLAS's one and two
threads differed in the last bits (the 80k-DOF Coulomb run of ``breakmat oedometer``: every
displacement and stress of the last VTU file, relative differences about 1e-15).
"""

from __future__ import annotations

import contextlib
import functools
import os

__all__ = ["ENV", "one_blas_thread"]

ENV = "BREAKMAT_ONE_BLAS_THREAD"
"""Set to ``0`` to leave OpenBLAS's thread count alone."""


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
    """Within the block, every loaded OpenBLAS computes on one thread (module docstring)."""
    found = None if os.environ.get(ENV, "").strip() == "0" else _openblas()
    with contextlib.nullcontext() if found is None else found.limit(limits=1):
        yield

r"""The direct back ends of the Newton corrections' linear solves.

Each is a :class:`fem.linear.LinearSolver` (``solve(A, b, atol)`` to round-off, ``atol``
ignored); those that are also :class:`fem.linear.DirectSolver` (``factorize(A) ->``
:class:`~fem.linear.Factorisation` and a refactorisation rule ``refactor``) can be kept as the
preconditioner of GMRES (:class:`fem.linalg.ReusedFactorisation`): scipy's SuperLU on a
fill-reducing ordering kept per pattern (:class:`SuperLU`), MKL PARDISO (:class:`Pardiso`),
MUMPS (:class:`Mumps`); UMFPACK (:class:`Umfpack`) solves afresh. :mod:`fem.linalg` names them
(``LINEAR_SOLVERS``) and holds the iterative layer.
"""

from __future__ import annotations

import ctypes
import os
import time
import weakref

import numpy as np
from scipy.sparse import csc_matrix, csr_matrix
from scipy.sparse.linalg import splu

from .linear import Factorisation, LinearSolverDefaults, NewtonFailure
from .ordering import SymmetricPermutation, fill_ordering
from .sparsity import PatternTracker

__all__ = ["Mumps", "Pardiso", "SuperLU", "Umfpack"]


class SuperLU(LinearSolverDefaults):
    r"""scipy's SuperLU on the matrix ordered once per sparsity pattern.

    scipy does not expose SuperLU's symbolic factorisation, but the costly part of it, the
    fill-reducing ordering, depends only on the pattern: :func:`fem.ordering.fill_ordering`
    (METIS nested dissection on :math:`A + A^T`, or SuperLU's minimum degree without pymetis)
    runs once per pattern, and every tangent is factorised as :math:`P A P^T` with
    ``permc_spec="NATURAL"`` and SuperLU's partial pivoting (diagonal pivots, as a rule, for
    these tangents), gathered into CSC storage by one precomputed index map.
    ``ordering="superlu"`` leaves the ordering to SuperLU at every factorisation
    (``MMD_AT_PLUS_A``: minimum degree on :math:`A^T + A`; the CSR arrays read as CSC, i.e.
    the transpose, factorised without a copy and solved with ``trans="T"``).
    ``ordering_seconds`` is the wall time spent in the kept orderings.
    """

    name = "superlu"
    refactor = (15, 24)
    """``(refactor_iterations, refactor_budget)`` of :class:`~fem.linalg.ReusedFactorisation`
    for this back end (see :data:`~fem.linalg.REFACTOR_BUDGET`): the budget is about what one
    SuperLU factorisation costs in GMRES iterations on the FE default's meshes
    (``docs/performance.md``, "fem.direct: the figures behind its settings")."""

    def __init__(self, ordering: str = "auto"):
        if ordering not in ("auto", "metis", "mmd", "superlu"):
            raise ValueError(
                f"SuperLU ordering must be 'auto', 'metis', 'mmd' or 'superlu'; got {ordering!r}"
            )
        self.ordering = ordering
        self.ordering_seconds = 0.0  # wall time spent ordering (once per pattern)
        self._pattern = PatternTracker()
        self._perm = None

    def _permutation(self, A: csr_matrix) -> SymmetricPermutation:
        if self._pattern.changed(A):
            t0 = time.perf_counter()
            self._perm = SymmetricPermutation(A, fill_ordering(A, self.ordering))
            self.ordering_seconds += time.perf_counter() - t0
        return self._perm

    def factorize(self, A: csr_matrix) -> Factorisation:
        r"""A new factorisation of ``A``: its solve of :math:`A\,x = b` to round-off."""
        A = csr_matrix(A)
        if not A.has_sorted_indices:
            A.sort_indices()
        try:
            if self.ordering == "superlu":
                At = csc_matrix((A.data, A.indices, A.indptr), shape=A.shape[::-1])
                lu = splu(At, permc_spec="MMD_AT_PLUS_A")

                def transposed(b):
                    return lu.solve(b, trans="T")

                return Factorisation(transposed, transposed)
            P = self._permutation(A)
            lu = splu(P.matrix(A), permc_spec="NATURAL")
        except RuntimeError as exc:  # "Factor is exactly singular"
            raise NewtonFailure(f"singular tangent stiffness ({exc})") from exc
        p = P.perm

        def solve(b):
            x = np.empty_like(b)
            x[p] = lu.solve(b[p])
            return x

        return Factorisation(solve, solve)

    def solve(self, A: csr_matrix, b: np.ndarray, atol: float) -> np.ndarray:
        return self.factorize(A).solve(b)

    def reset(self):
        """The numerical factorisation is not kept; the ordering is."""


class Pardiso(LinearSolverDefaults):
    r"""MKL PARDISO (real non-symmetric, ``mtype = 11``), the MKL that pypardiso loads.

    Phase 11 (METIS nested-dissection ordering, ``iparm(2) = 2``, and symbolic factorisation)
    runs once per sparsity pattern, phase 22 (numerical LU with static pivoting, pivots below
    :math:`10^{-13}\,\|A\|` perturbed, ``iparm(10) = 13``) once per tangent, phase 33 (forward
    and backward substitution) per right-hand side. Scaling and weighted matching
    (``iparm(11) = iparm(13) = 0``, where PARDISO's non-symmetric default is 1) are off: they
    are computed in phase 11 from the values of the first matrix, so a resumed run, which
    analyses the checkpoint's kept tangent instead, would factorise differently; without them
    phase 11 depends on the pattern alone. The numerical factorisation is PARDISO's two-level
    algorithm (``iparm(24) = 1``, which needs the nested dissection ordering): on the FE
    tangents its substitution is about twice as fast as the classic algorithm's
    (``iparm(24) = 0``), its factorisation as fast, with the same residual. The "improved"
    two-level algorithm (``iparm(24) = 10``) is not used: on small matrices its substitution
    can leave residuals of the order of :math:`\|b\|` or overflow, and PARDISO reports no
    error. The tangents here have a positive definite symmetric part, so elimination in the
    ordering's sequence needs no pivoting. PARDISO is called here directly rather than through
    ``pypardiso.PyPardisoSolver._call_pardiso``, for two settings pypardiso does not make:

    - zero-based indexing (``iparm(35) = 1``): the CSR arrays are passed as they are, where
      pypardiso copies both index arrays, shifted by one, at every call;
    - iterative refinement only where it is needed. PARDISO's defaults, which pypardiso
      takes, refine twice at every solve (``iparm(8) = 2``): three substitutions and two
      products with :math:`A`. The preconditioner of GMRES, which iterates on the exact
      tangent, needs none (``solve.precondition``: one forward and backward substitution,
      ``iparm(8) = 0``); the direct solve (``solve``) checks the residual of the substitution
      and refines twice when it exceeds ``refine_rtol`` :math:`\|b\|` (``1e-12``): static
      pivoting can lose accuracy without perturbing a pivot (a pivot tiny against its row).

    Reproducibility: on more than one thread MKL's factorisation and substitution change in
    the last bits from call to call, which would make a run, and a resumed run, differ in the
    last bits from the same run repeated. So the first instance switches MKL to conditional
    numerical reproducibility (``MKL_CBWR_AUTO``), unless the environment chose a mode
    (``MKL_CBWR``) or ``BREAKMAT_MKL_REPRODUCIBLE=0`` trades it for speed; ``reproducible``
    says whether it is on. It is the one process-wide setting a library object makes: MKL
    offers it only for the whole process and only before its first computation, and the
    answer's bits depend on it (:mod:`fem.tuning`: why it is not process tuning). With the
    two-level algorithm it costs little.

    MKL threads: ``MKL_NUM_THREADS`` (default: all cores). Inside
    :func:`fem.tuning.process_tuning` (``breakmat oedometer``) they sleep as soon as a call ends
    (``KMP_BLOCKTIME=0``). The factorisation's memory is released (phase -1) when the solver is
    garbage-collected. ``ordering_seconds`` is the wall time spent in phase 11. The figures
    behind these settings: ``docs/performance.md``, "fem.direct: the figures behind its
    settings".
    """

    name = "pardiso"
    refactor = (4, 12)
    """``(refactor_iterations, refactor_budget)`` of :class:`~fem.linalg.ReusedFactorisation`:
    MKL's factorisation costs fewer GMRES iterations than SuperLU's, so a kept one is replaced
    sooner. On a grid (iterations 2-15, budgets 4-32 or none) replayed on recorded Newton
    matrices of the Coulomb ring the rule is the best at 80k DOFs and within a few percent of
    the best at 200k (``docs/performance.md``, "fem.direct: the figures behind its
    settings")."""

    def __init__(self):
        try:
            from pypardiso import PyPardisoSolver
        except ImportError as exc:
            raise ValueError(
                "solver.linear = 'pardiso' needs pypardiso (pip install 'breakmat[pardiso]'), "
                f"which is not installed ({exc}); use linear = 'superlu-reuse-run'"
            ) from exc
        loader = PyPardisoSolver(mtype=11)  # finds and loads MKL's mkl_rt, declares argtypes
        self.reproducible = _reproducible(loader.libmkl)
        self._pardiso = loader._mkl_pardiso
        self._pt = np.zeros(64, dtype=loader.pt.dtype)  # PARDISO's internal handle
        self.iparm = np.zeros(64, dtype=np.int32)
        for i, v in (
            (1, 1),
            (2, 2),
            (8, 0),
            (10, 13),
            (11, 0),
            (13, 0),
            (18, -1),
            (24, 1),
            (35, 1),
        ):
            self.iparm[i - 1] = v  # iparm(i), one-based as in MKL's manual
        self._pattern = PatternTracker()
        self._release = None
        self.ordering_seconds = 0.0  # wall time of phase 11 (once per pattern)
        self.refine_rtol = 1e-12

    def _call(self, phase: int, A, b):
        x, error = _pardiso_call(self._pardiso, self._pt, self.iparm, phase, A, b)
        if error != 0:
            raise NewtonFailure(f"PARDISO phase {phase} failed with error {error}")
        return x

    def _csr(self, A) -> csr_matrix:
        A = csr_matrix(A)
        if not A.has_sorted_indices:
            A.sort_indices()
        if A.indptr.dtype != np.int32 or A.indices.dtype != np.int32:
            A = csr_matrix((A.data, A.indices.astype(np.int32), A.indptr.astype(np.int32)), A.shape)
        if A.data.dtype != np.float64 or not A.data.flags.c_contiguous:
            A = csr_matrix((np.ascontiguousarray(A.data, np.float64), A.indices, A.indptr), A.shape)
        return A

    def factorize(self, A: csr_matrix) -> Factorisation:
        r"""A new numerical factorisation of ``A`` (the symbolic one is redone only when the
        pattern changed): its solve, refined where needed, and its plain substitution."""
        A = self._csr(A)
        dummy = np.zeros(A.shape[0])
        if self._pattern.changed(A):
            self._free()
            t0 = time.perf_counter()
            self._call(11, A, dummy)
            self.ordering_seconds += time.perf_counter() - t0
            self._release = weakref.finalize(
                self, _pardiso_free, self._pardiso, self._pt, self.iparm, A.shape[0]
            )
        self._call(22, A, dummy)

        def substitute(b):
            return self._call(33, A, np.ascontiguousarray(b, dtype=np.float64))

        def solve(b):
            x = substitute(b)
            if np.linalg.norm(b - A @ x) > self.refine_rtol * np.linalg.norm(b):
                self.iparm[7] = 2  # two steps of PARDISO's iterative refinement
                try:
                    x = substitute(b)
                finally:
                    self.iparm[7] = 0
            return x

        return Factorisation(solve, substitute)

    @property
    def perturbed_pivots(self) -> int:
        """Pivots the last factorisation perturbed (``iparm(14)``)."""
        return int(self.iparm[13])

    def solve(self, A, b, atol):
        return self.factorize(A).solve(b)

    def reset(self):
        """The numerical factorisation is overwritten by the next one; the analysis is kept."""

    def _free(self):
        if self._release is not None:
            self._release()
            self._release = None


# mkl_service.h: the option MKL_CBWR_BRANCH, and the branches MKL_CBWR_BRANCH_OFF (no
# reproducibility, the default) and MKL_CBWR_AUTO
_MKL_CBWR_BRANCH = 1
_MKL_CBWR_BRANCH_OFF = 1
_MKL_CBWR_AUTO = 2


def _reproducible(libmkl) -> bool:
    """Ask MKL for conditional numerical reproducibility (``MKL_CBWR_AUTO``: the same results
    from run to run on the same machine and thread count) unless ``MKL_CBWR`` is set in the
    environment or ``BREAKMAT_MKL_REPRODUCIBLE=0``; True when a reproducible mode is in
    force."""
    get, set_ = libmkl.MKL_CBWR_Get, libmkl.MKL_CBWR_Set  # the C (by-value) entry points
    get.restype = set_.restype = ctypes.c_int
    get.argtypes = set_.argtypes = [ctypes.c_int]
    ask = "MKL_CBWR" not in os.environ and os.environ.get("BREAKMAT_MKL_REPRODUCIBLE") != "0"
    if ask and get(_MKL_CBWR_BRANCH) == _MKL_CBWR_BRANCH_OFF:
        set_(_MKL_CBWR_AUTO)  # fails (and leaves it off) once MKL has computed in another mode
    return get(_MKL_CBWR_BRANCH) not in (0, _MKL_CBWR_BRANCH_OFF)


def _pardiso_call(pardiso, pt, iparm, phase: int, A, b):
    """One call of MKL's ``pardiso`` (``mtype = 11``, one right-hand side, zero-based CSR
    ``A``): returns ``(x, error)``."""
    i32 = ctypes.POINTER(ctypes.c_int32)
    x = np.zeros_like(b)
    error = ctypes.c_int32(0)
    pardiso(
        pt.ctypes.data_as(ctypes.POINTER(np.ctypeslib.as_ctypes_type(pt.dtype))),
        ctypes.byref(ctypes.c_int32(1)),  # maxfct
        ctypes.byref(ctypes.c_int32(1)),  # mnum
        ctypes.byref(ctypes.c_int32(11)),  # mtype: real non-symmetric
        ctypes.byref(ctypes.c_int32(phase)),
        ctypes.byref(ctypes.c_int32(A.shape[0])),
        A.data.ctypes.data_as(ctypes.c_void_p),
        A.indptr.ctypes.data_as(i32),
        A.indices.ctypes.data_as(i32),
        None,  # perm: not used
        ctypes.byref(ctypes.c_int32(1)),  # nrhs
        iparm.ctypes.data_as(i32),
        ctypes.byref(ctypes.c_int32(0)),  # msglvl: silent
        b.ctypes.data_as(ctypes.c_void_p),
        x.ctypes.data_as(ctypes.c_void_p),
        ctypes.byref(error),
    )
    return x, error.value


def _pardiso_free(pardiso, pt, iparm, n: int) -> None:
    """PARDISO phase -1: release all of its memory for the handle ``pt``."""
    empty = csr_matrix((n, n))
    _pardiso_call(pardiso, pt, iparm, -1, empty, np.zeros(n))


class Mumps(LinearSolverDefaults):
    """MUMPS (sequential, METIS ordering) through python-mumps.

    The analysis (ordering and symbolic factorisation) runs once per sparsity pattern; every
    tangent then gets a numerical factorisation that reuses it. ``ordering_seconds`` is the
    wall time spent in the analyses.
    """

    name = "mumps"
    refactor = SuperLU.refactor  # not measured apart: SuperLU's rule

    def __init__(self):
        try:
            import mumps
        except ImportError as exc:
            raise ValueError(
                "solver.linear = 'mumps' needs python-mumps (pip install 'breakmat[mumps]', "
                "which builds against the system's MUMPS, e.g. apt install libmumps-seq-dev), "
                f"which is not installed ({exc}); use linear = 'superlu-reuse-run'"
            ) from exc
        self._mumps = mumps
        self._ctx = mumps.Context()
        self._pattern = PatternTracker()
        self.ordering_seconds = 0.0  # wall time of the analyses (once per pattern)

    def factorize(self, A: csr_matrix) -> Factorisation:
        r"""A new numerical factorisation of ``A`` (the analysis is redone only when the
        pattern changed)."""
        try:
            if self._pattern.changed(A):
                t0 = time.perf_counter()
                self._ctx.analyze(A, ordering="metis")
                self.ordering_seconds += time.perf_counter() - t0
            self._ctx.factor(A, ordering="metis", reuse_analysis=True)
        except self._mumps.MUMPSError as exc:
            raise NewtonFailure(f"MUMPS factorisation failed: {exc}") from exc
        return Factorisation(self._ctx.solve, self._ctx.solve)

    def solve(self, A, b, atol):
        return self.factorize(A).solve(b)

    def reset(self):
        """The numerical factorisation is overwritten by the next one; the analysis is kept."""


class Umfpack(LinearSolverDefaults):
    """UMFPACK (SuiteSparse) through scikit-umfpack."""

    name = "umfpack"

    def __init__(self):
        try:
            import scikits.umfpack as umfpack
        except ImportError as exc:
            raise ValueError(
                "solver.linear = 'umfpack' needs scikit-umfpack (pip install scikit-umfpack, which "
                f"builds against SuiteSparse), which cannot be imported ({exc}); use linear = "
                "'superlu-reuse-run'"
            ) from exc
        self._umfpack = umfpack

    def solve(self, A, b, atol):
        import warnings

        with warnings.catch_warnings():
            # scikit-umfpack reports a singular matrix as a warning and returns inf/nan
            warnings.simplefilter("error")
            try:
                return self._umfpack.spsolve(A.tocsc(), b)
            except (RuntimeError, Warning) as exc:
                raise NewtonFailure(f"UMFPACK failed: {exc}") from exc

r"""Linear solves of the Newton corrections: the free-DOF split and the solver back ends.

The correction solves :math:`K_{ff}\,\delta u_f = r_f - K_{fc}\,\delta u_c` on the free
DOFs (:class:`Condensation`). Back ends (:data:`LINEAR_SOLVERS`, chosen by ``[solver] linear``):

- direct, a fresh factorisation of every tangent: ``"superlu"`` (scipy), ``"pardiso"`` (MKL
  PARDISO through pypardiso, the extra ``pardiso``), ``"mumps"`` (MUMPS through
  python-mumps, the extra ``mumps``, which builds against the system's libmumps) and
  ``"umfpack"`` (scikit-umfpack). PARDISO and MUMPS do the symbolic analysis (fill-reducing
  ordering, METIS) once per sparsity pattern, i.e. once per run, and only the numerical
  factorisation per tangent; scipy's SuperLU cannot keep a symbolic factorisation, but the
  fill-reducing ordering it would recompute is kept per pattern here (:mod:`fem.ordering`);
- ``"<direct>-reuse-run"`` (``"superlu-reuse-run"``, ``"pardiso-reuse-run"``,
  ``"mumps-reuse-run"``, :class:`ReusedFactorisation`): a kept factorisation of an earlier
  tangent preconditions GMRES (:func:`fgmres`) on the exact current tangent, across Newton
  iterations and steps, refactorised when GMRES slows down or a step is cut;
  ``"<direct>-reuse"``: the same, with a new factorisation at every step's predictor;
- ``"amg"``: pyamg smoothed aggregation as preconditioner of CG or GMRES.

A direct back end solves to round-off; an iterative one is an inexact Newton step that stops at
the absolute residual :math:`\|b - K_{ff}\,x\| \le a` it is given (:func:`solve_condensed`,
:math:`a = c\,\max(\eta\,\min(\|b\|, s),\ a_0)` with the back end's ``tolerance_factor``
:math:`c`, the forcing term :math:`\eta` and the floor :math:`a_0` of :mod:`fem.solver`).

The default, ``"auto"``, is ``"pardiso-reuse-run"`` where pypardiso is installed (a
dependency of the package on x86-64, where MKL has wheels) and ``"superlu-reuse-run"``
elsewhere (:data:`AUTO_ORDER`, :func:`auto_linear_solver`). On this project's benchmark
(``tests/benchmarks/bench_fem_scaling.py``, ``docs/performance.md``) ``"pardiso-reuse-run"``
was the fastest back end on the smooth and on the Coulomb ring, ``"superlu-reuse-run"`` the
fastest of those that need scipy alone. A run with either, interrupted or not, is reproducible
bit for bit: the checkpoint keeps the matrix whose factorisation the run keeps
(:meth:`ReusedFactorisation.kept`), and a resumed run factorises it again with the same
ordering. SuperLU's fill-reducing ordering is computed once per sparsity pattern
(:mod:`fem.ordering`: METIS nested dissection).
Every back end has ``reset()``, which drops a kept numerical factorisation (the Newton solver
calls it when a step is cut) and keeps the symbolic analysis.
"""

from __future__ import annotations

import functools
import math
import os
import time
import weakref

import numpy as np
from scipy.linalg import solve_triangular
from scipy.sparse import csc_matrix, csr_matrix
from scipy.sparse.linalg import splu

from fem.ordering import SymmetricPermutation, fill_ordering
from fem.sparsity import Condensation, _Pattern

__all__ = [
    "LINEAR_SOLVERS",
    "NewtonFailure",
    "ReusedFactorisation",
    "auto_linear_solver",
    "available_linear_solvers",
    "fgmres",
    "linear_solver",
    "solve_condensed",
]


class NewtonFailure(RuntimeError):
    """One Newton attempt failed (no convergence, or a linear solve failed): the step is cut.
    ``residuals`` holds the attempt's residual history (N)."""

    def __init__(self, message: str, residuals=()):
        super().__init__(message)
        self.residuals = list(residuals)


class _SuperLU:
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
    """``(refactor_iterations, refactor_budget)`` of :class:`ReusedFactorisation` for this back
    end (see :data:`REFACTOR_BUDGET`): one factorisation costs about 17 GMRES iterations at 80k
    DOFs (0.49 s against 29 ms per iteration) and 22 at 200k."""

    def __init__(self, ordering: str = "auto"):
        if ordering not in ("auto", "metis", "mmd", "superlu"):
            raise ValueError(
                f"SuperLU ordering must be 'auto', 'metis', 'mmd' or 'superlu'; got {ordering!r}"
            )
        self.ordering = ordering
        self.ordering_seconds = 0.0  # wall time spent ordering (once per pattern)
        self._pattern = _Pattern()
        self._perm = None

    def _permutation(self, A: csr_matrix) -> SymmetricPermutation:
        if self._pattern.changed(A):
            t0 = time.perf_counter()
            self._perm = SymmetricPermutation(A, fill_ordering(A, self.ordering))
            self.ordering_seconds += time.perf_counter() - t0
        return self._perm

    def factorize(self, A: csr_matrix):
        r"""A function ``b -> x`` that solves :math:`A\,x = b` with a new factorisation of ``A``."""
        A = csr_matrix(A)
        if not A.has_sorted_indices:
            A.sort_indices()
        try:
            if self.ordering == "superlu":
                At = csc_matrix((A.data, A.indices, A.indptr), shape=A.shape[::-1])
                lu = splu(At, permc_spec="MMD_AT_PLUS_A")
                return lambda b: lu.solve(b, trans="T")
            P = self._permutation(A)
            lu = splu(P.matrix(A), permc_spec="NATURAL")
        except RuntimeError as exc:  # "Factor is exactly singular"
            raise NewtonFailure(f"singular tangent stiffness ({exc})") from exc
        p = P.perm

        def solve(b):
            x = np.empty_like(b)
            x[p] = lu.solve(b[p])
            return x

        return solve

    def solve(self, A: csr_matrix, b: np.ndarray, atol: float) -> np.ndarray:
        return self.factorize(A)(b)

    def reset(self):
        """The numerical factorisation is not kept; the ordering is."""


class _Pardiso:
    r"""MKL PARDISO (real non-symmetric, ``mtype = 11``), the MKL that pypardiso loads.

    Phase 11 (METIS nested-dissection ordering, ``iparm(2) = 2``, and symbolic factorisation)
    runs once per sparsity pattern, phase 22 (numerical LU with static pivoting, pivots below
    :math:`10^{-13}\,\|A\|` perturbed, ``iparm(10) = 13``) once per tangent, phase 33 (forward
    and backward substitution) per right-hand side. Scaling and weighted matching
    (``iparm(11) = iparm(13) = 0``, where PARDISO's non-symmetric default is 1) are off: they
    are computed in phase 11 from the values of the first matrix, so a resumed run, which
    analyses the checkpoint's kept tangent instead, would factorise differently; without them
    phase 11 depends on the pattern alone. The tangents here have a positive definite
    symmetric part, so elimination in the ordering's sequence needs no pivoting (on the 80k
    Coulomb tangents: the same 13.4 million entries in the factors, the substitution's
    residual :math:`3.7\cdot10^{-15}\,\|b\|`). PARDISO is called here directly rather than
    through ``pypardiso.PyPardisoSolver._call_pardiso``, for two settings pypardiso does not
    make:

    - zero-based indexing (``iparm(35) = 1``): the CSR arrays are passed as they are, where
      pypardiso copies both index arrays, shifted by one, at every call (2.5 million entries
      at 80k DOFs);
    - iterative refinement only where it is needed. PARDISO's defaults, which pypardiso
      takes, refine twice at every solve (``iparm(8) = 2``): three substitutions and two
      products with :math:`A`, 41-54 ms against 10-13 ms for one substitution at 80k DOFs.
      The preconditioner of GMRES, which iterates on the exact tangent, needs none
      (``solve.precondition``: one forward and backward substitution, ``iparm(8) = 0``); the
      direct solve (``solve``) checks the residual of the substitution and refines twice when
      it exceeds ``refine_rtol`` :math:`\|b\|` (``1e-12``). Static pivoting can lose accuracy
      without perturbing a pivot: on a test matrix with a pivot of :math:`5\cdot10^{-14}` of
      its row the substitution left :math:`3.5\cdot10^{-5}\,\|b\|` with ``iparm(14) = 0``,
      the refinement :math:`8\cdot10^{-15}\,\|b\|`; on the tangents of the Coulomb ring the
      substitution alone leaves :math:`4\cdot10^{-15}\,\|b\|`.

    Reproducibility: on two threads, MKL's factorisation and substitution change in the last
    bits from call to call (on a 22,500-unknown test matrix, 1 to 5 of 6 refactorisations and
    up to 8 of 15 substitutions of one right-hand side differed), which would make a run, and
    a resumed run, differ in the last bits from the same run repeated. So the first instance
    switches MKL to conditional numerical reproducibility (``MKL_CBWR_AUTO``), unless the
    environment chose a mode (``MKL_CBWR``) or ``BREAKMAT_MKL_REPRODUCIBLE=0`` trades it for
    speed; ``reproducible`` says whether it is on. It costs the substitution (28-31 ms against
    11-14 ms at 80k DOFs), not the factorisation (0.13-0.15 s). Newton iterations on the
    Coulomb ring, ``pardiso-reuse-run`` (``docs/performance.md``): 307 ms at 80k DOFs and
    1038 ms at 200k reproducible, 998 ms at 200k with one MKL thread (also reproducible),
    810 ms at 200k not reproducible.

    MKL threads: ``MKL_NUM_THREADS`` (default: all cores); they sleep as soon as a call ends
    (``KMP_BLOCKTIME=0`` unless set: Intel OpenMP's 200 ms of spinning took the core that the
    material update's worker needs next, 53-55 against 34-50 ms per update at 20k DOFs on the
    Coulomb ring, three rounds each). The factorisation's memory is
    released (phase -1) when the solver is garbage-collected. ``ordering_seconds`` is the wall
    time spent in phase 11.
    """

    name = "pardiso"
    refactor = (4, 12)
    """``(refactor_iterations, refactor_budget)`` of :class:`ReusedFactorisation`: MKL's
    factorisation on two threads costs about 4 GMRES iterations at 80k DOFs (0.15-0.18 s
    against about 40 ms per iteration, reproducible) and 7 at 200k, so a kept one is replaced
    sooner than SuperLU's. Replayed on 29 recorded Newton matrices of the 80k Coulomb ring,
    (4, 12) costs 153 ms per solve, the best rule found 150, (15, 24) 197 and a fresh
    factorisation of every tangent 185."""

    def __init__(self):
        # MKL's OpenMP threads sleep as soon as a call ends (Intel OpenMP's default is to spin
        # for 200 ms, on the core the update's worker process and the assembly's second thread
        # need next); read when Intel OpenMP starts, i.e. at the first PARDISO call
        os.environ.setdefault("KMP_BLOCKTIME", "0")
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
        for i, v in ((1, 1), (2, 2), (8, 0), (10, 13), (11, 0), (13, 0), (18, -1), (35, 1)):
            self.iparm[i - 1] = v  # iparm(i), one-based as in MKL's manual
        self._pattern = _Pattern()
        self._A = None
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

    def factorize(self, A: csr_matrix):
        r"""A function ``b -> x`` that solves :math:`A\,x = b` with a new numerical factorisation
        of ``A`` (the symbolic one is redone only when the pattern changed)."""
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
        self._A = A  # phase 33 reads A for an iterative refinement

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

        solve.precondition = substitute
        return solve

    @property
    def perturbed_pivots(self) -> int:
        """Pivots the last factorisation perturbed (``iparm(14)``)."""
        return int(self.iparm[13])

    def solve(self, A, b, atol):
        return self.factorize(A)(b)

    def reset(self):
        """The numerical factorisation is overwritten by the next one; the analysis is kept."""
        self._A = None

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
    import ctypes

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
    import ctypes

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


class _Mumps:
    """MUMPS (sequential, METIS ordering) through python-mumps.

    The analysis (ordering and symbolic factorisation) runs once per sparsity pattern; every
    tangent then gets a numerical factorisation that reuses it. ``ordering_seconds`` is the
    wall time spent in the analyses.
    """

    name = "mumps"
    refactor = _SuperLU.refactor  # not measured apart: SuperLU's rule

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
        self._pattern = _Pattern()
        self.ordering_seconds = 0.0  # wall time of the analyses (once per pattern)

    def factorize(self, A: csr_matrix):
        r"""A function ``b -> x`` that solves :math:`A\,x = b` with a new numerical factorisation
        of ``A`` (the analysis is redone only when the pattern changed)."""
        try:
            if self._pattern.changed(A):
                t0 = time.perf_counter()
                self._ctx.analyze(A, ordering="metis")
                self.ordering_seconds += time.perf_counter() - t0
            self._ctx.factor(A, ordering="metis", reuse_analysis=True)
        except self._mumps.MUMPSError as exc:
            raise NewtonFailure(f"MUMPS factorisation failed: {exc}") from exc
        return self._ctx.solve

    def solve(self, A, b, atol):
        return self.factorize(A)(b)

    def reset(self):
        """The numerical factorisation is overwritten by the next one; the analysis is kept."""


class _Umfpack:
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

    def reset(self):
        """Nothing is kept between solves."""


class _AMG:
    r"""Krylov solver preconditioned by pyamg's smoothed aggregation (one V-cycle).

    The near-null space given to the aggregation is the two translations (u_r, u_z) restricted
    to the free DOFs. The tangent of a breaking material is not symmetric (the Shen-Liu
    consistent tangent: :math:`\|\mathbb{D} - \mathbb{D}^T\| / \|\mathbb{D}\|` about 0.2 when
    breaking), so CG does not apply in general: CG is used when :math:`K_{ff}` is symmetric to
    round-off, restarted GMRES otherwise. The iteration stops at
    :math:`\|b - K x\| \le \max(\eta\,\|b\|,\ a)` with the forcing terms handed in by the
    Newton solver (see :meth:`NewtonSolver.solve_step`).
    """

    name = "amg"
    tolerance_factor = 1.0

    def __init__(self, maxiter: int = 500):
        try:
            import pyamg
        except ImportError as exc:
            raise ValueError(
                "solver.linear = 'amg' needs pyamg (pip install 'breakmat[amg]'), which cannot be "
                f"imported ({exc}); use linear = 'superlu-reuse-run'"
            ) from exc
        self._pyamg = pyamg
        self.maxiter = maxiter
        self.near_null = None
        self.iterations: list[int] = []

    def solve(self, A, b, atol):
        from scipy.sparse.linalg import cg, gmres

        if not np.any(b):
            return np.zeros_like(b)

        asym = abs(A - A.T).max()
        symmetric = asym <= 1e-12 * abs(A).max()
        ml = self._pyamg.smoothed_aggregation_solver(
            A,
            B=self.near_null,
            symmetry="symmetric" if symmetric else "nonsymmetric",
        )
        M = ml.aspreconditioner(cycle="V")
        count = [0]

        def cb(_):
            count[0] += 1

        if symmetric:
            x, info = cg(A, b, rtol=0.0, atol=atol, M=M, maxiter=self.maxiter, callback=cb)
        else:
            x, info = gmres(
                A,
                b,
                rtol=0.0,
                atol=atol,
                M=M,
                restart=50,
                maxiter=self.maxiter,
                callback=cb,
                callback_type="pr_norm",
            )
        self.iterations.append(count[0])
        if info != 0:
            res = float(np.linalg.norm(b - A @ x))
            raise NewtonFailure(
                f"AMG-preconditioned {'CG' if symmetric else 'GMRES'} did not reach "
                f"|b - Kx| <= {atol:.3e} in {self.maxiter} "
                f"iterations (residual {res:.3e}, info {info})"
            )
        return x

    def reset(self):
        """Nothing is kept between solves (the hierarchy is rebuilt for every tangent)."""


def _hopeless(its: int, k: int, atol: float, r0: float, rk: float, maxiter: int) -> bool:
    """True when the mean rate from ``r0`` to ``rk`` over ``k`` iterations cannot reach
    ``atol`` within ``maxiter`` iterations in all (``its`` done so far), or ``rk`` did not
    decrease (or is not finite)."""
    if not atol > 0:
        return False
    if not 0 < rk < r0:
        return True
    rate = (math.log(rk) - math.log(r0)) / k  # < 0
    return its + (math.log(atol) - math.log(rk)) / rate > maxiter


def fgmres(A, b: np.ndarray, precondition, atol: float, maxiter: int = 40, work=None):
    r"""Right-preconditioned (flexible) GMRES for :math:`A\,x = b` from :math:`x_0 = 0`.

    With :math:`z_j = M^{-1} v_j` (``precondition``) the Arnoldi process builds
    :math:`A\,Z_k = V_{k+1} \bar H_k` (classical Gram-Schmidt with one reorthogonalisation),
    and :math:`x_k = Z_k\,y_k` minimises :math:`\|b - A\,x\|` over :math:`\mathrm{span}(Z_k)`
    (Givens rotations give the residual norm of every iterate). Right preconditioning makes that
    norm the true, unpreconditioned residual; it is recomputed as :math:`\|b - A\,x\|` at the
    end of each cycle and a new cycle starts from :math:`x` while it exceeds ``atol``.

    After three iterations it gives up as soon as the mean reduction per iteration so far
    would need more than ``maxiter`` iterations in all. Returns ``(x, iterations,
    residual)``: ``residual`` :math:`= \|b - A\,x\|`, which exceeds ``atol`` only when it gave
    up or ``maxiter`` iterations did not reach it.

    ``work`` (float64, at least ``(2 maxiter + 1, b.size)``, C-contiguous) holds the bases
    :math:`V` and :math:`Z`; a caller that solves many systems of one size passes the same
    array every time (:class:`ReusedFactorisation` does), without it every call takes new
    memory for them.
    """
    n = b.size
    if work is None:
        work = np.empty((2 * maxiter + 1, n))  # pages touched when used
    elif work.dtype != np.float64 or work.shape[0] < 2 * maxiter + 1 or work.shape[1] != n:
        raise ValueError(f"fgmres: work must be float64 of shape ({2 * maxiter + 1}, {n})")
    x = np.zeros_like(b)
    r = b
    res = float(np.linalg.norm(r))
    if not math.isfinite(res):
        return x, 0, res  # nothing to iterate on; the caller sees residual > atol
    its, hopeless = 0, False
    while res > atol and its < maxiter and not hopeless:
        m = maxiter - its
        V, Z = work[: m + 1], work[m + 1 : 2 * m + 1]
        V[0] = r / res
        R = np.zeros((m + 1, m))  # the rotated Hessenberg matrix (upper triangular part)
        cs, sn = np.zeros(m), np.zeros(m)
        g = np.zeros(m + 1)
        g[0] = res
        k = 0
        for j in range(m):
            Z[j] = precondition(V[j])
            w = A @ Z[j]
            Vm = V[: j + 1]
            h = Vm @ w
            w -= h @ Vm
            h2 = Vm @ w
            w -= h2 @ Vm
            h += h2
            hn = float(np.linalg.norm(w))
            col = np.append(h, hn)
            for i in range(j):
                col[i], col[i + 1] = (
                    cs[i] * col[i] + sn[i] * col[i + 1],
                    -sn[i] * col[i] + cs[i] * col[i + 1],
                )
            d = float(np.hypot(col[j], col[j + 1]))
            cs[j], sn[j] = col[j] / d, col[j + 1] / d
            col[j], col[j + 1] = d, 0.0
            g[j], g[j + 1] = cs[j] * g[j], -sn[j] * g[j]
            R[: j + 2, j] = col
            k = j + 1
            if abs(g[j + 1]) <= atol or hn == 0.0:
                break
            if k >= 3 and _hopeless(its + k, k, atol, g[0], abs(g[j + 1]), maxiter):
                hopeless = True  # at this rate the tolerance lies beyond maxiter
                break
            V[j + 1] = w / hn
        its += k
        y = solve_triangular(R[:k, :k], g[:k])
        x = x + y @ Z[:k]
        r = b - A @ x
        res = float(np.linalg.norm(r))
    return x, its, res


class ReusedFactorisation:
    r"""A kept factorisation of an earlier tangent as the preconditioner of GMRES on the exact
    current one (the ``"<direct>-reuse"`` and ``"<direct>-reuse-run"`` back ends of
    :data:`LINEAR_SOLVERS`).

    The tangent's sparsity pattern is fixed and the matrix changes little from one Newton
    iteration, and one step, to the next, so :math:`M = K_{old}` is a close preconditioner:
    GMRES (:func:`fgmres`) solves :math:`K\,x = b` with the current :math:`K` and stops at the
    absolute residual it is given, so Newton's convergence does not depend on the age of
    :math:`M`. The solve never goes below :math:`10^{-12}\,\|b\|` (``min_rtol``, about the
    backward error of a direct solve of these tangents). GMRES applies the factorisation's
    ``precondition`` where ``direct.factorize`` gives one (PARDISO: the substitution without
    iterative refinement), else its solve. The direct back end ``direct`` factorises afresh
    (and solves directly, to round-off)

    - at the first solve, and after :meth:`reset` (the Newton solver calls it when a step is
      cut: the failed attempt's iterates may have been far from the solution);
    - without ``across_steps`` (``"*-reuse"``), at the predictor of every step
      (:meth:`new_step`, called by the Newton solver): the kept factorisation is then a
      function of the committed solution, so a run is reproducible bit for bit and a resumed
      run equals the uninterrupted one bit for bit; with ``across_steps`` (``"*-reuse-run"``)
      it is kept from step to step, fewer factorisations; the checkpoint then holds the
      factorised matrix (:meth:`kept`, :meth:`restore`), and a resumed run equals the
      uninterrupted one bit for bit too;
    - when GMRES does not reach the tolerance within ``max_iter`` iterations, or its rate
      shows it will not (then the current tangent is factorised and the system solved
      directly);
    - at the solve after the GMRES iterations since the last factorisation passed
      ``refactor_budget`` (None: no budget; the ``*-reuse-run`` back ends of
      :data:`LINEAR_SOLVERS` take their direct back end's ``refactor[1]``: 24 for SuperLU,
      :data:`REFACTOR_BUDGET`, 12 for PARDISO): about the cost of one or two factorisations in
      GMRES iterations (SuperLU 17 at 80k DOFs, 22 at 200k; PARDISO 4 at 80k, 7 at 200k), so the
      kept factorisation is replaced once it has cost about as much in iterations as a new one
      would (the rule of ski rental: at most twice the cost of the best schedule in hindsight).
      A count, not a time, so that the schedule, and the answer, do not depend on the machine;
    - at the solve after one that took more than ``refactor_iterations`` GMRES iterations (the
      reused back ends of :data:`LINEAR_SOLVERS`: ``refactor[0]``, 15 for SuperLU, 4 for
      PARDISO), or,
      when ``refactor_time`` is set (default None: off), more than ``refactor_time`` times
      the wall time of the last factorisation and its solve. A time criterion would make the
      instants of refactorisation, and so the round-off of the answer, depend on the
      machine's load; the iteration count alone keeps runs reproducible.

    A refactorisation due by the last two rules waits for the next solve that is not a step's
    predictor (the first solve after :meth:`new_step`): the predictor's tangent is that of the
    last converged iterate, which the step's corrections leave behind, so a factorisation there
    preconditions the rest of the step badly. On the recorded Newton matrices of the Coulomb
    ring at 80k DOFs (three breaking steps) the predictor's tangent was within 3e-6 of the last
    step's converged one and 43 % away from the first corrector's, which is within 4 % of the
    step's later ones; factorised at a predictor, the step's corrections took 7-8 GMRES
    iterations each, factorised at its first corrector 4-5.

    ``factorisations`` counts the factorisations; ``iterations`` holds the GMRES iterations
    of every solve (0: a direct solve after a new factorisation); ``seconds`` the wall time
    spent in factorisations with their direct solves (``"factorise"``) and in GMRES
    (``"gmres"``, failed attempts included).

    ``tolerance_factor`` :math:`c` scales the tolerance of :func:`solve_condensed`: with
    :math:`\eta_k = \min(\eta_{max}, \|r_k\|/s)` the linear residual :math:`c\,\eta_k\|b\|` is
    a fraction :math:`c` of Newton's own quadratic term, so the Newton iterates (and their
    number) are those of exact solves, and the last correction leaves a residual :math:`c`
    times the floor :math:`a_0` (a tenth of the Newton tolerance): the converged answer is
    that of a direct solve to a small fraction of the Newton tolerance.
    """

    tolerance_factor = 1e-2

    def __init__(
        self,
        direct,
        across_steps: bool = False,
        max_iter: int = 40,
        refactor_iterations: int = 15,
        refactor_time: float | None = None,
        refactor_budget: int | None = None,
        min_rtol: float = 1e-12,
    ):
        self.direct = direct
        self.across_steps = across_steps
        self.name = f"{direct.name}-reuse" + ("-run" if across_steps else "")
        self.max_iter = max_iter
        self.refactor_iterations = refactor_iterations
        self.refactor_time = refactor_time
        self.refactor_budget = refactor_budget
        self._since = 0  # GMRES iterations since the last factorisation
        self.min_rtol = min_rtol
        self.factorisations = 0
        self.iterations: list[int] = []
        self.seconds = {"factorise": 0.0, "gmres": 0.0}
        self._work = None  # GMRES's bases, kept from solve to solve (fgmres)
        self.reset()

    def reset(self):
        """Drop the kept factorisation: the next solve factorises afresh."""
        self._factor = None
        self._kept_data = None
        self._pending = None
        self._due = False  # refactorise at the next solve that is not a predictor
        self._predictor = False
        self._t_factor = np.inf
        self.direct.reset()

    def kept(self) -> dict:
        """What a checkpoint needs to restore the kept factorisation: with ``across_steps`` and a
        factorisation kept, ``{"name": ..., "tangent": ..., "since": ..., "due": ...}`` (the
        entries of the factorised matrix in the pattern's order, the GMRES iterations since it
        was factorised, and whether a refactorisation waits for the next corrector); else
        empty. A resumed run factorises the same matrix
        with the same ordering, so its preconditioner, and its answer, are those of the
        uninterrupted run bit for bit."""
        if not self.across_steps or self._factor is None or self._kept_data is None:
            return {}
        return {
            "name": np.array(self.name),
            "tangent": self._kept_data,
            "since": np.array(self._since),
            "due": np.array(self._due),
        }

    def restore(self, kept: dict) -> None:
        """Take a checkpoint's :meth:`kept` arrays: the next solve factorises that matrix (of
        the current pattern) and preconditions with it. Arrays of another back end, or none,
        leave the next solve to factorise its own tangent."""
        self.reset()
        if kept and str(kept.get("name", "")) == self.name and "tangent" in kept:
            since = int(kept.get("since", 0))
            spent = self.refactor_budget is not None and since > self.refactor_budget
            due = bool(kept.get("due", spent))
            self._pending = (np.asarray(kept["tangent"], dtype=float), since, due)

    def new_step(self):
        """A new step (attempt) starts: without ``across_steps``, drop the kept factorisation;
        with it, the next solve is the step's predictor."""
        if not self.across_steps:
            self.reset()
        self._predictor = True

    def solve(self, A: csr_matrix, b: np.ndarray, atol: float) -> np.ndarray:
        if not np.any(b):
            return np.zeros_like(b)
        if self._pending is not None:  # a restored checkpoint's kept matrix, of A's pattern
            (data, since, due), self._pending = self._pending, None
            if data.shape == A.data.shape:
                self._factorize(csr_matrix((data, A.indices, A.indptr), shape=A.shape))
                self._since, self._due = since, due
        predictor, self._predictor = self._predictor, False
        if self._due and not predictor:
            self._factor = self._kept_data = None
        if self._factor is not None:
            t0 = time.perf_counter()
            tol = max(atol, self.min_rtol * float(np.linalg.norm(b)))
            precondition = getattr(self._factor, "precondition", self._factor)
            shape = (2 * self.max_iter + 1, b.size)
            if self._work is None or self._work.shape != shape:
                self._work = np.empty(shape)
            x, its, res = fgmres(A, b, precondition, tol, self.max_iter, self._work)
            elapsed = time.perf_counter() - t0
            self.seconds["gmres"] += elapsed
            if res <= tol:
                self.iterations.append(its)
                slow = (
                    self.refactor_time is not None and elapsed > self.refactor_time * self._t_factor
                )
                self._since += its
                spent = self.refactor_budget is not None and self._since > self.refactor_budget
                # once due, it stays due through a predictor (it waits for the next solve)
                self._due = self._due or its > self.refactor_iterations or slow or spent
                return x
        t0 = time.perf_counter()
        self._factorize(A)
        x = self._factor(b)
        self._t_factor = time.perf_counter() - t0
        self.seconds["factorise"] += self._t_factor
        self.iterations.append(0)
        return x

    def _factorize(self, A: csr_matrix) -> None:
        self._factor = self.direct.factorize(A)
        self._kept_data = A.data
        self._since = 0
        self._due = False
        self.factorisations += 1


REFACTOR_BUDGET = _SuperLU.refactor[1]
"""GMRES iterations after which ``superlu-reuse-run`` refactorises (see
:class:`ReusedFactorisation`); every direct back end has its own ``refactor`` rule
(``_Pardiso.refactor``: 12), and a ``*-reuse`` one refactorises at every step instead."""


def _reused(direct, across_steps=False):
    def make():
        iterations, budget = direct.refactor
        return ReusedFactorisation(
            direct(),
            across_steps,
            refactor_iterations=iterations,
            refactor_budget=budget if across_steps else None,
        )

    return make


AUTO_ORDER = ("pardiso-reuse-run", "superlu-reuse-run")
"""What ``"auto"`` takes: the first of these whose package is installed. pypardiso (MKL) is a
dependency of the package where MKL has wheels (x86-64), scipy's SuperLU everywhere."""


def auto_linear_solver() -> str:
    """The back end that ``"auto"`` stands for here: the first of :data:`AUTO_ORDER` whose
    package is installed."""
    return next(name for name in AUTO_ORDER if _installed(name))


def _auto():
    return linear_solver(auto_linear_solver())


LINEAR_SOLVERS = {
    "auto": _auto,
    "superlu-reuse-run": _reused(_SuperLU, across_steps=True),
    "superlu-reuse": _reused(_SuperLU),
    "superlu": _SuperLU,
    "pardiso-reuse": _reused(_Pardiso),
    "pardiso-reuse-run": _reused(_Pardiso, across_steps=True),
    "pardiso": _Pardiso,
    "mumps-reuse": _reused(_Mumps),
    "mumps-reuse-run": _reused(_Mumps, across_steps=True),
    "mumps": _Mumps,
    "umfpack": _Umfpack,
    "amg": _AMG,
}
"""Linear solvers by ``[solver] linear`` name (a factory each); the first, ``"auto"``, is the
default: it resolves to a back end of :data:`AUTO_ORDER`, whose ``name`` the solver carries
(and a checkpoint records)."""

DEFAULT_LINEAR_SOLVER = next(iter(LINEAR_SOLVERS))


def linear_solver(name: str):
    """A linear solver of :data:`LINEAR_SOLVERS` by name; ValueError when not installed."""
    if name not in LINEAR_SOLVERS:
        raise ValueError(f"linear must be one of {list(LINEAR_SOLVERS)}; got {name!r}")
    return LINEAR_SOLVERS[name]()


def available_linear_solvers() -> list[str]:
    """The names of :data:`LINEAR_SOLVERS` whose packages can be imported here (probed once
    per process: loading MKL and pyamg takes about half a second)."""
    return list(_available())


def _available() -> tuple[str, ...]:
    return tuple(name for name in LINEAR_SOLVERS if name == "auto" or _installed(name))


@functools.cache
def _installed(name: str) -> bool:
    """Whether the back end ``name`` can be made here (its package imports)."""
    try:
        linear_solver(name)
    except ValueError:
        return False
    return True


def solve_condensed(
    K, r, free, fixed, du_fixed, solver=None, condensation=None, eta=0.0, scale=np.inf, floor=0.0
) -> np.ndarray:
    r"""Correction ``du`` (N,) of :math:`K\,du = r` with ``du[fixed] = du_fixed``.

    An iterative ``solver`` stops at :math:`\|b - K_{ff}\,du_f\| \le c\,\max(\eta
    \min(\|b\|, s),\ a)` with ``eta`` :math:`=\eta`, ``scale`` :math:`= s`, ``floor``
    :math:`= a` and the solver's ``tolerance_factor`` :math:`c` (default 1); a direct one
    solves to round-off.
    """
    solver = _SuperLU() if solver is None else solver
    condensation = Condensation(free, fixed, K.shape[0]) if condensation is None else condensation
    K_ff, K_fc = condensation.split(K)
    du = np.zeros(K.shape[0])
    du[fixed] = du_fixed
    b = r[free] - K_fc @ du_fixed
    c = getattr(solver, "tolerance_factor", 1.0)
    atol = c * max(eta * min(float(np.linalg.norm(b)), scale), floor)
    du[free] = solver.solve(K_ff, b, atol)
    if not np.all(np.isfinite(du)):
        raise NewtonFailure("the linear solve returned non-finite values")
    return du

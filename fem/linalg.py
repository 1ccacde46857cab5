r"""Linear solves of the Newton corrections: the free-DOF split and the solver back ends.

The correction solves :math:`K_{ff}\,\delta u_f = r_f - K_{fc}\,\delta u_c` on the free
DOFs (:class:`Condensation`). Back ends (:data:`LINEAR_SOLVERS`, chosen by ``[solver] linear``):
``"superlu"`` (scipy, the default), ``"umfpack"`` (scikit-umfpack) and ``"amg"`` (pyamg
smoothed aggregation as preconditioner of CG or GMRES). A direct back end solves to round-off;
an iterative one is an inexact Newton step that stops at the absolute residual ``atol`` it is
given (:func:`solve_condensed`, the forcing term of :mod:`fem.solver`). SuperLU is the
default: it was the fastest back end measured on this project's benchmark machine
(``docs/performance.md``, ``tests/benchmarks/bench_fem_scaling.py``).
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import csc_matrix, csr_matrix
from scipy.sparse.linalg import splu

__all__ = [
    "LINEAR_SOLVERS",
    "Condensation",
    "NewtonFailure",
    "available_linear_solvers",
    "linear_solver",
    "solve_condensed",
]


class NewtonFailure(RuntimeError):
    """One Newton attempt failed (no convergence, or a linear solve failed): the step is cut.
    ``residuals`` holds the attempt's residual history (N)."""

    def __init__(self, message: str, residuals=()):
        super().__init__(message)
        self.residuals = list(residuals)


class Condensation:
    r"""Split of a CSR matrix on the free and fixed DOFs, with the index work cached.

    :math:`K_{ff}\,\delta u_f = r_f - K_{fc}\,\delta u_c` is the system of the free DOFs.
    The entries of ``K`` that land in :math:`K_{ff}` and :math:`K_{fc}` (and their new column
    numbers) depend only on the sparsity pattern; they are computed once per pattern (the
    :class:`~fem.assembly.FastAssembler` gives every matrix the same pattern arrays), so each
    iteration only gathers ``K.data``.
    """

    def __init__(self, free: np.ndarray, fixed: np.ndarray, n: int):
        self.free, self.fixed, self.n = free, fixed, n
        self._pattern = None

    def _build(self, K: csr_matrix):
        n = self.n
        row = np.repeat(np.arange(n), np.diff(K.indptr))
        isfree = np.zeros(n, dtype=bool)
        isfree[self.free] = True
        number = np.full(n, -1, dtype=np.int64)
        number[self.free] = np.arange(len(self.free))
        number[self.fixed] = np.arange(len(self.fixed))
        rf = isfree[row]
        parts = {}
        for name, cmask, ncols in (
            ("ff", isfree, len(self.free)),
            ("fc", ~isfree, len(self.fixed)),
        ):
            sel = np.flatnonzero(rf & cmask[K.indices])
            counts = np.bincount(number[row[sel]], minlength=len(self.free))
            indptr = np.zeros(len(self.free) + 1, dtype=K.indptr.dtype)
            np.cumsum(counts, out=indptr[1:])
            parts[name] = (sel, number[K.indices[sel]].astype(K.indices.dtype), indptr, ncols)
        self._pattern = (K.indptr, K.indices, parts)

    def split(self, K) -> tuple[csr_matrix, csr_matrix]:
        """``(K_ff, K_fc)`` as CSR matrices."""
        K = K.tocsr()
        p = self._pattern
        if p is None or not (
            (_same_array(p[0], K.indptr) and _same_array(p[1], K.indices))
            or (
                p[0].shape == K.indptr.shape
                and p[1].shape == K.indices.shape
                and np.array_equal(p[0], K.indptr)
                and np.array_equal(p[1], K.indices)
            )
        ):
            if not K.has_canonical_format:
                K = K.copy()
                K.sum_duplicates()
            self._build(K)
        parts = self._pattern[2]
        out = []
        for name in ("ff", "fc"):
            sel, indices, indptr, ncols = parts[name]
            M = csr_matrix((K.data[sel], indices, indptr), shape=(len(self.free), ncols))
            M.has_sorted_indices = True
            out.append(M)
        return out[0], out[1]


def _same_array(a: np.ndarray, b: np.ndarray) -> bool:
    """True when ``a`` and ``b`` view the same memory with the same layout (no data read)."""
    return (
        a.__array_interface__["data"][0] == b.__array_interface__["data"][0]
        and a.shape == b.shape
        and a.strides == b.strides
        and a.dtype == b.dtype
    )


class _SuperLU:
    r"""scipy's SuperLU with the minimum-degree ordering on :math:`A^T + A`.

    The CSR arrays of :math:`K_{ff}` read as CSC are :math:`K_{ff}^T`; it is factorised without
    a copy and :math:`K_{ff}\,x = b` solved as the transposed system (``trans="T"``).
    FE matrices are structurally symmetric: minimum degree on :math:`A^T + A` fills about half
    as much as the default COLAMD (2-3x faster at 20k DOFs).
    """

    name = "superlu"

    def solve(self, A: csr_matrix, b: np.ndarray, atol: float) -> np.ndarray:
        At = csc_matrix((A.data, A.indices, A.indptr), shape=A.shape[::-1])
        try:
            lu = splu(At, permc_spec="MMD_AT_PLUS_A")
        except RuntimeError as exc:  # "Factor is exactly singular"
            raise NewtonFailure(f"singular tangent stiffness ({exc})") from exc
        return lu.solve(b, trans="T")


class _Umfpack:
    """UMFPACK (SuiteSparse) through scikit-umfpack."""

    name = "umfpack"

    def __init__(self):
        try:
            import scikits.umfpack as umfpack
        except ImportError as exc:
            raise ValueError(
                "linear = 'umfpack' needs scikit-umfpack (pip install scikit-umfpack, which "
                f"builds against SuiteSparse), which cannot be imported ({exc}); use linear = "
                "'superlu' or 'amg'"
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

    def __init__(self, maxiter: int = 500):
        try:
            import pyamg
        except ImportError as exc:
            raise ValueError(
                "linear = 'amg' needs pyamg (pip install 'breakmat[amg]'), which cannot be "
                f"imported ({exc}); use linear = 'superlu'"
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


LINEAR_SOLVERS = {"superlu": _SuperLU, "umfpack": _Umfpack, "amg": _AMG}


def linear_solver(name: str):
    """A linear solver of :data:`LINEAR_SOLVERS` by name; ValueError when not installed."""
    if name not in LINEAR_SOLVERS:
        raise ValueError(f"linear must be one of {list(LINEAR_SOLVERS)}; got {name!r}")
    return LINEAR_SOLVERS[name]()


def available_linear_solvers() -> list[str]:
    """The names of :data:`LINEAR_SOLVERS` whose packages can be imported here."""
    out = []
    for name in LINEAR_SOLVERS:
        try:
            linear_solver(name)
        except ValueError:
            continue
        out.append(name)
    return out


def solve_condensed(
    K, r, free, fixed, du_fixed, solver=None, condensation=None, eta=0.0, scale=np.inf, floor=0.0
) -> np.ndarray:
    r"""Correction ``du`` (N,) of :math:`K\,du = r` with ``du[fixed] = du_fixed``.

    An iterative ``solver`` stops at :math:`\|b - K_{ff}\,du_f\| \le \max(\eta
    \min(\|b\|, s),\ a)` with ``eta`` :math:`=\eta`, ``scale`` :math:`= s` and ``floor``
    :math:`= a`; a direct one solves to round-off.
    """
    solver = _SuperLU() if solver is None else solver
    condensation = Condensation(free, fixed, K.shape[0]) if condensation is None else condensation
    K_ff, K_fc = condensation.split(K)
    du = np.zeros(K.shape[0])
    du[fixed] = du_fixed
    b = r[free] - K_fc @ du_fixed
    atol = max(eta * min(float(np.linalg.norm(b)), scale), floor)
    du[free] = solver.solve(K_ff, b, atol)
    if not np.all(np.isfinite(du)):
        raise NewtonFailure("the linear solve returned non-finite values")
    return du

r"""Linear solves of the Newton corrections: the free-DOF split, the Krylov layer and the
registry of back ends (the direct ones live in :mod:`fem.direct`).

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
  ``"<direct>-recycle-run"`` (``"superlu-recycle-run"``, ``"pardiso-recycle-run"``): the same,
  GMRES starting from the direction of the last solution (``recycle``);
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
import time

import numpy as np
from scipy.linalg import solve_triangular
from scipy.sparse import csr_matrix

from .direct import Mumps, Pardiso, SuperLU, Umfpack
from .linear import DirectSolver, LinearSolverDefaults, NewtonFailure
from .sparsity import Condensation

__all__ = [
    "AMG",
    "LINEAR_SOLVERS",
    "ReusedFactorisation",
    "auto_linear_solver",
    "available_linear_solvers",
    "fgmres",
    "linear_solver",
    "solve_condensed",
]


class AMG(LinearSolverDefaults):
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
    uses_near_null = True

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

    def set_near_null(self, B: np.ndarray) -> None:
        """The aggregation's near-null space: the rigid modes on the free DOFs."""
        self.near_null = np.ascontiguousarray(B)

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


def fgmres(
    A, b: np.ndarray, precondition, atol: float, maxiter: int = 40, work=None, directions=()
):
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

    ``directions`` (a sequence of (n,) arrays, e.g. earlier solutions) are the first
    :math:`z_j` of the first cycle, orthonormalised, in place of :math:`M^{-1} v_j`: each costs
    a product with :math:`A`, no ``precondition``; the cycle goes on preconditioning from
    :math:`v_{k}` (flexible GMRES takes any :math:`z_j`), and the iterations returned count
    the ``precondition`` calls only. Without them the iteration is the plain one.

    ``work`` (float64, at least ``(2 (maxiter + len(directions)) + 1, b.size)``, C-contiguous)
    holds the bases
    :math:`V` and :math:`Z`; a caller that solves many systems of one size passes the same
    array every time (:class:`ReusedFactorisation` does), without it every call takes new
    memory for them.
    """
    n = b.size
    directions = _independent(directions)
    rows = 2 * (maxiter + len(directions)) + 1
    if work is None:
        work = np.empty((rows, n))  # pages touched when used
    elif work.dtype != np.float64 or work.shape[0] < rows or work.shape[1] != n:
        raise ValueError(f"fgmres: work must be float64 of shape ({rows}, {n})")
    x = np.zeros_like(b)
    r = b
    res = float(np.linalg.norm(r))
    if not math.isfinite(res):
        return x, 0, res  # nothing to iterate on; the caller sees residual > atol
    its, hopeless, seeds = 0, False, directions
    while res > atol and its < maxiter and not hopeless:
        m = maxiter - its + len(seeds)
        V, Z = work[: m + 1], work[m + 1 : 2 * m + 1]
        V[0] = r / res
        R = np.zeros((m + 1, m))  # the rotated Hessenberg matrix (upper triangular part)
        cs, sn = np.zeros(m), np.zeros(m)
        g = np.zeros(m + 1)
        g[0] = res
        k = subs = 0
        for j in range(m):
            if j < len(seeds):
                Z[j] = seeds[j]  # a given direction: a product with A, no substitution
            else:
                Z[j] = precondition(V[j])
                subs += 1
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
            # from the cycle's residual (g[0] = cs_0 res: the rule of unseeded cycles as it was)
            r0 = res if seeds else g[0]
            if subs >= 3 and _hopeless(its + subs, subs, atol, r0, abs(g[j + 1]), maxiter):
                hopeless = True  # at this rate the tolerance lies beyond maxiter
                break
            V[j + 1] = w / hn
        its += subs
        seeds = ()  # a restarted cycle preconditions from its first vector
        y = solve_triangular(R[:k, :k], g[:k])
        x = x + y @ Z[:k]
        r = b - A @ x
        res = float(np.linalg.norm(r))
    return x, its, res


def _independent(directions, drop: float = 1e-8):
    """The given directions of :func:`fgmres` (a sequence of (n,) arrays), orthonormalised
    (modified Gram-Schmidt); one whose part independent of those before it is below ``drop``
    of its norm is left out."""
    out = []
    for d in directions:
        d = np.array(d, dtype=float)
        nd = float(np.linalg.norm(d))
        if not (nd > 0 and math.isfinite(nd)):
            continue
        for q in out:
            d -= (q @ d) * q
        nq = float(np.linalg.norm(d))
        if nq > drop * nd:
            out.append(d / nq)
    return out


class ReusedFactorisation(LinearSolverDefaults):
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
      GMRES iterations (SuperLU 17 at 80k DOFs, 22 at 200k; PARDISO about 8 at 80k, 9 at
      200k), so the kept factorisation is replaced once it has cost about as much in
      iterations as a new one would (the rule of ski rental: at most twice the cost of the
      best schedule in hindsight).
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
    preconditions the rest of the step badly: the first corrector's tangent is far from the
    predictor's and close to the step's later ones (``docs/performance.md``, "fem.linalg and
    fem.ordering: the figures behind their choices").

    With ``recycle`` = k > 0 (the ``"*-recycle-run"`` back ends: :data:`RECYCLE`) the last k
    solutions are GMRES's first directions (:func:`fgmres`, ``directions``) before the kept
    factorisation preconditions: where a correction has the shape of the last one (a
    homogeneous specimen, whose corrections are uniform strains) GMRES then needs no
    substitution at all. They are dropped with the factorisation by :meth:`reset` and kept by
    the checkpoint (:meth:`kept`). They change the Krylov space, so the answer differs from the
    ``"*-reuse-run"`` one within the tolerance of the solve.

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
        recycle: int = 0,
    ):
        if not isinstance(direct, DirectSolver):
            raise TypeError(f"{direct!r} is not a fem.linear.DirectSolver (it cannot factorise)")
        self.direct = direct
        self.across_steps = across_steps
        kind = "recycle" if recycle > 0 else "reuse"
        self.name = f"{direct.name}-{kind}" + ("-run" if across_steps else "")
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
        self.recycle = recycle
        self.reset()

    def reset(self):
        """Drop the kept factorisation: the next solve factorises afresh."""
        self._factor = None
        self._kept_data = None
        self._pending = None
        self._due = False  # refactorise at the next solve that is not a predictor
        self._predictor = False
        self._t_factor = np.inf
        self._recent: list[np.ndarray] = []  # the last solutions, GMRES's first directions
        self.direct.reset()

    def kept(self) -> dict:
        """What a checkpoint needs to restore the kept factorisation: with ``across_steps`` and a
        factorisation kept, ``{"name": ..., "tangent": ..., "since": ..., "due": ...}`` (the
        entries of the factorised matrix in the pattern's order, the GMRES iterations since it
        was factorised, and whether a refactorisation waits for the next corrector; with
        ``recycle``, ``"directions"``: the last solutions, (k, n)); else empty. A resumed run factorises the same matrix
        with the same ordering, so its preconditioner, and its answer, are those of the
        uninterrupted run bit for bit."""
        if not self.across_steps or self._factor is None or self._kept_data is None:
            return {}
        kept = {
            "name": np.array(self.name),
            "tangent": self._kept_data,
            "since": np.array(self._since),
            "due": np.array(self._due),
        }
        if self._recent:  # (k, n): the last solutions, oldest first
            kept["directions"] = np.array(self._recent)
        return kept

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
            if self.recycle > 0 and "directions" in kept:
                self._recent = [np.array(d, dtype=float) for d in kept["directions"]]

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
            precondition = self._factor.precondition
            seeds = self._recent[::-1]
            shape = (2 * (self.max_iter + len(seeds)) + 1, b.size)
            if self._work is None or self._work.shape != shape:
                self._work = np.empty(shape)
            x, its, res = fgmres(A, b, precondition, tol, self.max_iter, self._work, seeds)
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
                self._remember(x)
                return x
        t0 = time.perf_counter()
        self._factorize(A)
        x = self._factor.solve(b)
        self._t_factor = time.perf_counter() - t0
        self.seconds["factorise"] += self._t_factor
        self.iterations.append(0)
        self._remember(x)
        return x

    def _remember(self, x: np.ndarray) -> None:
        """Keep ``x`` among the last ``recycle`` solutions (none without ``recycle``)."""
        if self.recycle > 0:
            self._recent = [*self._recent, x.copy()][-self.recycle :]

    def _factorize(self, A: csr_matrix) -> None:
        self._factor = self.direct.factorize(A)
        self._kept_data = A.data
        self._since = 0
        self._due = False
        self.factorisations += 1


REFACTOR_BUDGET = SuperLU.refactor[1]
"""GMRES iterations after which ``superlu-reuse-run`` refactorises (see
:class:`ReusedFactorisation`); every direct back end has its own ``refactor`` rule
(``Pardiso.refactor``: 12), and a ``*-reuse`` one refactorises at every step instead."""


def _reused(direct, across_steps=False, recycle=0):
    def make():
        iterations, budget = direct.refactor
        return ReusedFactorisation(
            direct(),
            across_steps,
            refactor_iterations=iterations,
            refactor_budget=budget if across_steps else None,
            recycle=recycle,
        )

    return make


RECYCLE = 1
"""Solutions a ``*-recycle-run`` back end keeps as GMRES's first directions (see
:class:`ReusedFactorisation`, ``recycle``)."""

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
    "superlu-reuse-run": _reused(SuperLU, across_steps=True),
    "superlu-recycle-run": _reused(SuperLU, across_steps=True, recycle=RECYCLE),
    "superlu-reuse": _reused(SuperLU),
    "superlu": SuperLU,
    "pardiso-reuse": _reused(Pardiso),
    "pardiso-reuse-run": _reused(Pardiso, across_steps=True),
    "pardiso-recycle-run": _reused(Pardiso, across_steps=True, recycle=RECYCLE),
    "pardiso": Pardiso,
    "mumps-reuse": _reused(Mumps),
    "mumps-reuse-run": _reused(Mumps, across_steps=True),
    "mumps": Mumps,
    "umfpack": Umfpack,
    "amg": AMG,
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
    solver = SuperLU() if solver is None else solver
    condensation = Condensation(free, fixed, K.shape[0]) if condensation is None else condensation
    K_ff, K_fc = condensation.split(K)
    du = np.zeros(K.shape[0])
    du[fixed] = du_fixed
    b = r[free] - K_fc @ du_fixed
    c = solver.tolerance_factor
    atol = c * max(eta * min(float(np.linalg.norm(b)), scale), floor)
    du[free] = solver.solve(K_ff, b, atol)
    if not np.all(np.isfinite(du)):
        raise NewtonFailure("the linear solve returned non-finite values")
    return du

r"""Global Newton solver with commit, revert and step cutting.

The problem is driven by one scalar control value ``t`` (a pressure, an axial strain, ...).
Its boundary terms (:mod:`fem.boundary`) prescribe the displacement on the DOFs ``fixed`` and
add the external force :math:`f_{ext}(u, t, f_{int})` with its stiffness :math:`K_b` and its
coupling :math:`C_b = -\partial f_{ext}/\partial f_{int}` (a friction force bounded by the
normal reaction, a platen under force control). A step takes the committed solution at
``t_n`` to ``t_{n+1}``.

Newton iteration (MGIS-style commit and revert)
    Every iteration starts the material from the *committed* state ``S_n``:

    1. :math:`\varepsilon_k` = strain of :math:`u_k` at the quadrature points;
    2. :math:`(\sigma_k, \mathbb{D}_k, S_k) = \text{material.update}(\varepsilon_k, S_n)`,
       one call for all points;
    3. :math:`r_k = f_{ext}(u_k, t_{n+1}, f_{int}) - f_{int}(\sigma_k)`; converged when
       :math:`\|r_k\|_{free} \le \text{rtol}\,\max(\|f_{int}\|, \|f_{ext}\|, f_0) +
       \text{atol}` (the norms over all DOFs include the reactions, so the scale is also right
       under displacement control; :math:`f_0` is the floor of the scale,
       :attr:`NewtonSolver.force_floor`, see :class:`NewtonOptions`);
    4. otherwise :math:`(K + K_b + C_b K)\,\delta u = r_k`, :math:`K = K(\mathbb{D}_k)`, with
       :math:`\delta u = 0` on the fixed DOFs, :math:`u_{k+1} = u_k + \delta u` (after the
       line search). The terms' constraint rows are scaled by the diagonal of the predictor's
       :math:`K`, fixed for the attempt.

    The predictor (k = 0) uses the tangent of the last converged iterate and applies the whole
    increment of the prescribed displacements.

Linear solves (``NewtonOptions.linear``, :mod:`fem.linalg`)
    The correction solves the free-DOF system of :class:`~fem.sparsity.Condensation` with the
    back end ``linear``. An iterative back end gives an inexact Newton step: it stops at

    .. math:: \|r_f - K\,\delta u\| \le c\,\max\big(\eta_k \min(\|b\|, s_n),\
              0.1\,(\text{rtol}\,s + \text{atol})\big),\qquad
              \eta_k = \min(\eta_{max}, \|r_k\|/s_n),

    with :math:`s_n` the force scale of the committed state, :math:`\eta_{max}` =
    ``forcing`` and the back end's factor :math:`c` (1 for ``"amg"``, 0.01 for the
    ``"*-reuse"`` back ends, whose GMRES is preconditioned by a kept factorisation).
    :math:`\eta_k \propto \|r_k\|` keeps the convergence quadratic (Dembo-Eisenstat-Steihaug),
    :math:`c = 0.01` makes the linear residual a hundredth of Newton's quadratic term (the
    iterates are those of exact solves), the floor a tenth of the Newton tolerance (times
    :math:`c`) makes the converged answer the same as with a direct solver to that tolerance
    (to a hundredth of it with :math:`c = 0.01`), and the cap
    :math:`\min(\|b\|, s_n)` asks for the exact-Newton step when a predictor overshoots far
    (residual >> force scale). When a step is cut the back end's ``reset()`` drops a kept
    factorisation: the retry starts with a fresh one; a ``"*-reuse"`` back end also starts
    every attempt with a fresh one (``new_step()``).

Line search (``NewtonOptions.line_search``)
    A correction :math:`\delta u` after the predictor is accepted when it decreases the residual
    enough, :math:`\|r(u_k + \alpha\,\delta u)\| \le (1 - c\,\alpha)\,\|r(u_k)\|` with
    :math:`\alpha = 1` and :math:`c = 10^{-4}` (Armijo on the residual norm, whose derivative
    along an exact Newton step is :math:`-\|r_k\|`); otherwise :math:`\alpha` is halved, at
    most ``line_search`` times. A trial where the material fails or the residual is not finite
    counts as no decrease. If no :math:`\alpha` passes, the full step is taken (or its error
    raised), as without a line search. A Newton step that converges (quadratically or not)
    passes at :math:`\alpha = 1`, so the line search changes nothing there. It is there for
    materials with a kink: the shear cone of the Shen-Liu material (a radial return, THEORY 6)
    gives a piecewise smooth response with a non-symmetric tangent, and a point on the cone at
    the start of a step may unload elastically or keep sliding. Full Newton steps can then cycle
    with period 2 between the two branches at some Gauss points (a rough ring in unloading,
    ``tests/fem/test_fem_rough.py``; the residuals of such cycles: ``docs/performance.md``,
    "The bonded (rough) ring"), a cycle that does not shrink with the increment (the kink is at
    the committed state), so step cutting cannot end it. Each trial costs a material update and
    an internal force, no linear solve; :attr:`AttemptLog.backtracks` counts the halvings.

Commit, revert and step cutting
    After convergence :math:`S_{n+1} = S_k` is
    committed. A material :class:`~breakmat.contract.MaterialError`, a non-finite residual, a
    singular tangent, ``max_stall`` iterations in a row without a new smallest residual or
    ``max_iter`` iterations without convergence make the attempt fail (a stall after the
    pseudo-transient continuation of :mod:`fem.continuation`, when ``continuation`` > 0): the
    committed solution is kept untouched, the increment is halved and the step tried again, up to
    ``max_cuts`` halvings per step, after which :class:`StepCutLimitError` is raised. The halved
    increment is kept for the rest of the step.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from breakmat.contract import MaterialError

from .assembly import make_assembler
from .continuation import continue_attempt
from .linalg import linear_solver, solve_condensed
from .linear import NewtonFailure
from .newton_options import MAX_RTOL, NewtonOptions, check_options  # noqa: F401 (re-exported)
from .problem import Problem
from .sparsity import Condensation, KeptPattern
from .tuning import one_blas_thread
from .update_pool import UpdatePool

logger = logging.getLogger(__name__)


class StepCutLimitError(RuntimeError):
    """A step failed after the allowed number of step cuts.

    Attributes
    ----------
    committed : Committed
        The last committed (converged) solution, unchanged by the failed attempts.
    attempts : list of AttemptLog
        Every attempt of the step, failed and converged.
    """

    def __init__(self, message: str, committed, attempts):
        super().__init__(message)
        self.committed = committed
        self.attempts = attempts


#: c of the sufficient decrease of the line search (module docstring, Line search)
_ARMIJO = 1e-4


@dataclass(frozen=True)
class _Iterate:
    """A Newton iterate: the material's stress, tangent and trial state, the internal force,
    the boundary terms' force, stiffness and trial states, the residual and its free-DOF norm."""

    stress: np.ndarray
    tangent: np.ndarray
    trial: Any
    f_int: np.ndarray
    f_ext: np.ndarray
    K_b: Any
    C_b: Any
    bc_trial: tuple
    r: np.ndarray
    res: float


@dataclass(frozen=True)
class Committed:
    """A converged (committed) solution.

    Attributes
    ----------
    t : float
        Control value.
    u : numpy.ndarray
        DOF vector (N,), m.
    state : Any
        Material state at the quadrature points (leading shape (nelems, nqp)).
    stress : numpy.ndarray
        Stress (nelems, nqp, 4), Pa.
    tangent : numpy.ndarray
        Consistent tangent (nelems, nqp, 4, 4) of the converged iterate, Pa (the next
        predictor).
    f_int : numpy.ndarray
        Internal force vector (N,), N; minus ``f_ext`` it gives the reactions.
    boundary : tuple
        The committed states of the problem's boundary terms, one per term.
    """

    t: float
    u: np.ndarray
    state: Any
    stress: np.ndarray
    tangent: np.ndarray
    f_int: np.ndarray
    boundary: tuple = ()


@dataclass
class AttemptLog:
    """One Newton attempt from ``t_start`` to ``t_end``.

    ``residuals`` are the free-DOF residual norms (N) after the predictor and after each
    correction; ``scale`` is the force scale of the convergence test (N); ``error`` is empty
    when the attempt converged; ``backtracks`` counts the halvings of the line search,
    ``continued`` the corrections of the pseudo-transient continuation (:mod:`fem.continuation`).
    """

    t_start: float
    t_end: float
    residuals: list = field(default_factory=list)
    scale: float = 0.0
    error: str = ""
    backtracks: int = 0
    continued: int = 0

    @property
    def converged(self) -> bool:
        return not self.error

    @property
    def iterations(self) -> int:
        """Number of linear solves, predictor included."""
        return len(self.residuals) if self.converged else max(len(self.residuals), 1)


@dataclass
class StepReport:
    """All attempts of one step of the loading programme."""

    attempts: list

    @property
    def cuts(self) -> int:
        return sum(not a.converged for a in self.attempts)

    @property
    def iterations(self) -> int:
        return sum(a.iterations for a in self.attempts)

    @property
    def backtracks(self) -> int:
        return sum(a.backtracks for a in self.attempts)


class NewtonSolver:
    """Newton solver for :class:`Problem` with a material obeying the breakmat contract."""

    def __init__(self, problem: Problem, material, options: NewtonOptions | None = None):
        self.problem = problem
        self.material = material
        self.options = NewtonOptions() if options is None else options
        self.assembler = make_assembler(problem.basis, self.options.assembly)
        self.linear = linear_solver(self.options.linear)
        if self.linear.uses_near_null:
            B = np.zeros((problem.basis.N, 2))
            B[0::2, 0] = 1.0  # ElementVector numbers the components of a node one after the other
            B[1::2, 1] = 1.0
            self.linear.set_near_null(B[problem.free])
        self.condensation = Condensation(problem.free, problem.fixed, problem.basis.N)
        self.pattern = KeptPattern()
        self.points = UpdatePool(material, self.options.processes)
        if int(np.prod(problem.points_shape)) >= self.points.min_points:
            self.points.start()  # before the first step: its start is not a phase's time
        self.force_floor = 0.0  #: N, the floor of the force scale (NewtonOptions.rtol)
        # wall time (s) of the phases and their counts, summed over the solver's life
        self.timings = {"update": 0.0, "assembly": 0.0, "solve": 0.0}
        self.counts = {"evaluate": 0, "solve": 0}

    def close(self) -> None:
        """Stop the material update's worker processes (:meth:`UpdatePool.close
        <fem.update_pool.UpdatePool.close>`); later updates run serially. Also done when the
        solver is garbage collected."""
        self.points.close()

    def evaluate(self, u: np.ndarray, state):
        """Material response and internal force at ``u`` from the committed ``state``."""
        t0 = time.perf_counter()
        eps = self.assembler.strain(u)
        t1 = time.perf_counter()
        stress, tangent, trial = self.points.update(eps, state)
        t2 = time.perf_counter()
        f_int = self.assembler.internal_force(stress)
        t3 = time.perf_counter()
        self.timings["update"] += t2 - t1
        self.timings["assembly"] += (t1 - t0) + (t3 - t2)
        self.counts["evaluate"] += 1
        return stress, tangent, trial, f_int

    def correction(
        self,
        tangent,
        r,
        du_fixed,
        tol: float,
        eta: float,
        scale: float,
        K_b=None,
        C_b=None,
        K_mat=None,
    ):
        r"""Assemble :math:`K(\mathbb{D}) + K_b + C_b K(\mathbb{D})` and solve for the Newton
        correction (timed); ``K_mat`` is :math:`K(\mathbb{D})` when already assembled, and is
        consumed (the sum is formed in its entries)."""
        p = self.problem
        t0 = time.perf_counter()
        K = self.assembler.stiffness(tangent) if K_mat is None else K_mat
        E = None if C_b is None else C_b @ K
        if K_b is not None:
            E = K_b if E is None else E + K_b
        K = self.pattern.add(K, E, overwrite_K=True)  # one pattern for the run's solves
        t1 = time.perf_counter()
        du = solve_condensed(
            K, r, p.free, p.fixed, du_fixed, self.linear, self.condensation, eta, scale, 0.1 * tol
        )
        self.timings["assembly"] += t1 - t0
        self.timings["solve"] += time.perf_counter() - t1
        self.counts["solve"] += 1
        return du

    def initial(self, state0, t0: float = 0.0) -> Committed:
        """Committed solution at ``t0`` with the prescribed displacements and state ``state0``;
        its force scale |f_int| becomes :attr:`force_floor`."""
        p = self.problem
        u = np.zeros(p.basis.N)
        u[p.fixed] = p.prescribed(t0)
        stress, tangent, _, f_int = self.evaluate(u, state0)
        self.force_floor = float(np.linalg.norm(f_int))
        return Committed(float(t0), u, state0, stress, tangent, f_int, p.initial_boundary_state())

    def out_of_balance(self, c: Committed) -> tuple[float, float]:
        """The free-DOF residual norm of the committed solution ``c`` and its force scale
        max(|f_int|, |f_ext|), N."""
        kdiag = self.assembler.stiffness(c.tangent).diagonal()
        f_ext, _, _, _ = self.problem.boundary(c.u, c.t, c.boundary, c.f_int, kdiag)
        res = float(np.linalg.norm((f_ext - c.f_int)[self.problem.free]))
        return res, float(max(np.linalg.norm(c.f_int), np.linalg.norm(f_ext)))

    def tolerance(self, scale: float) -> float:
        """The largest free-DOF residual norm of a converged iterate at the force scale
        ``scale``, N: rtol times the scale, at least :attr:`force_floor`, plus atol."""
        return self.options.rtol * max(scale, self.force_floor) + self.options.atol

    def solve_step(self, committed: Committed, t: float, log: AttemptLog | None = None):
        """One Newton attempt from ``committed`` to control value ``t``.

        Returns the new :class:`Committed`; raises :class:`NewtonFailure` or
        :class:`~breakmat.contract.MaterialError`. ``committed`` is never modified. numpy's
        OpenBLAS computes on one thread meanwhile (:func:`fem.tuning.one_blas_thread`).
        """
        with one_blas_thread():
            return self._attempt(committed, t, AttemptLog(committed.t, t) if log is None else log)

    def _attempt(self, committed: Committed, t: float, log: AttemptLog):
        """The body of :meth:`solve_step`."""
        p, opt = self.problem, self.options
        self.linear.new_step()  # e.g. "*-reuse": factorise the predictor's tangent afresh
        t0 = time.perf_counter()
        K0 = self.assembler.stiffness(committed.tangent)
        self.timings["assembly"] += time.perf_counter() - t0
        kdiag = K0.diagonal()  # the scale of the terms' constraint rows, fixed for the attempt
        f_ext, K_b, C_b, _ = p.boundary(committed.u, t, committed.boundary, committed.f_int, kdiag)
        u = committed.u.copy()
        du_fixed = p.prescribed(t) - u[p.fixed]
        scale0 = float(max(np.linalg.norm(committed.f_int), np.linalg.norm(f_ext)))
        tol0 = self.tolerance(scale0)
        cap = scale0 if scale0 > 0 else np.inf  # no force yet: relative to |b| only
        u += self.correction(
            committed.tangent,
            f_ext - committed.f_int,
            du_fixed,
            tol0,
            opt.forcing,
            cap,
            K_b,
            C_b,
            K0,
        )
        it = self._iterate(u, t, committed, kdiag)
        best_u, best_res = u, it.res  # the iterate of the smallest residual so far
        for k in range(1, opt.max_iter + 1):
            res = it.res
            scale = float(max(np.linalg.norm(it.f_int), np.linalg.norm(it.f_ext)))
            log.scale = max(scale, self.force_floor)
            log.residuals.append(res)
            if not math.isfinite(res):
                raise NewtonFailure(f"non-finite residual at iteration {k}", log.residuals)
            if res <= self.tolerance(scale):
                return _committed(t, u, it)
            if res <= best_res:
                best_u, best_res = u, res
            best = int(np.argmin(log.residuals))
            if len(log.residuals) - 1 - best >= opt.max_stall:
                why = (
                    f"stalled: {opt.max_stall} iterations without decrease below the best "
                    f"residual {log.residuals[best]:.3e} N (iteration {best + 1})"
                )
                if not opt.continuation:
                    raise NewtonFailure(why, log.residuals)
                # from the best iterate, evaluated again (no iterate's arrays kept meanwhile)
                it = it if best_u is u else self._iterate(best_u, t, committed, kdiag)
                u, it = continue_attempt(self, best_u, it, t, committed, log, kdiag, why)
                return _committed(t, u, it)
            if k == opt.max_iter:
                break
            tol = self.tolerance(scale)
            eta = min(opt.forcing, res / cap)
            du = self.correction(
                it.tangent, it.r, np.zeros(len(p.fixed)), tol, eta, cap, it.K_b, it.C_b
            )
            u, it = self._line_search(u, du, res, t, committed, log, kdiag)
        raise NewtonFailure(
            f"no convergence in {opt.max_iter} iterations: residual {res:.3e} N > "
            f"rtol*scale + atol = {self.tolerance(log.scale):.3e} N",
            log.residuals,
        )

    def _iterate(self, u: np.ndarray, t: float, committed: Committed, kdiag) -> _Iterate:
        """Material response, boundary terms and residual at ``u`` from ``committed``
        (``kdiag``: the scale of the terms' constraint rows)."""
        stress, tangent, trial, f_int = self.evaluate(u, committed.state)
        f_ext, K_b, C_b, bc_trial = self.problem.boundary(u, t, committed.boundary, f_int, kdiag)
        r = f_ext - f_int
        res = float(np.linalg.norm(r[self.problem.free]))
        return _Iterate(stress, tangent, trial, f_int, f_ext, K_b, C_b, bc_trial, r, res)

    def _line_search(
        self, u, du, res: float, t: float, committed: Committed, log: AttemptLog, kdiag
    ):
        """``u + alpha du`` and its iterate for the first alpha of 1, 1/2, 1/4, ... (at most
        ``line_search`` halvings) with a residual norm at most (1 - c alpha) ``res``; the full
        step if none has (module docstring, Line search)."""
        alpha, first = 1.0, None
        for j in range(self.options.line_search + 1):
            v = u + du if j == 0 else u + alpha * du
            try:
                it = self._iterate(v, t, committed, kdiag)
            except MaterialError as exc:
                it = exc
            if j == 0:
                first = (v, it)
            elif isinstance(it, _Iterate):
                logger.debug("line search: alpha %.4g, residual %.3e N", alpha, it.res)
            if isinstance(it, _Iterate) and it.res <= (1.0 - _ARMIJO * alpha) * res:
                log.backtracks += j
                return v, it
            alpha *= 0.5
        log.backtracks += self.options.line_search
        v, it = first
        if isinstance(it, MaterialError):
            raise it
        return v, it

    def advance(self, committed: Committed, t: float) -> tuple[Committed, StepReport]:
        """Take ``committed`` to control value ``t``, halving the increment on failure.

        After a failed attempt the increment is halved and kept for the rest of the step (the
        sub-steps that follow start from the newly committed solutions). Raises
        :class:`StepCutLimitError` (carrying the last committed solution, unchanged) when an
        attempt fails after ``max_cuts`` halvings.
        """
        start = committed
        t_end = float(t)
        dt = t_end - committed.t
        report = StepReport([])
        while committed.t != t_end:
            remaining = t_end - committed.t
            target = t_end if abs(remaining) <= abs(dt) * (1 + 1e-9) else committed.t + dt
            log = AttemptLog(committed.t, target)
            report.attempts.append(log)
            try:
                new = self.solve_step(committed, target, log)
            except (NewtonFailure, MaterialError) as exc:
                log.error = f"{type(exc).__name__}: {exc}"
                logger.info(
                    "attempt t %.6g -> %.6g failed (%s); residuals %s",
                    committed.t,
                    target,
                    log.error,
                    _fmt(log.residuals),
                )
                if report.cuts > self.options.max_cuts:
                    raise StepCutLimitError(
                        f"step t {start.t:.6g} -> {t_end:.6g} failed after "
                        f"{self.options.max_cuts} cuts at t {committed.t:.6g} (smallest "
                        f"increment {target - committed.t:.3e}); last failure: {log.error}",
                        committed,
                        report.attempts,
                    ) from exc
                dt = 0.5 * (target - committed.t)
                self.linear.reset()  # a kept factorisation may be of a far-off iterate
                continue
            logger.info(
                "t %.6g -> %.6g converged in %d iterations (%d line-search halvings); "
                "residuals %s (scale %.3e N)",
                committed.t,
                target,
                log.iterations,
                log.backtracks,
                _fmt(log.residuals),
                log.scale,
            )
            committed = new
        return committed, report


def _committed(t: float, u: np.ndarray, it: _Iterate) -> Committed:
    """The converged iterate ``(u, it)`` at control value ``t`` as a :class:`Committed`."""
    return Committed(float(t), u, it.trial, it.stress, it.tangent, it.f_int, it.bc_trial)


def _fmt(values) -> str:
    return "[" + ", ".join(f"{v:.2e}" for v in values) + "]"

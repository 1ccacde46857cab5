r"""Pseudo-transient continuation of a Newton attempt that stalls (``NewtonOptions.continuation``).

Why
    The shear cone of the Shen-Liu material is a radial return with a non-associated flow
    (THEORY 6). Where a few Gauss points beside a singular corner (a rigid footing's edge, the
    bonded ring's top corner) slide at neutral loading, the global tangent's determinant
    changes sign across the cone's kink: the incremental problem has no root beside the last
    committed solution on either branch, its equilibrium goes through a local snap, and Newton
    with any line search cycles at a residual floor (``docs/performance.md``, "The footing to
    failure on refined meshes"). Step cutting does not end it: the floor is at the kink.

The method (Kelley and Keyes 1998, "Convergence analysis of pseudo-transient continuation")
    From the stalled iterate :math:`u_k`, the corrections solve

    .. math:: (K + K_b + C_b K + \mu_k M)\,\delta u = r_k,\qquad M = |\mathrm{diag}\,K|,

    :math:`u_{k+1} = u_k + \delta u` (full steps: the pseudo-time term is the globalisation),
    with the switched evolution relaxation :math:`\mu_{k+1} = \mu_k\,
    \mathrm{clip}(\|r_{k+1}\| / \|r_k\|, 10^{-3}, 10)` from :math:`\mu_0` =
    ``continuation_mu``. Each correction is an implicit-Euler step of the pseudo-dynamics
    :math:`M\,\dot u = r(u)` with time step :math:`1/\mu_k`: with :math:`\mu` large the
    iterate follows the residual downhill through the snap, and as the residual falls
    :math:`\mu \to 0` and the corrections become Newton's, converging quadratically. The
    material is updated from the committed state at every iterate, as in Newton, so the
    solution reached is a solution of the same incremental problem, to the same tolerance
    (:meth:`fem.solver.NewtonSolver.tolerance`): a globalisation, not a regularisation. Past
    a snap the incremental problem can have more than one solution; the continuation takes the
    one its pseudo-dynamics reach from the stalled iterate.

Limits
    It starts from the attempt's iterate of the smallest residual. A correction whose iterate
    the material refuses (:class:`~breakmat.contract.MaterialError`, e.g. a void ratio driven
    to zero) or whose residual is not finite or :data:`DIVERGED` times the first is rejected:
    :math:`\mu` grows by :data:`REJECT` (a shorter pseudo-time step) and the correction is
    solved again from the same iterate. At most ``continuation`` corrections, accepted or
    not; the budget spent, or :math:`\mu` past :data:`MU_MAX`, fail the attempt
    (:class:`~fem.linear.NewtonFailure`), which the solver then cuts as any failed attempt. An attempt that converges without stalling never gets here, so
    every result Newton reaches alone is unchanged bit for bit.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sp

from breakmat.contract import MaterialError

from .linear import NewtonFailure

#: the bounds of the factor of mu per correction (switched evolution relaxation)
SER_BOUNDS = (1e-3, 10.0)
#: a correction is rejected when its residual passes this multiple of the first one
DIVERGED = 1e4
#: the factor of mu after a rejected correction, and the mu at which the continuation gives up
REJECT, MU_MAX = 10.0, 1e8


def continue_attempt(solver, u, it, t: float, committed, log, kdiag, stalled: str):
    """Pseudo-transient continuation (module docstring, The method) of ``solver``'s attempt
    to ``t`` from the iterate ``(u, it)`` of the smallest residual of a Newton attempt that
    stalled (``stalled``: why, for the error); appends its residuals to ``log`` and counts
    them in ``log.continued``. Returns the converged ``(u, it)``; raises
    :class:`~fem.linear.NewtonFailure`."""
    opt, p = solver.options, solver.problem
    mu, start = opt.continuation_mu, it.res
    scale = float(max(np.linalg.norm(it.f_int), np.linalg.norm(it.f_ext)))  # of the iterate
    for _ in range(opt.continuation):
        tol = solver.tolerance(scale)
        K = solver.assembler.stiffness(it.tangent)
        M = sp.diags(mu * np.abs(K.diagonal()))
        K_b = M if it.K_b is None else it.K_b + M
        cap = max(scale, solver.force_floor)
        eta = min(opt.forcing, it.res / cap) if cap > 0 else opt.forcing
        du = solver.correction(it.tangent, it.r, np.zeros(len(p.fixed)), tol, eta, cap, K_b,
                               it.C_b, K)  # fmt: skip
        try:
            new = solver._iterate(u + du, t, committed, kdiag)
        except MaterialError as exc:
            new, why = None, str(exc)
        if new is None or not math.isfinite(new.res) or new.res > DIVERGED * start:
            # rejected: a shorter pseudo-time step from the same iterate
            why = why if new is None else f"residual {new.res:.3e} N from {start:.3e} N"
            mu *= REJECT
            if mu > MU_MAX:
                raise NewtonFailure(f"{stalled}; continuation rejected: {why}", log.residuals)
            continue
        u, res = u + du, new.res
        log.residuals.append(res)
        log.continued += 1
        scale = float(max(np.linalg.norm(new.f_int), np.linalg.norm(new.f_ext)))
        log.scale = max(scale, solver.force_floor)
        if res <= solver.tolerance(scale):
            return u, new
        mu *= min(max(res / it.res, SER_BOUNDS[0]), SER_BOUNDS[1])
        it = new
    raise NewtonFailure(
        f"{stalled}; continuation did not converge in {opt.continuation} corrections "
        f"(residual {it.res:.3e} N)",
        log.residuals,
    )

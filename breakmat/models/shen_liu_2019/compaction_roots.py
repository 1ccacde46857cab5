r"""The landing point of a compaction segment along the breakage path (THEORY 10): a start for
the Newton iteration of :mod:`breakmat.models.shen_liu_2019.compaction_step`.

A segment of :mod:`breakmat.models.shen_liu_2019.compaction` with both exponents :math:`k = \tfrac25\tau` (the
coefficients of the isotropic axis and the oedometric ray, and of a crushing jump) and the
trapezoidal weight of the Hertz increment, :math:`\beta = \tfrac12(E/\eta_a + 1/\eta)`, is the
walk of :class:`breakmat.models.shen_liu_2019.path_roots.PathRoots` on a transformed path. With
:math:`E = (\eta/\eta_a)^k`,

.. math:: Z_v = E\,\big(Z_{v,a} + \Delta h\,\eta_a^k\,\tfrac12(\hat\eta_a^{-1} + \hat\eta^{-1})\big),
          \qquad \hat\eta = (\eta/\eta_0)^{1+k}\,\eta_0,

up to constant factors, and :math:`\rho` does not depend on E; since :math:`\tfrac52k = \tau`,
the yield is

.. math:: \phi = \ln\hat Q(t) + \tfrac52\ln\big(Z_{v,a} + \Delta h'\,\tfrac12(1/\hat\eta_a +
          1/\hat\eta(t))\big) + G(\rho^2) - c_0',\qquad \hat Q = Q\,(\eta/\eta_0)^\tau,

:math:`\Delta h' = \Delta h(\eta_a/\eta_0)^k`, :math:`c_0' = c_0 + \tau\ln(\eta_a/\eta_0)`,
and :math:`|\mathrm{dev}Z|^2 \propto a_0 + 2a_1'w + a_2'w^2` with
:math:`(a_1', a_2') = ((\eta_a/\eta_0)^ka_1, (\eta_a/\eta_0)^{2k}a_2)`: the paper's walk on the
path with :math:`(\hat\eta, \hat Q)` for (eta, Q) (a :class:`breakmat.models.shen_liu_2019.breakage.BreakagePath` with
the same nodes, its slopes by the chain rule), with its skip-ahead, scan and safeguarded Newton.
Where :math:`\mathrm{dev}\Delta H/\Delta h = \mathrm{dev}Z_a/Z_{v,a}` (the isotropic axis, the
oedometric ray) rho stays that of the start, and G is a constant of :math:`c_0'`. For a crushing
jump (:math:`\Delta H = 0`) it is the segment exactly; for a hardening stretch it is the segment to
second order (its Hertz increment scaled by the ratio of the segment's weight to the trapezoid's
at the start's rate of ln eta), and the Newton iteration in (t, s) takes it from there.
"""

from __future__ import annotations

import numpy as np

from .breakage import BreakagePath
from .compaction import RADIAL, moments
from .path_roots import PathRoots


def transformed_path(path: BreakagePath, tau: float) -> BreakagePath:
    """The path with eta -> (eta/eta_0)^(1+k) eta_0 and Q -> Q (eta/eta_0)^tau, k = (2/5) tau, and
    their slopes (module docstring)."""
    k = RADIAL * tau
    r = path.eta / path.eta[0]
    lr = path.eta_t / path.eta
    eta = path.eta[0] * r ** (1.0 + k)
    Q = path.Q * r**tau
    return BreakagePath(
        t=path.t,
        L=path.L,
        D=path.D,
        s=path.s,
        eta=eta,
        Q=Q,
        L_t=path.L_t,
        D_t=path.D_t,
        s_t=path.s_t,
        eta_t=(1.0 + k) * eta * lr,
        Q_t=path.Q_t * r**tau + tau * Q * lr,
        end=path.end,
        lam_floor=path.lam_floor,
    )


class CompactionRoots:
    """The walk of a compaction segment on one path for one material (module docstring):
    ``tau`` = tan^2(omega); :meth:`walk` maps a segment's arguments to the transformed path."""

    def __init__(self, path: BreakagePath, tau: float):
        self.path = path
        self.tau = float(tau)
        self.k = RADIAL * self.tau
        self.roots = PathRoots(transformed_path(path, self.tau))

    def walk(self, t0, phi0, start0, seg, idx, gterm, *, root_tol, yield_tol, max_iter):
        """Per point ``idx`` of the segment ``seg`` (:class:`breakmat.models.shen_liu_2019.compaction.Segment`), the
        first t > t0 where the yield of the transformed segment crosses down through 0,
        phi(t0) = ``phi0`` >= 0, ``start0`` the interval holding t0: the dict of
        :meth:`breakmat.models.shen_liu_2019.path_roots.PathRoots.walk`."""
        k, tau = self.k, self.tau
        ra = seg.eta_a[idx] / self.path.eta[0]
        fk = ra**k
        eta0 = self.path.eta[0] * ra ** (1.0 + k)
        dh = seg.dh[idx] * fk
        c0 = seg.c0[idx] + tau * np.log(ra)
        a0, a1, a2 = seg.a0[idx], seg.a1[idx], seg.a2[idx]
        # where dev Delta H / Delta h = dev Z_a / Z_v,a (the axis, the ray) rho stays that of the
        # start: no shear term to bound, G(rho_a^2) a constant of c0
        lam = seg.dh[idx] / seg.Zv_a[idx]
        tol_a = 1e-12 * (np.abs(a1) + lam * a0) + 1e-300
        same = (np.abs(a1 - lam * a0) <= tol_a) & (np.abs(a2 - lam * a1) <= lam * tol_a)
        if same.any():
            zv = seg.Zv_a[idx]
            c0 = c0 - np.where(same, gterm(a0 / (zv * zv), derivative=False)[0], 0.0)
            a0, a1, a2 = (np.where(same, 0.0, x) for x in (a0, a1, a2))
        # the weight of the segment's rule (breakmat.models.shen_liu_2019.compaction.factors) against the
        # trapezoid's at the start's rate of ln eta, L = nu: a closer start for the Newton
        nu, wh = seg.nu[idx], seg.wh[idx]
        z = -(1.0 + k) * np.where(np.isfinite(nu), nu, 0.0)
        M0, M1 = moments(z, 1)
        c = np.where(np.isfinite(nu), (M0 + wh * (M1 - 0.5 * M0)) / (0.5 * (1.0 + np.exp(z))), 1.0)
        dh = dh * c
        shear = (a0, c * fk * a1, (c * fk) ** 2 * a2)
        tol = dict(root_tol=root_tol, yield_tol=yield_tol, max_iter=max_iter)
        return self.roots.walk(t0, eta0, seg.Zv_a[idx], dh, c0, phi0, start0, shear, gterm, **tol)


__all__ = ["CompactionRoots", "transformed_path"]

r"""The landing point of a compaction segment along the breakage path (THEORY 10).

The walk of :class:`breakmat.yield_roots.PathRoots` (skip ahead, scan the nodes in windows,
safeguarded Newton in one Hermite piece) for the segment of :mod:`breakmat.compaction` at a fixed
coefficient argument s: per point, the first :math:`t > t_a` where

.. math:: \phi(t) = \ln Q(t) + \tfrac52\ln Z_v(t) + G(\rho^2(t)) - c_0

crosses down through 0, with :math:`Z_v = E_vZ_{v,a} + \beta_v\Delta h`,
:math:`|\mathrm{dev}Z|^2 = E_d^2a_0 + 2E_d\beta_da_1 + \beta_d^2a_2`, :math:`E = e^{kL}`,
:math:`L = \ln\eta(t) - \ln\eta_a` and :math:`\beta = (1/\eta(t) - E/\eta_a)/z`,
:math:`z = -(1+k)L` (:func:`breakmat.compaction.factors`).

Skip ahead
    With :math:`\Delta h \ge 0`: :math:`\beta_v = E_vI/\eta_a \ge E_v/(2\eta_a)` (I >= 1 where
    ln eta falls along the segment; half of it leaves room for the truncated I),
    so :math:`Z_v \ge E_v(Z_{v,a} + \Delta h/(2\eta_a))`; :math:`k_v \le \tau c_{max}` and
    :math:`L \le 0` give :math:`\tfrac52\ln E_v \ge \kappa L`, :math:`\kappa = \tfrac52\tau
    c_{max}`; G is concave in :math:`\rho^2` (driver "p") or increasing ("energy") on the capped
    range :math:`[0, \rho_M^2]`, so :math:`G \ge \min(0, G(\rho_M^2))`. Hence no node before the
    first one with :math:`\ln Q_k + \kappa\ln\eta_k \le c_0 - G_{lb} - \tfrac52\ln(Z_{v,a} +
    \Delta h/(2\eta_a)) + \kappa\ln\eta_a` can hold the crossing; that node is found by the
    exponential search of :meth:`~breakmat.yield_roots.PathRoots.first_below` over the range
    minima of :math:`\ln Q_k + \kappa\ln\eta_k` (built once per path and material).
"""

from __future__ import annotations

import numpy as np

from .compaction import factors
from .yield_roots import (
    PathRoots,
    bracketed_root,
    clip_to_path,
    cubic_gathered,
    gather,
    range_minima,
)


def _phi(lnQ, lneta, args, gterm):
    """phi at ln Q and ln eta (module docstring), with Z_v and the pieces of its
    t-derivative; -inf where Z_v <= 0 or G = -inf."""
    lneta_a, wa, kv, kd, Zva, dh, c0, a0, a1, a2, nu, wh = args
    L = lneta - lneta_a
    Ev, bv, bv_L = factors(L, kv, wa, nu, wh)[:3]
    Ed, bd, bd_L = factors(L, kd, wa, nu, wh)[:3]
    Zv = Ev * Zva + bv * dh
    N2 = Ed * Ed * a0 + 2.0 * Ed * bd * a1 + bd * bd * a2
    with np.errstate(divide="ignore", invalid="ignore"):
        iz = 1.0 / Zv
        r2 = N2 * iz * iz
        G, dG = gterm(r2)
        ph = lnQ + 2.5 * np.log(Zv) + G - c0
    bad = ~(Zv > 0) | ~(G > -np.inf)
    if bad.any():
        ph[bad] = -np.inf
    return ph, (Ev, Ed, bd, bv_L, bd_L, Zv, iz, r2, dG, bad)


def piece(u, ce, cq, args, gterm):
    """phi and dphi/dt on one path piece (the ``piece`` of
    :func:`~breakmat.yield_roots.bracketed_root`): eta and Q pieces ``ce``, ``cq`` gathered
    by :func:`~breakmat.yield_roots.gather`, ``args`` those of :func:`_phi`."""
    _, wa, kv, kd, Zva, dh, _, a0, a1, a2, _, _ = args
    eta, eta_t = cubic_gathered(ce, u)
    Q, Q_t = cubic_gathered(cq, u)
    with np.errstate(divide="ignore", invalid="ignore"):
        phi, (Ev, Ed, bd, bv_L, bd_L, Zv, iz, r2, dG, bad) = _phi(
            np.log(Q), np.log(eta), args, gterm
        )
        lq = eta_t / eta
        Ev_t, Ed_t = Ev * kv * lq, Ed * kd * lq
        Zv_t = Ev_t * Zva + bv_L * lq * dh
        bd_t = bd_L * lq
        N2_t = 2.0 * (Ed * Ed_t * a0 + (Ed_t * bd + Ed * bd_t) * a1 + bd * bd_t * a2)
        dphi = Q_t / Q + 2.5 * Zv_t * iz + dG * (N2_t - 2.0 * r2 * Zv * Zv_t) * iz * iz
    bad |= ~(Q > 0)
    if bad.any():
        phi[bad] = -np.inf
        dphi[bad] = np.nan
    return phi, dphi


class CompactionRoots(PathRoots):
    """:class:`~breakmat.yield_roots.PathRoots` of one path for the compaction segment of one
    material: ``tau`` = tan^2(omega) and ``c_max`` (:class:`breakmat.compaction.CompactionLaw`)
    fix the skip-ahead table (module docstring)."""

    def __init__(self, path, tau: float, c_max: float):
        super().__init__(path)
        self.ln_eta = np.log(path.eta)
        self.kappa = 2.5 * tau * c_max
        self.klevels = range_minima(self.lnQ + self.kappa * self.ln_eta)

    def walk_c(self, t0, phi0, start0, args, gterm, *, root_tol, yield_tol, max_iter):
        """Per point, the first t > t0 where phi (module docstring; ``args`` of :func:`_phi`)
        crosses down through 0, phi(t0) = phi0 >= 0, ``start0`` the interval holding t0. The
        dict of :meth:`~breakmat.yield_roots.PathRoots.walk`."""
        path = self.path
        start = self._skip_c(start0, args, gterm)
        br = self._scan(t0, phi0, start0, start, args, gterm)
        saturated, interval, lo_t, lo_phi = br.saturated, br.interval, br.lo_t, br.lo_phi
        ti = path.t.take(interval)
        ce = gather(path.cubics["eta"], interval)
        cq = gather(path.cubics["Q"], interval)
        need = np.flatnonzero(np.isnan(lo_phi) & ~saturated)
        if need.size:
            lo_phi[need] = piece(
                clip_to_path(path, lo_t[need]) - ti[need],
                [c[need] for c in ce],
                [c[need] for c in cq],
                [v[need] for v in args],
                gterm,
            )[0]
        t, phi, conv = bracketed_root(
            path, lo_t, br.hi_t, lo_phi, br.hi_phi, ti, ce, cq, args, saturated,
            gterm=gterm, root_tol=root_tol, yield_tol=yield_tol, max_iter=max_iter, piece=piece,
        )  # fmt: skip
        return {"t": t, "saturated": saturated, "converged": conv, "phi": phi, "interval": interval}

    def _skip_c(self, start0, args, gterm):
        """The last node the scan can skip, per point (module docstring)."""
        lneta_a, wa, _, _, Zva, dh, c0 = args[:7]
        start = start0.copy()
        ahead = np.flatnonzero(dh >= 0)
        if ahead.size:
            with np.errstate(divide="ignore", invalid="ignore"):
                zlb = Zva[ahead] + 0.5 * dh[ahead] * wa[ahead]
                g_lb = min(0.0, float(gterm(np.full(1, np.inf), derivative=False)[0][0]))
                thr = c0[ahead] - g_lb - 2.5 * np.log(zlb) + self.kappa * lneta_a[ahead]
            thr = np.where(zlb > 0, thr, np.inf)  # no bound: no node is skipped
            k_f = self.first_below(start0[ahead] + 1, np.fmin(thr, np.inf), levels=self.klevels)
            start[ahead] = np.maximum(start0[ahead], k_f - 1)
        return start

    def _window(self, k, cols, gterm):
        """phi at the nodes k, (rows, width), of a window (:meth:`PathRoots._scan`): -inf where
        Z_v <= 0 or G = -inf, +inf beyond the table end."""
        N = self.path.t.size
        valid = k <= N - 1
        every = bool(valid.all())
        kc = k if every else np.minimum(k, N - 1)
        args = [v[:, None] for v in cols]
        ph = _phi(self.lnQ[kc], self.ln_eta[kc], args, gterm)[0]
        if not every:
            ph[~valid] = np.inf
        return kc, ph


__all__ = ["CompactionRoots", "piece"]

r"""Roots of the yield function for the return mapping of :mod:`.material`.

Two roots are needed per breaking point (steps 1-3 of the step integration in
:mod:`.material`), both of the yield (41) written in logarithms.

Onset along the strain step (:func:`onset_fraction`)
    With the volumetric strain linear in :math:`\alpha\in[0,1]`,
    :math:`\varepsilon_v(\alpha) = \varepsilon_{v,n} + \alpha\,\Delta\varepsilon_v`, and the
    elastic trial :math:`Z_v(\alpha) = Z_{v,n} + (h(\varepsilon_v(\alpha)) - h_n)/\eta_n`,

    .. math:: \phi_e(\alpha) = \ln Q_n + \tfrac53\ln(1+e(\alpha)) + \tfrac52\ln Z_v(\alpha) - C,

    :math:`C = \ln(cG_f/(\Theta_1 r_{max})) + \tfrac52\ln(\tfrac52\Theta_0)`; the onset is the
    root of :math:`\phi_e` in [0, 1) (:math:`\phi_e(1) > 0`).

Landing point along the breakage path (:class:`PathRoots`)
    At a fixed strain, with :math:`w(t) = \tfrac12(1/\eta_0 + 1/\eta(t))` (the trapezoidal rule
    in :math:`1/\eta`, constant :math:`1/\eta_0` for a crushing jump, where
    :math:`\Delta h = 0`),

    .. math:: \phi(t) = \ln Q(t) + \tfrac52\ln\big(Z_{v,n} + \Delta h\,w(t)\big) - c_0,

    and the root sought is the first :math:`t > t_0` where :math:`\phi` crosses down through 0
    (:math:`\phi(t_0) > 0`); :math:`\phi = -\infty` where :math:`Q \le 0` or :math:`Z_v \le 0`.
    Reaching the end of a saturating path (D = 3 or lam_floor) without a crossing saturates the
    point.

Method (vectorised over points; no Python loop over points)
    * Skip ahead: with :math:`\Delta h \ge 0` and :math:`\eta` falling along the path,
      :math:`Z_v(t) \ge Z_{v,n} + \Delta h/\eta_0`, so no node before the first one with
      :math:`Q_k \le q^* = e^{c_0}(Z_{v,n} + \Delta h/\eta_0)^{-5/2}` can hold the crossing. That
      node is found by an exponential search over a sparse table of range minima of Q
      (:meth:`PathRoots.first_below`, :math:`O(\log d)` per point for a skip of d nodes), then
      tightened twice with the bound :math:`1/\eta \ge 1/\eta_k` beyond node k.
    * Scan: the nodes after that are scanned in windows of 2, 4, 8, ... nodes on the points
      still walking, to the first node where :math:`\phi \le 0`; this brackets the root in one
      Hermite piece of the path table.
    * Solve: each point's piece is gathered once (power form,
      :attr:`.breakage.BreakagePath.cubics`) and a safeguarded Newton iteration with a
      bisection fallback (:func:`bracketed_root`) runs on the shrinking set of unconverged
      points. It stops at :math:`|\phi| \le` ``yield_tol``, at a correction below ``root_tol``,
      or when the next correction predicted from the last two (quadratic convergence,
      :math:`e_{k+1} \approx (e_k/e_{k-1}^2)\,e_k^2`) is below a tenth of ``root_tol``.
"""

from __future__ import annotations

import numpy as np

from .breakage import BreakagePath
from .elasticity import hertz_terms

# ------------------------------------------------------------------ Hermite pieces of the path


def clip_to_path(path: BreakagePath, t):
    """``t`` clipped to the path's range [t_0, t_end]."""
    return np.minimum(np.maximum(t, path.t[0]), path.t[-1])


def cubic_coef(c, u):
    """Value and slope of the cubic c0 + c1 u + c2 u^2 + c3 u^3 (coefficients per point)."""
    c0, c1, c2, c3 = c
    return ((c3 * u + c2) * u + c1) * u + c0, (3.0 * c3 * u + 2.0 * c2) * u + c1


def cubic(cub, i, u):
    """Value and slope of the path pieces i (``BreakagePath.cubics`` entry) at offsets u."""
    return cubic_coef([c.take(i) for c in cub], u)


def cubic_value(cub, i, u):
    """Value of the path pieces i (``BreakagePath.cubics`` entry) at offsets u."""
    c0, c1, c2, c3 = (c.take(i) for c in cub)
    return ((c3 * u + c2) * u + c1) * u + c0


def gather(cub, i):
    """The pieces i of a ``BreakagePath.cubics`` entry, per point, as (c0, c1, c2, c3, 2 c2, 3 c3)."""
    c0, c1, c2, c3 = (c.take(i) for c in cub)
    return [c0, c1, c2, c3, 2.0 * c2, 3.0 * c3]


def cubic_gathered(c, u):
    """Value and slope of gathered pieces (:func:`gather`) at offsets u."""
    c0, c1, c2, c3, c2x2, c3x3 = c
    return ((c3 * u + c2) * u + c1) * u + c0, (c3x3 * u + c2x2) * u + c1


def no_shear(r2, derivative=True, value=True):
    """The shear term G of the yield for a law without one: G = 0, dG/d(rho^2) = 0 (the
    ``gterm`` protocol: ``gterm(r2, derivative=True, value=True) -> (G, dG)``, None for the
    one not asked for)."""
    z = np.zeros_like(r2)
    return (z if value else None), (z if derivative else None)


def phi_piece(u, ce, cq, args, gterm):
    """phi and dphi/dt of the walk on one path piece (eta and Q pieces ce, cq gathered by
    :func:`gather`): phi = ln Q + (5/2) ln Z_v + G(rho^2) - c0 (module docstring) with
    ``args`` = (w0, Zv_n, dh, c0, a0, a1, a2); -inf where Q <= 0, Z_v <= 0 or G = -inf."""
    w0, Zv_n, dh, c0, a0, a1, a2 = args
    eta, eta_t = cubic_gathered(ce, u)
    Q, Q_t = cubic_gathered(cq, u)
    w = 0.5 * (w0 + 1.0 / eta)
    Zv = Zv_n + dh * w
    with np.errstate(divide="ignore", invalid="ignore"):
        iz = 1.0 / Zv
        N2 = a0 + w * (2.0 * a1 + a2 * w)
        r2 = N2 * iz * iz
        G, dG = gterm(r2)
        phi = np.log(Q) + 2.5 * np.log(Zv) + G - c0
        dr2 = (2.0 * (a1 + a2 * w) - 2.0 * r2 * Zv * dh) * iz * iz
        dphi = Q_t / Q + (2.5 * dh * iz + dG * dr2) * (-0.5 * eta_t / eta**2)
    ok = (np.minimum(Q, Zv) > 0) & (G > -np.inf)
    if not ok.all():
        bad = ~ok
        phi[bad] = -np.inf
        dphi[bad] = np.nan
    return phi, dphi


# ------------------------------------------------------------------ the onset along the step


def _onset_shear(six, al, beta, dbeta, dev):
    """|dev Z(alpha)|^2 and its alpha-derivative for dev Z(alpha) = P + beta(x)(Q0 + alpha Q1),
    ``six`` = (P.P, P.Q0, P.Q1, Q0.Q0, Q0.Q1, Q1.Q1), dbeta/dalpha = beta'(x) dev."""
    pp, pq0, pq1, q00, q01, q11 = six
    lin = pq0 + al * pq1
    quad = q00 + al * (2.0 * q01 + al * q11)
    N2 = pp + 2.0 * beta * lin + beta * beta * quad
    db = dbeta * dev
    dN2 = 2.0 * db * lin + 2.0 * beta * pq1 + 2.0 * beta * db * quad
    dN2 += beta * beta * 2.0 * (q01 + al * q11)
    return N2, dN2


def onset_phi0(
    ev_n, Zv_n, lnQ_minus_C, e0, shear0=None, gterm=no_shear, beta_n=None, terms=False
):
    """phi_e(0), the yield of the step's start (:func:`onset_fraction`), per point: -inf where
    Z_v <= 0 or G = -inf. ``shear0`` = (P.P, P.Q0, Q0.Q0) of :func:`onset_fraction`'s
    ``six`` (None: no shear); ``beta_n`` = beta(``ev_n``) if the caller has it. With
    ``terms``, also (5/3) ln(1+e) and (5/2) ln Z_v at the start (before the -inf)."""
    if shear0 is None:
        z = np.zeros_like(ev_n)
        shear0 = (z, z, z)
    pp, pq0, q00 = shear0
    bn = hertz_terms(ev_n)[2] if beta_n is None else beta_n
    # eps_v(0) = eps_v,n and Zv(0) = Zv_n, |dev Z(0)|^2 = |dev Z_n|^2
    with np.errstate(divide="ignore", invalid="ignore"):
        N2n = pp + 2.0 * bn * pq0 + bn**2 * q00
        G0 = gterm(N2n / (Zv_n * Zv_n), derivative=False)[0]
        le = (5.0 / 3.0) * np.log((1.0 + e0) * (1.0 - ev_n))
        lz = 2.5 * np.log(Zv_n)
        f0 = lnQ_minus_C + le + lz + G0
    f0[~(Zv_n > 0) | ~(G0 > -np.inf)] = -np.inf
    return (f0, le, lz) if terms else f0


def onset_fraction(
    ev_n,
    ev,
    Zv_n,
    h_n,
    eta_n,
    lnQ_minus_C,
    phi1,
    e0,
    six=None,
    gterm=no_shear,
    *,
    yield_tol,
    max_iter,
    f0=None,
):
    """Fraction alpha in [0, 1) of the step's strain at which the elastic trial reaches yield.

    All arrays are per point, (m,): ``ev_n``, ``ev`` the volumetric strain at the start and the
    end of the step, ``Zv_n``, ``h_n``, ``eta_n`` the start's Z_v, h and eta, ``lnQ_minus_C``
    = ln Q_n - C and ``phi1`` = phi_e(1) > 0 (module docstring); ``e0`` is the seating void
    ratio. Under shear, dev Z(alpha) = P + beta(eps_v(alpha)) (Q0 + alpha Q1) (tensor
    components; ``six`` holds the six inner products of P, Q0, Q1, see :func:`_onset_shear`;
    None: no shear) adds G(rho^2) (``gterm``) to phi_e. alpha = 0 where the start is within
    ``yield_tol`` of yield or above it (a point committed after breaking), without iterating.
    Elsewhere a safeguarded Newton iteration on [0, 1], started from the secant guess
    phi_e(0) / (phi_e(0) - phi_e(1)) (1/2 where that is not in (0, 1)), runs on the shrinking
    set of points not yet converged until |phi_e| <= ``yield_tol`` or the iterate or the
    bracket stops moving (1e-15), at most ``max_iter`` times. ``f0``: phi_e(0)
    (:func:`onset_phi0`) if the caller has it.
    """
    out = np.zeros_like(ev)
    if six is None:
        z = np.zeros_like(ev)
        six = (z,) * 6
    if f0 is None:
        f0 = onset_phi0(ev_n, Zv_n, lnQ_minus_C, e0, (six[0], six[1], six[3]), gterm)
    idx = np.flatnonzero(f0 < -yield_tol)
    if not idx.size:
        return out
    x0, dev = ev_n[idx], (ev - ev_n)[idx]
    zv, hn, en, lq = Zv_n[idx], h_n[idx], eta_n[idx], lnQ_minus_C[idx]
    sx = [v[idx] for v in six]
    lo = np.zeros(idx.size)
    hi = np.ones(idx.size)
    f0i, f1i = f0[idx], phi1[idx]
    with np.errstate(divide="ignore", invalid="ignore"):
        al = f0i / (f0i - f1i)
    al = np.where(np.isfinite(al) & (al > 0) & (al < 1), al, 0.5)
    for _ in range(max_iter):
        x = x0 + al * dev
        hx, hpx, bx, dbx = hertz_terms(x)
        Zv = zv + (hx - hn) / en
        N2, dN2 = _onset_shear(sx, al, bx, dbx, dev)
        with np.errstate(divide="ignore", invalid="ignore"):
            iz = 1.0 / Zv
            r2 = N2 * iz * iz
            G, dG = gterm(r2)
            dZv = hpx * dev / en
            f = lq + (5.0 / 3.0) * np.log((1.0 + e0) * (1.0 - x)) + 2.5 * np.log(Zv) + G
            df = -(5.0 / 3.0) / (1.0 - x) * dev + 2.5 * dZv * iz
            df += dG * (dN2 - 2.0 * r2 * Zv * dZv) * iz * iz
        bad = ~(Zv > 0) | ~(G > -np.inf)
        if bad.any():
            f[bad] = -np.inf
            df[bad] = np.nan
        pos = f > 0
        hi = np.where(pos, al, hi)
        lo = np.where(pos, lo, al)
        with np.errstate(divide="ignore", invalid="ignore"):
            nxt = al - f / df
        bad = ~np.isfinite(nxt) | (nxt < lo) | (nxt > hi)
        if bad.any():
            nxt = np.where(bad, 0.5 * (lo + hi), nxt)
        # |f| <= yield_tol: phi is met to its rounding (~1e-14), where the iterate alone may
        # keep cycling
        done = (np.abs(f) <= yield_tol) | (np.abs(nxt - al) <= 1e-15) | (hi - lo <= 1e-15)
        al = nxt
        if done.any():
            out[idx[done]] = al[done]
            keep = np.flatnonzero(~done)
            if not keep.size:
                return out
            idx, al, lo, hi = idx[keep], al[keep], lo[keep], hi[keep]
            x0, dev, zv, hn, en, lq = (v[keep] for v in (x0, dev, zv, hn, en, lq))
            sx = [v[keep] for v in sx]
    out[idx] = al
    return out


# ------------------------------------------------------------------ the root in one piece


def bracketed_root(
    path, lo, hi, flo, fhi, ti, ce, cq, args, done, *, gterm, root_tol, yield_tol, max_iter
):
    """Safeguarded Newton (bisection fallback) for phi = 0 in [lo, hi], one Hermite piece.

    Per point, (m,): the bracket ``lo``, ``hi`` with phi values ``flo`` > 0 and ``fhi`` <= 0
    (-inf allowed), the start ``ti`` of the point's piece and its eta and Q coefficients ``ce``,
    ``cq`` (:func:`gather`), ``args`` and ``gterm`` of :func:`phi_piece`, and the
    points already ``done`` (their root is ``lo``). Iterates on the shrinking set of active
    points, from the secant (or, where ``fhi`` is not finite, the midpoint) guess. Returns t,
    phi at t and the convergence flags.
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(np.isfinite(fhi), lo + (hi - lo) * flo / (flo - fhi), 0.5 * (lo + hi))
    t[done] = lo[done]
    conv = done.copy()
    phi = np.zeros_like(t)
    idx = np.flatnonzero(~done)
    if not idx.size:
        return t, phi, conv
    if idx.size == t.size:
        w_ti, w_ce, w_cq, w_args, w_lo, w_hi, w_t = ti, ce, cq, args, lo, hi, t.copy()
    else:
        w_ti, w_lo, w_hi, w_t = ti[idx], lo[idx], hi[idx], t[idx]
        w_ce, w_cq = [c[idx] for c in ce], [c[idx] for c in cq]
        w_args = [v[idx] for v in args]
    f = None
    w_prev = np.zeros(w_t.size)  # |Newton correction| of the previous iteration (0: none)
    for it in range(max_iter):
        # the iterates after the first stay in [lo, hi], inside the table: no clipping
        u = (clip_to_path(path, w_t) if it == 0 else w_t) - w_ti
        f, df = phi_piece(u, w_ce, w_cq, w_args, gterm)
        pos = f > 0
        w_lo = np.where(pos, w_t, w_lo)
        w_hi = np.where(pos, w_hi, w_t)
        with np.errstate(divide="ignore", invalid="ignore"):
            newton = f / df
        tn = w_t - newton
        out = ~((tn >= w_lo) & (tn <= w_hi))  # also where tn is not finite
        out_any = bool(out.any())
        if out_any:
            tn = np.where(out, 0.5 * (w_lo + w_hi), tn)
        step = np.abs(tn - w_t)
        w_t = tn
        tol = root_tol * (1.0 + np.abs(tn))
        an = np.abs(newton)
        # converged also when the next correction, predicted from the last two, is below
        # tol/10: this saves the evaluation that would only confirm it
        with np.errstate(invalid="ignore", over="ignore"):
            small = (an <= tol) | (an * an * an <= 0.1 * tol * w_prev * w_prev)
        if out_any:
            small &= ~out
        fin = (np.abs(f) <= yield_tol) | small | (step <= tol) | (w_hi - w_lo <= tol)
        if fin.any():
            ii = idx[fin]
            t[ii] = tn[fin]
            phi[ii] = f[fin]
            conv[ii] = True
            keep = np.flatnonzero(~fin)
            if not keep.size:
                return t, phi, conv
            idx = idx[keep]
            an = an[keep]
            w_ti, w_t, w_lo, w_hi, f = w_ti[keep], w_t[keep], w_lo[keep], w_hi[keep], f[keep]
            w_ce = [c[keep] for c in w_ce]
            w_cq = [c[keep] for c in w_cq]
            w_args = [v[keep] for v in w_args]
        w_prev = an
    t[idx] = w_t
    phi[idx] = f
    return t, phi, conv


# ------------------------------------------------------------------ the walk along the path


class _Bracket:
    """Per point, the path interval holding the crossing and a bracket [lo_t, hi_t] in it with
    phi(lo_t) = lo_phi > 0 (nan: to be evaluated) and phi(hi_t) = hi_phi <= 0; filled in by
    :meth:`PathRoots._scan`."""

    def __init__(self, path: BreakagePath, t0, phi0):
        m = t0.size
        N = path.t.size
        self.path = path
        self.lo_t = t0.copy()
        self.lo_phi = phi0.copy()
        self.hi_t = np.full(m, path.t[-1])
        self.hi_phi = np.full(m, -np.inf)
        self.interval = np.full(m, N - 2)
        self.saturated = np.zeros(m, dtype=bool)

    def crossing(self, r, kk, ph_k, ph_before, start0, t0, phi0):
        """Points ``r`` cross between nodes kk - 1 and kk, where phi is ``ph_before`` (nan: not
        scanned) and ``ph_k`` <= 0; the bracket starts at t0 inside the start interval."""
        tn = self.path.t
        self.hi_t[r] = tn[kk]
        self.hi_phi[r] = ph_k
        prev = kk - 1
        self.interval[r] = prev
        later = prev > start0[r]
        self.lo_t[r] = np.where(later, tn[prev], t0[r])
        self.lo_phi[r] = np.where(later, ph_before, phi0[r])

    def path_end(self, e, t0):
        """Points ``e`` scanned every node without a crossing."""
        path = self.path
        N = path.t.size
        if path.saturates:
            self.saturated[e] = True
            self.lo_t[e] = self.hi_t[e] = path.t[-1]
        else:  # the table's last node has Q ~ 0 (ultimate): phi there is -inf
            self.hi_t[e] = path.t[-1]
            self.hi_phi[e] = -np.inf
            self.interval[e] = N - 2
            self.lo_t[e] = np.maximum(path.t[N - 2], t0[e])
            self.lo_phi[e] = np.nan


__all__ = [
    "bracketed_root",
    "clip_to_path",
    "cubic",
    "cubic_value",
    "onset_fraction",
    "onset_phi0",
]

r"""Stress-controlled reference solution for isotropic compression (THEORY sections 3 and 4).

This module integrates the paper's equations directly, with the mean stress p as the control
variable, independently of the strain-driven return mapping of :mod:`.material`. It only
shares the breakage path table (:func:`.breakage.breakage_path`, which supplies eta, Q
and their exact derivatives along the path) and :func:`.micro.theta_1`.

State and kinematics
    The state is :math:`(p, \varepsilon_v, t)`: mean stress, volumetric strain
    (compression positive) and the arc length t along the breakage path (42) through the
    initial gradation, :math:`\Gamma = \Gamma(t)`. It starts at the seating pressure
    :math:`p_0` with :math:`\varepsilon_v = 0`, :math:`e = e_0`, :math:`t = 0`, and
    :math:`1+e = (1+e_0)(1-\varepsilon_v)` exactly. Below, :math:`x = \ln p`.

Compression law (35)
    :math:`-de/(1+e) = \tfrac53\,\Theta(e)\,\eta(\Gamma)\,p^{-1/3}\,dp`, with
    :math:`\Theta(e) = \Theta_1(1+e)^{2/3}` (28). Since :math:`-de/(1+e) =
    d\varepsilon_v/(1-\varepsilon_v)` and :math:`\Theta(e) = \Theta_0(1-\varepsilon_v)^{2/3}`,
    :math:`\Theta_0 = \Theta_1(1+e_0)^{2/3}`,

    .. math:: \frac{d\varepsilon_v}{dx} = A \equiv \tfrac53\,\Theta_0\,\eta(t)\,p^{2/3}
              (1-\varepsilon_v)^{5/3},

    i.e. :math:`dh(\varepsilon_v) = \tfrac53\Theta_0\eta\,p^{-1/3}dp` with
    :math:`h(x) = \tfrac32((1-x)^{-2/3}-1)`. The strain responds to the stress increment only:
    breakage at constant stress causes no strain (the premise of the paper's (7)-(10)).

Yield (41) with (27), (33), (36), (44)
    .. math:: y = \Theta_1 r_{max}\,Q(t)\,\big((1+e)p\big)^{5/3} - c\,G_f \le 0,

    :math:`Q = -\eta_\Lambda/s_\Lambda - \eta_D/s_D`, ``c = 1`` for ``yield_rule="paper"`` and
    ``c = 2`` for ``"energy"``. In logarithms, with :math:`\kappa = cG_f/(\Theta_1 r_{max})`,

    .. math:: \phi = \ln Q(t) + \tfrac53\big[\ln(1+e_0) + \ln(1-\varepsilon_v) + x\big]
              - \ln\kappa \le 0, \qquad y = cG_f\,(e^\phi - 1).

    Gamma only moves forward along the path (t never decreases).

Regimes
    *Elastic* (t constant): the ODE above, integrated (DOP853) in :math:`u = p^{2/3}`, where it
    reads :math:`d\varepsilon_v/du = \tfrac52\Theta_0\eta(1-\varepsilon_v)^{5/3}` (smooth, no
    exponential growth; its exact integral is not used), with a terminal event at
    :math:`\phi = 0` crossing upward (the onset of breakage; at first yield this is the
    breakage stress (47) :math:`\sigma_f = [cG_f/(\Theta_1 r_{max} Q)]^{3/5}/(1+e)`).

    *Breaking* (hardening, :math:`Q_t < 0`): consistency :math:`\phi = 0` along the branch,
    :math:`Q_t/Q\,dt + \tfrac53(dx - d\varepsilon_v/(1-\varepsilon_v)) = 0` with
    :math:`d\varepsilon_v = A\,dx`. t increases monotonically, so it is used as the integration
    variable:

    .. math:: \frac{dx}{dt} = -\frac35\,\frac{Q_t/Q}{1-g},\qquad
              \frac{d\varepsilon_v}{dt} = A\,\frac{dx}{dt},\qquad
              g = \frac{A}{1-\varepsilon_v} = \tfrac53\Theta_0\eta\,p^{2/3}(1-\varepsilon_v)^{2/3}.

    (In x, dt/dx has a square-root singularity where :math:`Q_t \to 0`; in t it is regular.)
    The system is integrated interval by interval of the path table, on which eta and Q are
    single cubics, so the right-hand side is smooth on every solver call. Both x and
    :math:`\varepsilon_v` are integrated, so :math:`\phi = 0` is a check, not a constraint.

    *Jump* (softening, :math:`Q_t \ge 0`, at first yield or where a hardening branch reaches
    :math:`Q_t = 0`): at constant p and :math:`\varepsilon_v` (so constant (1+e)p), the gradation
    jumps to the first t' > t on the path where :math:`\phi` crosses down through 0, i.e. where Q
    falls through :math:`\kappa/((1+e)p)^{5/3}`. The crossing is found exactly on the Hermite
    table: its monotone pieces (between nodes and the critical points of each cubic) are
    scanned and the crossing is bracketed and solved with ``brentq``. The first t where
    :math:`Q_t` crosses up through 0 is found the same way. If no crossing exists the gradation
    jumps to the path end.

    *Saturation*: if the path ends on the domain boundary (D = 3 or lam_floor) the state stays
    there and the rest is elastic with the final eta.

The solution is kept as dense output (one piece per elastic stretch or path interval), so it can
be evaluated at any mean stress (:meth:`IsotropicReference.at_p`) or inverted at any volumetric
strain (:meth:`IsotropicReference.at_strain`, which root-finds on the dense output; p is a
continuous non-decreasing function of :math:`\varepsilon_v` across jumps).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from .breakage import BreakagePath, breakage_path
from .micro import theta_1 as theta_1_fn


@dataclass(frozen=True)
class Jump:
    """A crushing event: the gradation jumps from t_before to t_after at constant p and eps_v."""

    p: float
    eps_v: float
    t_before: float
    t_after: float


@dataclass
class _Piece:
    # "elastic": variable u = p^(2/3), y = [eps_v]; "breaking": variable t, y = [x, eps_v]
    kind: str
    a: float  # start of the integration variable
    b: float  # end of the integration variable
    sol: object  # dense output on [a, b]
    x0: float
    x1: float
    ev0: float
    ev1: float
    t_fixed: float = np.nan  # path coordinate of an elastic piece
    interval: int = -1  # path interval of a breaking piece


@dataclass
class IsotropicReference:
    """Stress-controlled reference solution of isotropic compression.

    Arrays (all sampled at the requested mean stresses ``p``)
    ----------------------------------------------------------
    p : mean stress, Pa.   eps_v : volumetric strain.   e : void ratio.
    t : path coordinate (arc length in the (ln lam_min, D) plane).
    lam_min, D, eta : gradation and eta (29) at t.

    Scalars and events
    ------------------
    p_yield, eps_v_yield : first yield (nan if the gradation never yields up to p_max).
    jumps : list of :class:`Jump` (crushing events at constant stress).
    p_saturated : mean stress at which the path end (D = 3 or lam_floor) was reached, or nan.
    p_max : the largest mean stress of the solution.
    path : the breakage path used.
    """

    p: np.ndarray
    eps_v: np.ndarray
    e: np.ndarray
    t: np.ndarray
    lam_min: np.ndarray
    D: np.ndarray
    eta: np.ndarray
    p_yield: float
    eps_v_yield: float
    jumps: list
    p_saturated: float
    p_max: float
    path: BreakagePath
    e0: float
    _pieces: list = field(default_factory=list, repr=False)

    # ------------------------------------------------------------------ evaluation

    def _state_at_x(self, x):
        """(eps_v, t) at x = ln p: the last state at that stress (after any jump)."""
        xs = np.array([pc.x0 for pc in self._pieces])
        k = int(np.searchsorted(xs, x, side="right")) - 1
        k = min(max(k, 0), len(self._pieces) - 1)
        pc = self._pieces[k]
        if x > pc.x1 * (1 + 1e-15) + 1e-15 or x < pc.x0 - 1e-12:
            raise ValueError(f"p = {np.exp(x)!r} is outside the reference range")
        if pc.kind == "elastic":
            u = min(max(float(np.exp(2.0 * x / 3.0)), pc.a), pc.b)
            return float(pc.sol(u)[0]), pc.t_fixed
        if pc.x1 == pc.x0 or x >= pc.x1:
            return (pc.ev1, pc.b) if x >= pc.x1 else (pc.ev0, pc.a)
        t = brentq(lambda s: pc.sol(s)[0] - x, pc.a, pc.b, xtol=1e-15, rtol=1e-15)
        return float(pc.sol(t)[1]), t

    def _state_at_eps(self, ev):
        """(x, t) at volumetric strain ev: the last state at that strain (after any jump)."""
        es = np.array([pc.ev0 for pc in self._pieces])
        k = int(np.searchsorted(es, ev, side="right")) - 1
        k = min(max(k, 0), len(self._pieces) - 1)
        pc = self._pieces[k]
        if ev > pc.ev1 + 1e-15 or ev < pc.ev0 - 1e-15:
            raise ValueError(f"eps_v = {ev!r} is outside the reference range")
        if ev >= pc.ev1:
            return pc.x1, (pc.t_fixed if pc.kind == "elastic" else pc.b)
        if ev <= pc.ev0:
            return pc.x0, (pc.t_fixed if pc.kind == "elastic" else pc.a)
        if pc.kind == "elastic":
            u = brentq(lambda s: pc.sol(s)[0] - ev, pc.a, pc.b, xtol=1e-300, rtol=1e-15)
            return 1.5 * float(np.log(u)), pc.t_fixed
        t = brentq(lambda s: pc.sol(s)[1] - ev, pc.a, pc.b, xtol=1e-15, rtol=1e-15)
        return float(pc.sol(t)[0]), t

    def _pack(self, x, ev, t):
        pt = self.path.at(np.asarray(t, dtype=float))
        ev = np.asarray(ev, dtype=float)
        return {
            "p": np.exp(np.asarray(x, dtype=float)),
            "eps_v": ev,
            "e": (1.0 + self.e0) * (1.0 - ev) - 1.0,
            "t": pt.t,
            "lam_min": np.exp(pt.L),
            "D": pt.D,
            "eta": pt.eta,
        }

    def at_p(self, p):
        """The reference state at mean stresses ``p`` (Pa): dict of arrays as the attributes."""
        p = np.atleast_1d(np.asarray(p, dtype=float))
        xs = np.log(p)
        res = [self._state_at_x(x) for x in xs]
        return self._pack(xs, [r[0] for r in res], [r[1] for r in res])

    def at_strain(self, eps_v):
        """The reference state at volumetric strains ``eps_v`` (inverse of :meth:`at_p`)."""
        ev = np.atleast_1d(np.asarray(eps_v, dtype=float))
        res = [self._state_at_eps(v) for v in ev]
        return self._pack([r[0] for r in res], ev, [r[1] for r in res])

    def p_at_strain(self, eps_v):
        """Mean stress (Pa) of the reference at volumetric strains ``eps_v``."""
        return self.at_strain(eps_v)["p"]


# ---------------------------------------------------------------------- path scanning


def _hermite_coeffs(path: BreakagePath, name: str):
    """Per-interval coefficients c0..c3 of the Hermite cubic of ``name`` in u = (t-t_i)/h."""
    y = getattr(path, name)
    d = getattr(path, name + "_t")
    h = np.diff(path.t)
    y0, y1, d0, d1 = y[:-1], y[1:], d[:-1] * h, d[1:] * h
    return y0, d0, 3.0 * (y1 - y0) - 2.0 * d0 - d1, 2.0 * (y0 - y1) + d0 + d1


class _Scanner:
    """Monotone pieces of Q(t) and Q_t(t) on the Hermite table, for exact crossing searches."""

    def __init__(self, path: BreakagePath):
        self.path = path
        t = path.t
        h = np.diff(t)
        _, c1, c2, c3 = _hermite_coeffs(path, "Q")
        # critical points of Q: c1 + 2 c2 u + 3 c3 u^2 = 0
        crit = []
        a, b, c = 3.0 * c3, 2.0 * c2, c1
        disc = b * b - 4.0 * a * c
        with np.errstate(divide="ignore", invalid="ignore"):
            sq = np.sqrt(np.where(disc >= 0, disc, np.nan))
            qq = -0.5 * (b + np.copysign(sq, b))
            r1 = qq / a
            r2 = c / qq
            lin = -c / b
        for r in (r1, r2, np.where(np.abs(a) < 1e-300, lin, np.nan)):
            ok = np.isfinite(r) & (r > 0) & (r < 1)
            crit.append(t[:-1][ok] + h[ok] * r[ok])
        self.knots_Q = np.unique(np.concatenate([t] + crit))
        self.Q_knots = path.at(self.knots_Q).Q
        # critical points of Q_t: 2 c2 + 6 c3 u = 0
        with np.errstate(divide="ignore", invalid="ignore"):
            u = -c2 / (3.0 * c3)
        ok = np.isfinite(u) & (u > 0) & (u < 1)
        self.knots_Qt = np.unique(np.concatenate([t, t[:-1][ok] + h[ok] * u[ok]]))
        self.Qt_knots = path.at(self.knots_Qt).Q_t

    def first_Q_below(self, t_s, level):
        """First t > t_s where Q crosses down through ``level`` (Q(t_s) >= level assumed)."""
        j0 = int(np.searchsorted(self.knots_Q, t_s, side="right"))
        below = np.flatnonzero(self.Q_knots[j0:] < level)
        if below.size == 0:
            return None
        j = j0 + int(below[0])
        lo = self.knots_Q[j - 1] if j > j0 else t_s
        hi = self.knots_Q[j]
        f = lambda s: float(self.path.at(s).Q) - level  # noqa: E731
        if f(lo) < 0:  # rounding at the start point: Q(t_s) is the level itself
            return lo
        return brentq(f, lo, hi, xtol=1e-15, rtol=1e-15)

    def first_Qt_up(self, t_s):
        """First t > t_s where Q_t crosses up through 0 (Q_t(t_s) < 0 assumed)."""
        j0 = int(np.searchsorted(self.knots_Qt, t_s, side="right"))
        up = np.flatnonzero(self.Qt_knots[j0:] >= 0)
        if up.size == 0:
            return None
        j = j0 + int(up[0])
        lo = self.knots_Qt[j - 1] if j > j0 else t_s
        hi = self.knots_Qt[j]
        f = lambda s: float(self.path.at(s).Q_t)  # noqa: E731
        if f(lo) >= 0:
            return lo
        return brentq(f, lo, hi, xtol=1e-15, rtol=1e-15)


# ---------------------------------------------------------------------- the integration


class _Integration:
    """The regimes of the module docstring, integrated one after another from the seating state.

    Collects the dense pieces, the jumps, the first yield and the saturation stress.
    """

    def __init__(self, params, path: BreakagePath, p_max: float, rtol: float):
        th1 = float(theta_1_fn(params.E, params.nu, params.c_s))
        e0 = float(params.e0)
        self.path = path
        self.th0 = th1 * (1.0 + e0) ** (2.0 / 3.0)
        self.log_kappa = float(np.log(params.c * params.G_f / (th1 * params.r_max)))
        self.log_1pe0 = float(np.log1p(e0))
        self.x_max = float(np.log(p_max))
        self.rtol = rtol
        self.atol = 1e-30  # pure relative error control (eps_v starts at 0)
        self.scan = _Scanner(path)
        self.t_end = path.t_end
        self.pieces: list[_Piece] = []
        self.jumps: list[Jump] = []
        self.p_yield = self.ev_yield = self.p_sat = np.nan

    def phi(self, x, ev, Q):
        """The yield phi of (41) in logarithms at x = ln p, eps_v and Q."""
        return np.log(Q) + (5.0 / 3.0) * (self.log_1pe0 + np.log1p(-ev) + x) - self.log_kappa

    def A_coef(self, x, ev, eta):
        """A = d eps_v/dx of the compression law (35)."""
        return (5.0 / 3.0) * self.th0 * eta * np.exp((2.0 / 3.0) * x) * (1.0 - ev) ** (5.0 / 3.0)

    def run(self, p0: float, max_events: int):
        """From the seating state at p0 to x_max: elastic up to first yield, then breaking."""
        path = self.path
        Q0 = float(path.Q[0])
        can_break = Q0 > 0 and self.t_end > 1e-12
        x, ev = float(np.log(p0)), 0.0
        if can_break and self.phi(x, ev, Q0) >= 0:
            hit = (x, ev)
        else:
            hit = self.elastic(x, ev, 0.0, can_yield=can_break)
        if hit is None:
            return
        x, ev = hit
        self.p_yield, self.ev_yield = float(np.exp(x)), ev
        self.breaking(x, ev, max_events)

    def breaking(self, x, ev, max_events: int):
        """From first yield at (x, ev), t = 0: hardening branches and jumps, up to x_max or
        the path end (then elastic)."""
        path, t_end, t = self.path, self.t_end, 0.0
        at_q_min = False  # a hardening branch just ended where Q_t = 0: jump next
        for _ in range(max_events):
            pt = path.at(t)
            if t >= t_end:
                if path.saturates:
                    self.p_sat = float(np.exp(x))
                # saturated, or ultimate gradation (Q = 0): elastic from here on
                self.elastic(x, ev, t_end, can_yield=False)
                return
            if not at_q_min and float(pt.Q_t) < 0:  # hardening
                t_soft = self.scan.first_Qt_up(t)
                t_stop = t_end if t_soft is None else t_soft
                res = self.harden(x, ev, t, t_stop)
                if res is None:
                    return
                x, ev = res
                t = t_stop
                at_q_min = t_stop < t_end
                continue
            at_q_min = False
            t = self.jump(x, ev, t, float(pt.Q))
        raise RuntimeError(f"more than {max_events} regime switches")

    def elastic(self, x_s, ev_s, t_fix, can_yield):
        """Elastic stretch from (x_s, ev_s); returns (x, ev) at yield or None at x_max.

        Integrated in u = p^(2/3), where d eps_v/du = (5/2) Theta_0 eta (1 - eps_v)^(5/3) is
        smooth and free of the exponential growth it has in x = ln p.
        """
        pt = self.path.at(t_fix)
        eta, Q = float(pt.eta), float(pt.Q)
        c_el = 2.5 * self.th0 * eta
        x_max = self.x_max
        u_s, u_max = float(np.exp(2.0 * x_s / 3.0)), float(np.exp(2.0 * x_max / 3.0))

        def rhs(_u, y):
            return [c_el * (1.0 - y[0]) ** (5.0 / 3.0)]

        events = None
        if can_yield:

            def ev_yield(u, y):
                return self.phi(1.5 * np.log(u), y[0], Q)

            ev_yield.terminal = True
            ev_yield.direction = 1.0
            events = [ev_yield]
        sol = self._solve(rhs, (u_s, u_max), [ev_s], events, "elastic")
        yielded = can_yield and sol.status == 1
        if yielded:
            u1 = float(sol.t_events[0][0])
            ev1 = float(sol.y_events[0][0][0])
            x1 = 1.5 * float(np.log(u1))
        else:
            u1, ev1, x1 = u_max, float(sol.y[0, -1]), x_max
        if u1 > u_s:
            piece = _Piece("elastic", u_s, u1, sol.sol, x_s, x1, ev_s, ev1, t_fixed=t_fix)
            self.pieces.append(piece)
        return (x1, ev1) if yielded else None

    def harden(self, x_s, ev_s, t_s, t_stop):
        """Breaking branch on [t_s, t_stop], interval by interval of the path table; returns
        (x, ev) at t_stop or None at x_max."""
        i = int(self.path.locate(t_s))
        x, ev, t = x_s, ev_s, t_s
        while True:
            tb = min(float(self.path.t[i + 1]), t_stop)
            if tb > t:
                res = self._harden_interval(i, t, tb, x, ev)
                if res is None:
                    return None
                x, ev = res
                t = tb
            if t >= t_stop:
                return x, ev
            i += 1

    def _harden_interval(self, idx, t, tb, x, ev):
        """The breaking branch on [t, tb] inside path interval ``idx`` (one cubic of eta and Q);
        returns (x, ev) at tb or None where x_max is reached first."""
        path, x_max = self.path, self.x_max

        def rhs(s, y):
            pt = path.at(s, index=idx)
            eta, Q, Qt = float(pt.eta), float(pt.Q), float(pt.Q_t)
            A = self.A_coef(y[0], y[1], eta)
            g = A / (1.0 - y[1])
            dx = -0.6 * (Qt / Q) / (1.0 - g)
            return [dx, A * dx]

        def ev_xmax(_t, y):
            return y[0] - x_max

        ev_xmax.terminal = True
        ev_xmax.direction = 1.0
        sol = self._solve(rhs, (t, tb), [x, ev], ev_xmax, "breaking")
        if sol.status == 1:  # x_max reached
            t1 = float(sol.t_events[0][0])
            y1 = sol.y_events[0][0]
            self.pieces.append(
                _Piece("breaking", t, t1, sol.sol, x, x_max, ev, float(y1[1]), interval=idx)
            )
            return None
        y1 = sol.y[:, -1]
        x1, ev1 = float(y1[0]), float(y1[1])
        self.pieces.append(_Piece("breaking", t, tb, sol.sol, x, x1, ev, ev1, interval=idx))
        return x1, ev1

    def _solve(self, rhs, span, y0, events, regime: str):
        """DOP853 with dense output at ``rtol`` (pure relative error control); a RuntimeError
        naming the ``regime`` if the solver fails."""
        sol = solve_ivp(
            rhs,
            span,
            y0,
            method="DOP853",
            rtol=self.rtol,
            atol=self.atol,
            dense_output=True,
            events=events,
        )
        if sol.status == -1:
            raise RuntimeError(f"{regime} integration failed: {sol.message}")
        return sol

    def jump(self, x, ev, t, Q):
        """Softening at t (Q there): the gradation jumps at constant (p, eps_v) to the next
        downward crossing of phi = 0 (the path end if none); returns the new t."""
        level = float(np.exp(self.log_kappa - (5.0 / 3.0) * (self.log_1pe0 + np.log1p(-ev) + x)))
        level = min(level, Q)
        t_new = self.scan.first_Q_below(t, level)
        if t_new is None:
            t_new = self.t_end
        if not t_new > t:
            raise RuntimeError(f"jump search did not advance at t = {t!r}")
        self.jumps.append(Jump(float(np.exp(x)), ev, t, float(t_new)))
        return float(t_new)


def isotropic_reference(
    params,
    lam_min: float,
    D: float,
    p_max: float,
    p_out=None,
    rtol: float = 1e-11,
    path: BreakagePath | None = None,
    max_events: int = 1000,
) -> IsotropicReference:
    """Stress-controlled reference of isotropic compression from p0 to ``p_max``.

    Parameters
    ----------
    params : breakmat.Parameters
        Material parameters; ``params.p0`` is the seating pressure where eps_v = 0, e = e0.
    lam_min, D : float
        Initial gradation.
    p_max : float
        Final mean stress, Pa (> p0).
    p_out : array, optional
        Mean stresses (Pa, in [p0, p_max]) at which the result arrays are sampled; default
        200 log-spaced values from p0 to p_max.
    rtol : float
        Relative tolerance of the DOP853 integrations (pure relative error control).
    path : BreakagePath, optional
        The breakage path through (lam_min, D), if already computed.
    max_events : int
        Limit on the number of regime switches (a RuntimeError beyond it).

    Returns
    -------
    IsotropicReference
        Arrays at ``p_out`` and the dense solution (see its methods ``at_p``, ``at_strain``).
    """
    p0 = float(params.p0)
    p_max = float(p_max)
    if not p_max > p0:
        raise ValueError(f"p_max must exceed p0 = {p0!r}; got {p_max!r}")
    if path is None:
        path = breakage_path(lam_min, D)
    elif abs(path.lam_min[0] - lam_min) > 1e-14 * lam_min or abs(path.D[0] - D) > 1e-14:
        raise ValueError("path does not start at the given gradation")
    if p_out is None:
        p_out = np.geomspace(p0, p_max, 200)
    p_out = np.asarray(p_out, dtype=float)
    if np.any(p_out < p0 * (1 - 1e-14)) or np.any(p_out > p_max * (1 + 1e-14)):
        raise ValueError(f"p_out must lie in [p0, p_max] = [{p0!r}, {p_max!r}]")
    run = _Integration(params, path, p_max, rtol)
    run.run(p0, max_events)
    ref = IsotropicReference(
        p=np.empty(0),
        eps_v=np.empty(0),
        e=np.empty(0),
        t=np.empty(0),
        lam_min=np.empty(0),
        D=np.empty(0),
        eta=np.empty(0),
        p_yield=run.p_yield,
        eps_v_yield=run.ev_yield,
        jumps=run.jumps,
        p_saturated=run.p_sat,
        p_max=p_max,
        path=path,
        e0=float(params.e0),
        _pieces=run.pieces,
    )
    out = ref.at_p(np.clip(p_out, p0, p_max))
    for k, v in out.items():
        setattr(ref, k, v.reshape(p_out.shape))
    return ref


__all__ = ["IsotropicReference", "Jump", "isotropic_reference"]

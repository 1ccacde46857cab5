r"""Breakage: driving force, yield, breakage stress and the breakage path, eqs. (36)-(47).

Driving force and yield
    Combining (27), (33), (36), (41) and (44), with :math:`s = S r_{max}`:

    .. math:: y = \Theta_1 r_{max}\, Q(\Gamma)\,\big((1+e)p\big)^{5/3} - c\,G_f \le 0,\qquad
              Q = -\frac{\partial\eta/\partial\Lambda}{\partial s/\partial\Lambda}
                  -\frac{\partial\eta/\partial D}{\partial s/\partial D}.

    :math:`(1+e)p` is the particle-scale stress (24). ``c = 1`` is the printed (41) and (47)
    (``yield_rule="paper"``); ``c = 2`` (``"energy"``) makes the surface dissipation (32) equal the
    released elastic energy along the flow (42), which the printed rule misses by a factor 2.

Breakage stress (47)
    :math:`\sigma_f = [c G_f/(\Theta_1 r_{max} Q)]^{3/5}/(1+e)`, infinite where Q <= 0
    (an ultimate gradation). It scales as :math:`r_{max}^{-3/5}`.

Flow rule (42) and the breakage path
    :math:`\dot\Gamma = \lambda F`, :math:`F_i = 1/(\partial s/\partial\Gamma_i)`. The direction
    depends on the gradation only, so the breakage path is a fixed curve through the initial
    gradation. Along :math:`d\Gamma/d\tau = F`, :math:`ds/d\tau = 2`, so the dimensionless
    specific surface s is a monotone coordinate along the path, and

    .. math:: \frac{d(\ln\Lambda)}{ds} = \frac{1}{2\,\partial s/\partial\ln\Lambda},\qquad
              \frac{dD}{ds} = \frac{1}{2\,\partial s/\partial D}.

    (The form :math:`F_i = 1/\partial_i s` is the same in (Lam, D) and (ln Lam, D).)

    s itself is a poor integration variable: for D < 2, s tends to a finite limit as Lam -> 0, so
    ln Lam runs away exponentially in s. The path is therefore integrated in its arc length
    :math:`\sigma` in the (ln Lam, D) plane, :math:`d(L, D, s)/d\sigma = (F_L, F_D, 2)/|F|`,
    with DOP853 at tight tolerance, and tabulated with exact slopes at every node, so that the
    gradation, s, eta and Q along it are C1 piecewise-cubic (Hermite) functions of
    :math:`\sigma` whose derivatives are the exact derivatives of the interpolant that the
    return mapping uses. The table is refined until its interpolation error, checked at interval
    midpoints against direct evaluation, is below ``tol`` (default 1e-11 relative). It ends where
    Q <= 0 (ultimate gradation), at D = 3 or at Lam = lam_floor (saturation).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from scipy.integrate import solve_ivp

from ..._validate import as_float_array, first_bad, shown
from ._derivs import check_order, finalize, from_log_coordinates
from .gradation import specific_surface_LD
from .micro import eta_LD, theta_1
from .validate import check_gradation, check_lam_min

#: Default lower bound of lam_min along a path (THEORY section 4).
LAM_FLOOR = 1e-8


# --------------------------------------------------------------------------- Q and the flow


def q_LD(L, D, order: int = 1):
    """Q(L, D) and, for order 1, its gradient (Q, Q_L, Q_D) in (L = ln lam_min, D); 1-D arrays."""
    e = eta_LD(L, D, order=order + 1)
    s = specific_surface_LD(L, D, order=order + 1)
    return _q_from(e, s, order)


def _q_from(e, s, order: int):
    """Q (and for order 1 its gradient) from the derivatives of eta and s in (L, D)."""
    Q = -(e[1] / s[1] + e[2] / s[2])
    if order == 0:
        return (Q,)
    _, eL, eD, eLL, eLD, eDD = e
    _, sL, sD, sLL, sLD, sDD = s
    QL = -(eLL / sL - eL * sLL / sL**2 + eLD / sD - eD * sLD / sD**2)
    QD = -(eLD / sL - eL * sLD / sL**2 + eDD / sD - eD * sDD / sD**2)
    return Q, QL, QD


def breakage_q(lam_min, D, order: int = 0):
    """The breakage driving factor Q(Lam, D) of THEORY section 4 (dimensionless).

    ``order = 1`` also returns dQ/dlam_min and dQ/dD as a :class:`~breakmat.Derivatives`.
    """
    order = check_order(order)
    if order == 2:
        raise ValueError("order must be 0 or 1 for breakage_q; got 2")
    lam, d = check_gradation(lam_min, D)
    res = q_LD(np.log(lam).ravel(), d.ravel(), order)
    res = [r.reshape(lam.shape) for r in res]
    return finalize(order, from_log_coordinates(lam, order, *res))


def flow_direction(lam_min, D):
    """Flow direction (42), F = (1/(ds/dlam_min), 1/(ds/dD)), per unit of the flow parameter.

    Along it the dimensionless specific surface grows as ds/dtau = 2. Returns (F_lam, F_D).
    """
    lam, d = check_gradation(lam_min, D)
    _, sL, sD = specific_surface_LD(np.log(lam), d, order=1)
    return lam / sL, 1.0 / sD


def _theta_1(params):
    return float(theta_1(params.E, params.nu, params.c_s))


def breakage_stress(params, lam_min, D, e):
    """Breakage (yield) mean stress sigma_f of eq. (47), Pa; ``inf`` where Q <= 0.

    sigma_f = [c G_f / (Theta_1 r_max Q)]^(3/5) / (1 + e), with c from ``params.yield_rule``.
    """
    lam, d = check_gradation(lam_min, D)
    e = as_float_array(e, "e")
    if np.any(e <= -1.0):
        raise ValueError(f"e must be > -1; got {first_bad(e, e <= -1.0)}")
    Q = breakage_q(lam, d)
    with np.errstate(divide="ignore", invalid="ignore"):
        base = params.c * params.G_f / (_theta_1(params) * params.r_max * Q)
        sf = np.where(Q > 0, np.abs(base) ** 0.6, np.inf) / (1.0 + e)
    return sf


def yield_function(params, p, lam_min, D, e):
    """y = Theta_1 r_max Q ((1+e) p)^(5/3) - c G_f, J/m^2; y > 0 means the gradation breaks."""
    lam, d = check_gradation(lam_min, D)
    p = as_float_array(p, "p")
    if np.any(p < 0):
        raise ValueError(f"p must be >= 0; got {first_bad(p, p < 0)}")
    e = as_float_array(e, "e")
    Q = breakage_q(lam, d)
    return (
        _theta_1(params) * params.r_max * Q * ((1.0 + e) * p) ** (5.0 / 3.0) - params.c * params.G_f
    )


# --------------------------------------------------------------------------- the path


def _hermite(x0, x1, y0, y1, d0, d1, x):
    """Cubic Hermite on [x0, x1] with end values y and slopes d; returns value and slope at x."""
    h = x1 - x0
    t = (x - x0) / h
    t2 = t * t
    t3 = t2 * t
    h00 = 2 * t3 - 3 * t2 + 1
    h10 = t3 - 2 * t2 + t
    h01 = -2 * t3 + 3 * t2
    h11 = t3 - t2
    val = h00 * y0 + h10 * h * d0 + h01 * y1 + h11 * h * d1
    dh00 = (6 * t2 - 6 * t) / h
    dh10 = 3 * t2 - 4 * t + 1
    dh01 = (-6 * t2 + 6 * t) / h
    dh11 = 3 * t2 - 2 * t
    der = dh00 * y0 + dh10 * d0 + dh01 * y1 + dh11 * d1
    return val, der


_TABLE_FIELDS = ("L", "D", "s", "eta", "Q")


@dataclass(frozen=True)
class PathPoint:
    """Gradation quantities at path coordinates t (arc length in the (ln lam_min, D) plane).

    ``L`` is ln(lam_min) and ``s`` the dimensionless specific surface; every array has the shape
    of ``t``. Names ending in ``_t`` are derivatives with respect to t.
    """

    t: np.ndarray
    L: np.ndarray
    D: np.ndarray
    s: np.ndarray
    eta: np.ndarray
    Q: np.ndarray
    L_t: np.ndarray
    D_t: np.ndarray
    s_t: np.ndarray
    eta_t: np.ndarray
    Q_t: np.ndarray

    @property
    def lam_min(self):
        return np.exp(self.L)


@dataclass(frozen=True)
class BreakagePath(PathPoint):
    """The breakage path (42) through an initial gradation, tabulated in its arc length t.

    The nodes are a :class:`PathPoint` (same fields): ``t`` is the arc length in the
    (ln lam_min, D) plane from the start, increasing, ``t[0] = 0``; ``L, D, s, eta, Q`` are
    ln(lam_min), the fractal dimension, the dimensionless specific surface s = S r_max, eta (29) and
    Q at the nodes, and ``L_t, D_t, s_t, eta_t, Q_t`` their exact derivatives with respect to t.

    Attributes
    ----------
    end : str
        Why the path ends: ``"ultimate"`` (Q <= 0), ``"D=3"`` or ``"lam_floor"`` (saturation).
    lam_floor : float
        The lower bound of lam_min used.
    """

    end: str = "ultimate"
    lam_floor: float = LAM_FLOOR

    @property
    def saturates(self) -> bool:
        """True if the path ends on the domain boundary (D = 3 or lam_floor), not at Q = 0."""
        return self.end != "ultimate"

    @property
    def t_end(self) -> float:
        return float(self.t[-1])

    def locate(self, t):
        """Index i of the interval [t_i, t_{i+1}] holding t (clipped to the table)."""
        return np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, self.t.size - 2)

    @cached_property
    def cubics(self) -> dict:
        r"""Power-form coefficients of the Hermite pieces, per field name (cached).

        On interval i, with :math:`u = t - t_i \in [0, h_i]`, :math:`\Delta = y_{i+1} - y_i`,
        the piece of :meth:`at` is :math:`y = c_0 + c_1 u + c_2 u^2 + c_3 u^3` with
        :math:`c_0 = y_i`, :math:`c_1 = y'_i`, :math:`c_2 = (3\Delta/h - 2y'_i - y'_{i+1})/h`,
        :math:`c_3 = (y'_i + y'_{i+1} - 2\Delta/h)/h^2`; it equals the Hermite form up to rounding.
        Each entry is a tuple ``(c0, c1, c2, c3)`` of arrays of length ``t.size - 1``.
        """
        h = np.diff(self.t)
        out = {}
        for name in _TABLE_FIELDS:
            y = getattr(self, name)
            d = getattr(self, name + "_t")
            slope = np.diff(y) / h
            c2 = (3.0 * slope - 2.0 * d[:-1] - d[1:]) / h
            c3 = (d[:-1] + d[1:] - 2.0 * slope) / (h * h)
            out[name] = (y[:-1].copy(), d[:-1].copy(), c2, c3)
        return out

    def at(self, t, index=None) -> PathPoint:
        """Interpolate every tabulated quantity at path coordinates ``t`` (clipped to the path)."""
        t = np.clip(np.asarray(t, dtype=float), self.t[0], self.t[-1])
        i = self.locate(t) if index is None else index
        x0, x1 = self.t[i], self.t[i + 1]
        out = {}
        for name in _TABLE_FIELDS:
            y = getattr(self, name)
            d = getattr(self, name + "_t")
            out[name], out[name + "_t"] = _hermite(x0, x1, y[i], y[i + 1], d[i], d[i + 1], t)
        return PathPoint(t=t, **out)

    def at_surface(self, s):
        """Path coordinate t where the specific surface equals s (s is monotone along the path)."""
        s = np.asarray(s, dtype=float)
        t = np.interp(s, self.s, self.t)
        for _ in range(30):  # Newton on the Hermite interpolant, started from linear interpolation
            pt = self.at(t)
            step = (pt.s - s) / pt.s_t
            t = np.clip(t - step, self.t[0], self.t[-1])
            if np.all(np.abs(step) <= 1e-15 * (1 + np.abs(t))):
                break
        return t


def _node_values(L, D):
    """Exact values and t-derivatives of L, D, s, eta and Q at gradations (L, D) on a path."""
    e = eta_LD(L, D, order=2)  # the one quadrature: eta, Q and their gradients all come from it
    s, sL, sD = specific_surface_LD(L, D, order=1)
    FL, FD = 1.0 / sL, 1.0 / sD
    norm = np.hypot(FL, FD)
    L_t, D_t = FL / norm, FD / norm
    Q, QL, QD = _q_from(e, specific_surface_LD(L, D, order=2), 1)
    return dict(
        L=L,
        D=D,
        s=s,
        eta=e[0],
        Q=Q,
        L_t=L_t,
        D_t=D_t,
        s_t=2.0 / norm,
        eta_t=e[1] * L_t + e[2] * D_t,
        Q_t=QL * L_t + QD * D_t,
    )


def breakage_path(
    lam_min: float,
    D: float,
    lam_floor: float = LAM_FLOOR,
    rtol: float = 1e-12,
    tol: float = 1e-11,
    max_nodes: int = 100_000,
) -> BreakagePath:
    """Integrate the breakage path (42) from the gradation (lam_min, D); see the module docstring.

    Parameters
    ----------
    lam_min, D : float
        Start gradation.
    lam_floor : float
        Smallest admissible lam_min; reaching it saturates the path.
    rtol : float
        Relative tolerance of the DOP853 integration.
    tol : float
        Target relative error of the cubic Hermite table of eta, Q and s (midpoint check).
    max_nodes : int
        Refinement stops with an error if the table would need more nodes than this.
    """
    lam0 = float(check_lam_min(lam_min))
    D0 = float(check_gradation(lam0, D)[1])
    lam_floor = float(check_lam_min(lam_floor, "lam_floor"))
    if lam0 <= lam_floor:
        raise ValueError(f"lam_min must exceed lam_floor={lam_floor:g}; got {lam0!r}")
    L0, Lf = np.log(lam0), np.log(lam_floor)
    start = _node_values(np.array([L0]), np.array([D0]))
    single = None
    if start["Q"][0] <= 0:
        single = "ultimate"
    elif D0 >= 3.0:
        single = "D=3"
    if single is not None:  # nothing to walk: a degenerate one-interval table
        tab = {k: np.repeat(v, 2) for k, v in start.items()}
        return BreakagePath(t=np.array([0.0, 1e-12]), **tab, end=single, lam_floor=lam_floor)
    sol, end, t_stop = _integrate_path(L0, D0, Lf, rtol, (lam0, D0))
    return _tabulate_path(sol, end, t_stop, Lf, lam_floor, tol, max_nodes, (lam0, D0))


def _integrate_path(L0, D0, Lf, rtol, start):
    """DOP853 along the path from (L0, D0) in its arc length, to the first of Q = 0, D = 3 and
    L = Lf; returns the dense solution, the reason it ends and the arc length there."""

    def rhs(_t, y):
        _, sL, sD = specific_surface_LD(np.array([y[0]]), np.array([y[1]]), order=1)
        FL, FD = 1.0 / sL[0], 1.0 / sD[0]
        n = np.hypot(FL, FD)
        return [FL / n, FD / n]

    def ev_q(_t, y):
        return q_LD(np.array([y[0]]), np.array([min(y[1], 3.0)]), order=0)[0][0]

    def ev_d3(_t, y):
        return y[1] - 3.0

    def ev_floor(_t, y):
        return y[0] - Lf

    for ev in (ev_q, ev_d3, ev_floor):
        ev.terminal = True
    ev_q.direction = -1.0
    ev_d3.direction = 1.0
    ev_floor.direction = -1.0
    # the arc length is bounded by the size of the domain box
    t_cap = 4.0 * (abs(Lf) + 3.0)
    sol = solve_ivp(
        rhs,
        (0.0, t_cap),
        [L0, D0],
        method="DOP853",
        rtol=rtol,
        atol=1e-13,
        dense_output=True,
        events=(ev_q, ev_d3, ev_floor),
    )
    if sol.status == -1:
        raise RuntimeError(f"breakage path integration failed from {start}: {sol.message}")
    end, t_stop = "ultimate", float(sol.t[-1])
    for name, te in zip(("ultimate", "D=3", "lam_floor"), sol.t_events, strict=True):
        if te.size:
            end, t_stop = name, float(te[0])
    if sol.status == 0:
        raise RuntimeError(f"breakage path from {start} did not end within t = {t_cap}")
    return sol, end, t_stop


#: The largest midpoint error a table is accepted with when refining no longer lowers it
#: (:func:`_tabulate_path`): the direct evaluation's rounding, not the interpolation.
NOISE_CEILING = 1e-8


def _tabulate_path(sol, end, t_stop, Lf, lam_floor, tol, max_nodes, start) -> BreakagePath:
    """The Hermite table of the integrated path: the solver's steps, each cut into 2, 4, 8, ...
    equal parts until the interpolation error at the interval midpoints is at most ``tol``.

    A cubic Hermite table's error falls 16-fold per halving of its intervals. When it has not
    even halved over two refinements in a row, what is left at the midpoints is the rounding of
    the direct evaluation the table is checked against (eta, s and Q of a nearly uniform
    gradation, lam_min -> 1, come from differences of nearly equal terms: about 8e-11 of Q at
    lam_min = 0.99), which the node values carry as well: the table is then as exact as the
    evaluation, and is accepted if that error is at most :data:`NOISE_CEILING` (else a
    ValueError names the start: lam_min = 0.9999 rounds to 1e-6)."""
    steps = np.unique(np.append(sol.t[sol.t < t_stop * (1 - 1e-14)], t_stop))
    sub, history = 2, []
    while True:
        frac = np.linspace(0.0, 1.0, sub + 1)[:-1]
        nodes = np.append((steps[:-1, None] + np.diff(steps)[:, None] * frac).ravel(), t_stop)
        y = sol.sol(nodes)
        tab = _node_values(np.maximum(y[0], Lf), np.minimum(y[1], 3.0))
        path = BreakagePath(t=nodes, **tab, end=end, lam_floor=lam_floor)
        mids = 0.5 * (nodes[1:] + nodes[:-1])
        ym = sol.sol(mids)
        exact = _node_values(np.maximum(ym[0], Lf), np.minimum(ym[1], 3.0))
        approx = path.at(mids)
        err = max(
            np.max(np.abs(approx.eta / exact["eta"] - 1.0)),
            np.max(np.abs(approx.s / exact["s"] - 1.0)),
            np.max(np.abs(approx.Q - exact["Q"])) / np.max(np.abs(tab["Q"])),
        )
        if err <= tol:
            return path
        history.append(err)
        if len(history) >= 3 and history[-2] > 0.5 * history[-3] and err > 0.5 * history[-2]:
            if err <= NOISE_CEILING:  # refining no longer helps: the evaluation's rounding
                return path
            raise ValueError(
                f"the breakage path from lam_min = {start[0]!r}, D = {start[1]!r} cannot be "
                f"tabulated: eta and Q of so nearly uniform a gradation round to {err:.2e} "
                f"(more than {NOISE_CEILING:g}); give a smaller lam_min"
            )
        if nodes.size * 2 > max_nodes:
            raise RuntimeError(
                f"breakage path table from {start} reached {nodes.size} nodes with "
                f"interpolation error {err:.2e} > tol = {tol:g}"
            )
        sub *= 2


def ultimate_gradation(lam_min, D, lam_floor: float = LAM_FLOOR):
    """The first point on the breakage path from (lam_min, D) where Q <= 0: ``(lam_min_u, D_u)``.

    Vectorised over the start gradations (one path integration per distinct start). Raises
    ``ValueError`` for a start whose path saturates (reaches D = 3 or lam_floor) before Q <= 0.
    """
    lam, d = check_gradation(lam_min, D)
    lu = np.empty(lam.shape)
    du = np.empty(lam.shape)
    for idx in np.ndindex(lam.shape):
        path = breakage_path(float(lam[idx]), float(d[idx]), lam_floor=lam_floor)
        if path.end != "ultimate":
            raise ValueError(
                f"the breakage path from lam_min={shown(lam[idx])}, D={shown(d[idx])} saturates "
                f"({path.end}) before Q <= 0: it has no ultimate gradation"
            )
        lu[idx], du[idx] = path.lam_min[-1], path.D[-1]
    if lam.ndim == 0:
        return float(lu), float(du)
    return lu, du

r"""Stress-controlled reference of isotropic and oedometric compression with plastic compaction
(THEORY 10), loading and unloading.

Like :mod:`breakmat.models.shen_liu_2019.reference` it integrates the equations directly with the stress as control
variable, independently of the strain-driven return mapping (:mod:`breakmat.models.shen_liu_2019.compaction_step`);
it shares only the breakage path table and :func:`breakmat.models.shen_liu_2019.micro.theta_1`.

State and kinematics
    :math:`(x, h, h_p, t)`: :math:`x = \ln p`, the Hertz volumetric measure h, its plastic part
    :math:`h_p` and the path coordinate t. On the isotropic axis and on the oedometric ray
    (:math:`\rho^2 = 2/3`, where g = 5/2 and q/p = x_0 = 3(1-K_0)/(1+2K_0)) the potential gives
    the same :math:`Z_v = \tfrac52\Theta_0p^{2/3}` (THEORY 3; :math:`\sigma_v = 3p/(1+2K_0)`
    on the ray), and the plastic Hertz strain is isotropic, respectively uniaxial, so the state
    stays on the axis or the ray (THEORY 10). The elastic law gives :math:`dh_e = \eta\,dZ_v`, the
    compaction :math:`dh_p = -\tfrac25\tau Z_v\,d\eta` (:math:`\tau = \tan^2\omega`; from
    :math:`\Psi = \tfrac25 pZ_v` on the axis, and :math:`\Psi/\sigma_v` on the ray equal to
    :math:`\Psi/p` on the axis), :math:`h = h_e + h_p`, and

    .. math:: \varepsilon_v = 1 - (1 + 2h/3)^{-3/2},\qquad 1+e = (1+e_0)(1+2h/3)^{-3/2}

    (the inverse of :math:`h(\varepsilon_v) = \tfrac32((1-\varepsilon_v)^{-2/3}-1)`).

Yield (41)
    :math:`\phi = \ln Q(t) + \tfrac53[\ln(1+e) + x] + c_d - \ln\kappa`,
    :math:`\kappa = cG_f/(\Theta_1r_{max})`; :math:`c_d = \ln(1 + 16b/9)` for the ``"energy"``
    driver on the oedometric ray (:math:`p_\Psi^{5/3} = (1+16b/9)p^{5/3}`, THEORY 7), else 0.

Regimes (loading)
    *Elastic*: t fixed, :math:`h = h_0 + \eta(Z_v(x) - Z_v(x_0))` exactly; the onset of
    breakage is the root of :math:`\phi` (``brentq``).

    *Breaking*: :math:`\phi = 0` along the branch with t as the variable (regular where Q_t -> 0):
    with :math:`g_1 = \tfrac53\Theta_0\eta p^{2/3}/(1 + 2h/3)` and
    :math:`\chi = Q_t/Q + \tau g_1\eta_t/\eta`,

    .. math:: \frac{dx}{dt} = -\frac35\,\frac{\chi}{1 - g_1},\qquad
              \frac{dh_p}{dt} = -\tau\Theta_0p^{2/3}\eta_t,\qquad
              \frac{dh}{dt} = \tfrac53\Theta_0\eta p^{2/3}\frac{dx}{dt} + \frac{dh_p}{dt},

    integrated with DOP853 interval by interval of the path table (``chunk`` intervals per
    solver call; more are faster, with the C1 joints inside the call) while :math:`\chi < 0`
    (hardening; compaction lowers the void ratio and so delays breakage slightly).

    *Jump* (:math:`\chi \ge 0`): at constant p the gradation moves and the compaction collapses
    the packing, :math:`h = h^* + \tfrac25\tau Z_v(\eta^* - \eta(t))`, to the first t where
    :math:`\phi` crosses down through 0 (a scan of the path nodes, then ``brentq``): under
    stress control a crushing event is a strain jump at constant stress.

    *Saturation* at the path end: elastic with the final eta.

Unloading
    Elastic from the peak with its eta and :math:`h_p`: :math:`h = h_{pk} + \eta_{pk}(Z_v(x) -
    Z_v(x_{pk}))`.

Compression index
    :math:`C_c = -de/d\log_{10}\sigma = \ln 10\,(1+e_0)(1+2h/3)^{-5/2}\,dh/dx` with dh/dx of
    the regime (elastic: :math:`\tfrac53\Theta_0\eta p^{2/3}`; breaking: (dh/dt)/(dx/dt)).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from .breakage import BreakagePath, breakage_path
from .elasticity import lateral_shear_ratio
from .micro import theta_1 as theta_1_fn

KINDS = ("isotropic", "oedometric")


@dataclass
class _Piece:
    """One stretch of the loading branch: ``kind`` "elastic" (t fixed; h linear in Z_v) or
    "breaking" (dense solution ``sol`` of y = (x, h, h_p) in t on [a, b]); x from x0 to x1."""

    kind: str
    x0: float
    x1: float
    h0: float
    hp0: float
    t: float
    a: float = np.nan
    b: float = np.nan
    sol: object = None
    h1: float = np.nan


@dataclass
class CompactionReference:
    """Stress-controlled reference with compaction (module docstring).

    ``kind`` is "isotropic" (the control stress is p) or "oedometric" (sigma_v); stresses in
    Pa. ``sigma_yield``: the onset of breakage; ``jumps``: (sigma, t_before, t_after) of the
    crushing events; ``peak``: the state at ``sigma_max`` (dict of :meth:`loading`), ``end``:
    at ``sigma_end`` after unloading (None without unloading).
    """

    kind: str
    sigma_max: float
    sigma_end: float | None
    path: BreakagePath
    sigma_yield: float
    jumps: list
    peak: dict
    end: dict | None
    _run: object = field(repr=False, default=None)

    @property
    def recovered(self) -> float:
        """(e_end - e_peak) / (e0 - e_peak): the recovered fraction of the loading's change."""
        e0 = self._run.e0
        return float((self.end["e"] - self.peak["e"]) / (e0 - self.peak["e"]))

    def loading(self, sigma) -> dict:
        """The states on the loading branch at control stresses ``sigma`` (Pa; the last state
        at a stress, after any jump there)."""
        return self._run.pack([self._run.at_x(x) for x in self._run.x_of(sigma)])

    def unloading(self, sigma) -> dict:
        """The states on the unloading branch from ``sigma_max`` at ``sigma`` (Pa)."""
        r = self._run
        pk = r.state_pk
        out = []
        for x in r.x_of(sigma):
            h = pk[1] + float(r.path.at(pk[3]).eta) * (r.Zv(x) - r.Zv(pk[0]))
            out.append((x, h, pk[2], pk[3], 0.0))
        return r.pack(out)

    def at_strain(self, eps_v) -> dict:
        """The loading-branch states at volumetric strains ``eps_v`` (h is monotone there)."""
        r = self._run
        hs = 1.5 * np.expm1(-(2.0 / 3.0) * np.log1p(-np.atleast_1d(np.asarray(eps_v, float))))
        return r.pack([r.at_h(h) for h in hs])

    def compression_index(self, sigma) -> np.ndarray:
        """-de/dlog10(sigma) on the loading branch at ``sigma`` (module docstring)."""
        st = self.loading(sigma)
        return (
            np.log(10.0) * (1.0 + self._run.e0) * (1.0 + 2.0 * st["h"] / 3.0) ** -2.5 * st["dh_dx"]
        )


class _Run:
    """The integration (module docstring)."""

    def __init__(self, params, path, kind, rtol, chunk=1):
        self.path, self.rtol, self.kind, self.chunk = path, rtol, kind, int(chunk)
        th1 = float(theta_1_fn(params.E, params.nu, params.c_s))
        self.e0 = float(params.e0)
        self.th0 = th1 * (1.0 + self.e0) ** (2.0 / 3.0)
        self.tau = params.tan2_omega
        b = 0.375 * lateral_shear_ratio(params.k0)
        drv = (
            np.log1p(16.0 * b / 9.0)
            if (kind, params.breakage_driver)
            == (
                "oedometric",
                "energy",
            )
            else 0.0
        )
        self.c = drv - float(np.log(params.c * params.G_f / (th1 * params.r_max)))
        self.c += (5.0 / 3.0) * np.log1p(self.e0)
        self.sig_per_p = 3.0 / (1.0 + 2.0 * params.k0) if kind == "oedometric" else 1.0
        self.pieces: list[_Piece] = []
        self.jumps: list = []
        self.x_yield = np.nan

    # ---------------------------------------------------------------- the state's functions

    def x_of(self, sigma):
        return np.log(np.atleast_1d(np.asarray(sigma, dtype=float)) / self.sig_per_p)

    def Zv(self, x):
        return 2.5 * self.th0 * np.exp(2.0 * x / 3.0)

    def phi(self, x, h, t):
        """The yield at (x, h, t)."""
        Q = float(self.path.at(t).Q)
        return np.log(Q) - 2.5 * np.log1p(2.0 * h / 3.0) + (5.0 / 3.0) * x + self.c

    def rhs(self, t, y, idx):
        """d(x, h, h_p)/dt on a hardening branch, and chi."""
        x, h, _ = y
        pt = self.path.at(t, index=idx)
        eta, eta_t, Q, Q_t = float(pt.eta), float(pt.eta_t), float(pt.Q), float(pt.Q_t)
        p23 = np.exp(2.0 * x / 3.0)
        g1 = (5.0 / 3.0) * self.th0 * eta * p23 / (1.0 + 2.0 * h / 3.0)
        chi = Q_t / Q + self.tau * g1 * eta_t / eta
        dx = -0.6 * chi / (1.0 - g1)
        dhp = -self.tau * self.th0 * p23 * eta_t
        return [dx, (5.0 / 3.0) * self.th0 * eta * p23 * dx + dhp, dhp], chi

    def chi(self, x, h, t):
        return self.rhs(t, [x, h, 0.0], None)[1]

    # ---------------------------------------------------------------- the regimes

    def run(self, x0, x_max, max_events):
        """From the seating state (x0, h = 0, t = 0) to x_max."""
        path = self.path
        can_break = float(path.Q[0]) > 0 and path.t_end > 1e-12
        x, h, hp, t = x0, 0.0, 0.0, 0.0
        if can_break and self.phi(x, h, t) < 0:
            hit = self.elastic(x, h, hp, t, x_max)
            if hit is None:
                return
            x, h = hit
        elif not can_break:
            self.elastic(x, h, hp, t, x_max, can_yield=False)
            return
        self.x_yield = x
        for _ in range(max_events):
            if t >= path.t_end:
                self.elastic(x, h, hp, t, x_max, can_yield=False)
                return
            if self.chi(x, h, t) < 0:
                res = self.harden(x, h, hp, t, x_max)
                if res is None:
                    return
                x, h, hp, t = res
            if t < path.t_end:
                h, hp, t = self.jump(x, h, hp, t)
        raise RuntimeError(f"more than {max_events} regime switches")

    def elastic(self, x0, h0, hp0, t, x_max, can_yield=True):
        """Elastic from (x0, h0) with t fixed; returns (x, h) at the onset, or None."""
        eta = float(self.path.at(t).eta)

        def h_at(x):
            return h0 + eta * (self.Zv(x) - self.Zv(x0))

        x1 = x_max
        if can_yield and self.phi(x0, h0, t) >= 0:  # on yield already
            return x0, h0
        if can_yield and self.phi(x_max, h_at(x_max), t) > 0:
            x1 = brentq(lambda x: self.phi(x, h_at(x), t), x0, x_max, xtol=1e-15, rtol=1e-15)
        self.pieces.append(_Piece("elastic", x0, x1, h0, hp0, t, h1=h_at(x1)))
        return (x1, h_at(x1)) if x1 < x_max else None

    def harden(self, x, h, hp, t, x_max):
        """The hardening branch from (x, h, hp, t), interval by interval, to x_max (None), to
        chi = 0 or the path end: returns the state there."""
        path = self.path
        i = int(path.locate(t))

        def ev_x(_s, y, idx):
            return y[0] - x_max

        def ev_chi(s, y, idx):
            return self.rhs(s, y, idx)[1]

        ev_x.terminal = ev_chi.terminal = True
        ev_x.direction = ev_chi.direction = 1.0
        while t < path.t_end:
            j = min(i + self.chunk, path.t.size - 1)
            tb = float(path.t[j])
            idx = i if self.chunk == 1 else None  # one cubic per call, or located per call
            sol = solve_ivp(
                lambda s, y, k: self.rhs(s, y, k)[0], (t, tb), [x, h, hp], "DOP853",
                rtol=self.rtol, atol=1e-30, dense_output=True, events=(ev_x, ev_chi), args=(idx,),
            )  # fmt: skip
            if sol.status == -1:
                raise RuntimeError(f"breaking integration failed: {sol.message}")
            stop = [len(e) > 0 for e in sol.t_events]
            t1 = float(sol.t[-1])
            y1 = sol.y[:, -1].copy()
            if stop[0]:  # at x_max (the event's location, to its tolerance)
                y1[0] = x_max
            self.pieces.append(
                _Piece("breaking", x, float(y1[0]), h, hp, np.nan, t, t1, sol.sol, float(y1[1]))
            )
            x, h, hp, t = float(y1[0]), float(y1[1]), float(y1[2]), t1
            if stop[0]:
                return None
            if stop[1]:
                return x, h, hp, t
            i = j
        return x, h, hp, path.t_end

    def jump(self, x, h, hp, t):
        """Collapse at constant stress from t to the next downward crossing of phi (module
        docstring); returns (h, h_p, t) after it (the path end if none)."""
        path = self.path
        zv = self.Zv(x)
        eta0 = float(path.at(t).eta)
        phi0 = max(self.phi(x, h, t), 0.0)

        def f(s):
            dh = 0.4 * self.tau * zv * (eta0 - float(path.at(s).eta))
            return self.phi(x, h + dh, s) - phi0

        nodes = path.t[path.t > t]
        vals = np.array([f(s) for s in nodes])
        below = np.flatnonzero(vals <= 0)
        if below.size:
            k = int(below[0])
            lo = float(nodes[k - 1]) if k > 0 else t
            t1 = brentq(f, lo, float(nodes[k]), xtol=1e-15, rtol=1e-15) if f(lo) > 0 else lo
        else:
            t1 = path.t_end
        dh = 0.4 * self.tau * zv * (eta0 - float(path.at(t1).eta))
        self.jumps.append((float(np.exp(x) * self.sig_per_p), t, t1))
        self.pieces.append(_Piece("jump", x, x, h + dh, hp + dh, t1, h1=h + dh))
        return h + dh, hp + dh, t1

    # ---------------------------------------------------------------- evaluation

    def _piece_state(self, pc, x):
        """(x, h, h_p, t, dh/dx) on piece ``pc`` at x."""
        if pc.kind in ("elastic", "jump"):
            eta = float(self.path.at(pc.t).eta)
            h = pc.h0 + eta * (self.Zv(x) - self.Zv(pc.x0))
            return x, h, pc.hp0, pc.t, (2.0 / 3.0) * eta * self.Zv(x)
        if x >= pc.x1:
            s = pc.b
        elif x <= pc.x0:
            s = pc.a
        else:
            s = brentq(lambda s: pc.sol(s)[0] - x, pc.a, pc.b, xtol=1e-15, rtol=1e-15)
        y = pc.sol(s)
        d = self.rhs(s, y, None)[0]
        return float(y[0]), float(y[1]), float(y[2]), s, d[1] / d[0] if d[0] > 0 else np.inf

    def at_x(self, x):
        """The last loading state at x."""
        ok = [pc for pc in self.pieces if pc.x0 - 1e-12 <= x <= pc.x1 + 1e-12]
        if not ok:
            raise ValueError(f"stress {np.exp(x) * self.sig_per_p!r} is outside the reference")
        return self._piece_state(ok[-1], x)

    def at_h(self, h):
        """The loading state at Hertz measure h (h rises along the branch; across a jump the
        stress is that of the jump)."""
        for pc in self.pieces:
            h1 = pc.h1
            if pc.kind == "jump" and h <= h1:
                return pc.x0, h, pc.hp0 - (h1 - h), pc.t, np.inf
            if pc.kind == "elastic" and h <= h1:
                eta = float(self.path.at(pc.t).eta)
                zv = self.Zv(pc.x0) + (h - pc.h0) / eta
                x = 1.5 * np.log(zv / (2.5 * self.th0))
                return self._piece_state(pc, x)
            if pc.kind == "breaking" and h <= h1:
                s = brentq(_h_gap, pc.a, pc.b, args=(pc.sol, h), xtol=1e-15, rtol=1e-15)
                return self._piece_state(pc, float(pc.sol(s)[0]))
        raise ValueError(f"h = {h!r} is beyond the reference's loading branch")

    def pack(self, states) -> dict:
        x, h, hp, t, dhdx = (np.array(v, dtype=float) for v in zip(*states, strict=True))
        pt = self.path.at(t)
        p = np.exp(x)
        return {
            "sigma": p * self.sig_per_p,
            "p": p,
            "h": h,
            "h_p": hp,
            "eps_v": -np.expm1(-1.5 * np.log1p(2.0 * h / 3.0)),
            "eps_p_v": hp,
            "e": (1.0 + self.e0) * (1.0 + 2.0 * h / 3.0) ** -1.5 - 1.0,
            "t": pt.t,
            "lam_min": np.exp(pt.L),
            "D": pt.D,
            "eta": pt.eta,
            "dh_dx": dhdx,
        }


def _h_gap(s, sol, h):
    """h of a dense breaking solution at s, less h."""
    return sol(s)[1] - h


def compaction_reference(
    params,
    lam_min: float,
    D: float,
    sigma_max: float,
    sigma_end: float | None = None,
    kind: str = "oedometric",
    rtol: float = 1e-11,
    path: BreakagePath | None = None,
    max_events: int = 1000,
    chunk: int = 1,
) -> CompactionReference:
    """Stress-controlled reference with compaction (module docstring): ``kind`` "isotropic"
    (control stress p) or "oedometric" (sigma_v) from the seating state at p0 to ``sigma_max``
    (Pa), then, with ``sigma_end``, unloading to it. ``params.coupling_angle`` = 0 is the
    paper's model (the same as :func:`breakmat.models.shen_liu_2019.reference.isotropic_reference` on the axis).
    ``rtol``: the DOP853 tolerance; ``path``: the breakage path through (lam_min, D), if
    computed already; ``chunk``: path intervals per solver call (module docstring).
    """
    if kind not in KINDS:
        raise ValueError(f"kind must be one of {list(KINDS)}; got {kind!r}")
    if path is None:
        path = breakage_path(lam_min, D)
    run = _Run(params, path, kind, rtol, chunk)
    x0 = float(np.log(params.p0))
    x_max = float(run.x_of(sigma_max)[0])
    if not x_max > x0:
        raise ValueError(f"sigma_max must exceed the seating stress; got {sigma_max!r}")
    if sigma_end is not None and not 0 < sigma_end < sigma_max:
        raise ValueError(f"sigma_end must lie in (0, sigma_max); got {sigma_end!r}")
    run.run(x0, x_max, max_events)
    st = run.at_x(x_max)
    run.state_pk = st
    ref = CompactionReference(
        kind, float(sigma_max), sigma_end, path,
        float(np.exp(run.x_yield) * run.sig_per_p), run.jumps, {}, None, run,
    )  # fmt: skip
    ref.peak = {k: v[0] for k, v in run.pack([st]).items()}
    if sigma_end is not None:
        ref.end = {k: v[0] for k, v in ref.unloading([sigma_end]).items()}
    return ref


__all__ = ["CompactionReference", "compaction_reference"]

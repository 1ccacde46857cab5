r"""The breaking step with plastic compaction (THEORY 10), ``coupling_angle`` > 0.

:meth:`ShenLiu2019._block <breakmat.models.shen_liu_2019.material.ShenLiu2019>` calls :func:`breaking` and
:func:`dZ` here instead of :func:`breakmat.models.shen_liu_2019.return_mapping.breaking` and
:func:`~breakmat.models.shen_liu_2019.return_mapping.dZ` when :math:`\tau = \tan^2\omega > 0`; the trial, the onset,
the cone return, the stress and the gradation update are those of
:mod:`breakmat.models.shen_liu_2019.return_mapping`. Notation: :mod:`breakmat.models.shen_liu_2019.compaction`.

The step
    1. Elastic trial and onset :math:`\varepsilon^*`, :math:`Z^*`, :math:`H^*`
       (:func:`breakmat.models.shen_liu_2019.return_mapping.onset_point`), unchanged: no compaction before the
       point breaks.
    2. Crushing jump at the onset strain. Where the yield at the onset strain rises along the
       path the gradation jumps, at that strain, to the first downward crossing of the yield: a
       segment of :mod:`breakmat.models.shen_liu_2019.compaction` with :math:`\Delta H = 0`. A jump is a
       discontinuity of the gradation, not a loading path, so its compaction is taken along Z
       (``radial``: :math:`c_v = c_d = 2/5`, the ellipse's normal on the isotropic axis and the
       oedometric ray): it keeps the stress ratio, meets :math:`\sigma:dH_p = \tau\,d\Phi_b`
       exactly, and gives :math:`\Psi\propto\eta^\tau`, :math:`Z\propto\eta^{2\tau/5}`
       through it. The yield there is :math:`\ln(Q\eta^\tau)` + const: the point jumps where
       :math:`Q_t/Q + \tau\eta_t/\eta > 0` (compaction stabilises: :math:`\eta_t < 0`) and
       lands where :math:`Q\eta^\tau` is back at its onset value, whatever the strain, like the
       paper's jump (:math:`\tau = 0`: at constant stress and strain); the stress drops by
       :math:`(\eta_j/\eta_n)^{3\tau/5}`. Under stress control the same instability is a
       collapse at constant stress (:mod:`breakmat.models.shen_liu_2019.reference_compaction`): a strain-driven
       point cannot hold a constant stress through it.
    3. Hardening, the segment from the landing point with :math:`\Delta H = H - H^*`, to the
       first downward crossing of the yield at the end of the step (or the path end: saturated).

    Each segment solves its yield :math:`F_1 = \phi(t, s) = 0` (from the first crossing of the
    walk of :mod:`breakmat.models.shen_liu_2019.compaction_roots`) together with
    :math:`F_2 = s - \min(\rho^2, \rho_M^2) = 0` (a Newton iteration in (t, s), one evaluation
    where the start's s holds, as on the isotropic axis and the oedometric ray). The cone return
    follows (:func:`breakmat.models.shen_liu_2019.return_mapping.cone_return`): the yield's G and the coefficients are
    those of the returned state, so at the end of the step the yield, the cone and the energy
    rule hold together.

Consistent tangent
    The exact derivative of the above, as :math:`dZ/d\varepsilon = AI + u\otimes m +
    \sum_k v_k\otimes c_k` (:class:`Jac`), built forward: :math:`dZ^* = H'(\varepsilon^*)
    (\alpha I + \Delta\varepsilon\otimes d\alpha)/\eta_n` with :math:`d\alpha` of
    :func:`~breakmat.models.shen_liu_2019.return_mapping.onset_gradient`; per segment, at fixed (t, s),
    :math:`dZ_1 = S_E\,dZ_a + S_\beta\,d\Delta H + \partial_{\eta_a}Z_1\,d\eta_a +
    \partial_{s_a}Z_1\,ds_a` with :math:`S_E = E_dI + \tfrac13(E_v - E_d)\,m\otimes m` (and
    :math:`S_\beta` alike), then :math:`(dt, ds) = -J^{-1}(dF_1, dF_2)` with J the 2 x 2
    Jacobian of :math:`(F_1, F_2)` in (t, s) (dt = 0 at the path end, ds from :math:`F_2` alone
    there; t, s of the segment's start where it does not break) and
    :math:`dZ_1 \mathrel{+}= \partial_tZ_1\otimes dt + \partial_sZ_1\otimes ds`. Finite
    differences check it on every branch (``tests/test_compaction_tangent.py``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import return_mapping as rm
from .compaction import RADIAL, Segment, SegmentValues, evaluate, integral
from .elasticity import dev_tensor
from .yield_roots import clip_to_path, cubic

FREE, TFIXED, NONE = 0, 1, 2  # a segment's (t, s): solved, s only (path end), start's


@dataclass
class _Solved:
    """A segment solved on the k breaking points: its data, (t, s, path interval), the mode
    of each point (:data:`FREE`, :data:`TFIXED`, :data:`NONE`), saturation, and the values at
    (t, s)."""

    seg: Segment
    t: np.ndarray
    s: np.ndarray
    i: np.ndarray
    mode: np.ndarray
    sat: np.ndarray
    sv: SegmentValues
    trivial: bool = False


@dataclass
class CompactionBreaking:
    """What :func:`breaking` gives :func:`dZ` and :func:`step_energies`: the breaking points
    ``a`` (and ``ia``, an index or a slice), the step data of
    :class:`breakmat.models.shen_liu_2019.return_mapping._Breaking` (``b``), the onset (``ons``), the jump and
    hardening segments, and the Z_v and dev Z (tensor components) at the jump's landing
    (``Zv_j``, ``D_j``) and at the end before the cone return (``Zv_1``, ``D_1``)."""

    a: np.ndarray
    ia: np.ndarray | slice
    b: object
    ons: object
    jump: _Solved
    hard: _Solved
    Zv_j: np.ndarray
    D_j: np.ndarray
    Zv_1: np.ndarray
    D_1: np.ndarray


def _coef_segment(mat, eta_a, Zv_a, D_a, s_a, dh, dD, c0, radial=False):
    """A :class:`~breakmat.models.shen_liu_2019.compaction.Segment` with the start's coefficients (2/5 if
    ``radial``)."""
    if radial:
        cv = cd = np.full_like(s_a, RADIAL)
        dcv = dcd = np.zeros_like(s_a)
    else:
        cv, cd, dcv, dcd = mat.compaction.coef(s_a)
    z = np.zeros_like(Zv_a)
    a0 = rm._dot(D_a, D_a)
    a1, a2 = (z, z) if dD is None else (rm._dot(D_a, dD), rm._dot(dD, dD))
    return Segment(
        eta_a, np.log(eta_a), Zv_a, D_a, s_a, cv, cd, dcv, dcd, dh, dD, a0, a1, a2, c0, radial
    )


def breaking(mat, path, tr, a, t_n, t_o, sat_o, where, alpha_tol=1e-8) -> CompactionBreaking:
    """Steps 1-3 of the module docstring on the block's breaking points ``a``; writes t and the
    saturation of those points into ``t_o``, ``sat_o``. The hardening of points with an onset
    alpha <= ``alpha_tol`` and no jump (a committed state on yield, up to rounding) uses the
    start's rate of ln eta (:func:`_start_rate`)."""
    m = t_n.size
    ia = rm._subset(a, m)
    b = rm._Breaking.at_trial(t_n, tr)
    ons = rm.onset_point(mat, tr, a, ia, b)
    law = mat.compaction
    pts = a if isinstance(ia, np.ndarray) else np.arange(m)
    # the jump: a segment at the onset strain
    s_star = np.minimum(ons.r2_s, law.r2_max)
    zero = np.zeros(a.size)
    jseg = _coef_segment(mat, tr.eta_n[ia], ons.Zv_s, ons.dZs, s_star, zero, None, ons.c0_s, True)
    eta_t_n = cubic(path.cubics["eta"], tr.i_n[ia], tr.u_n[ia])[1]
    slope = tr.Qt_n[ia] / tr.Q_n[ia] + (eta_t_n / tr.eta_n[ia]) * law.tau
    up = (ons.psi0 > mat.yield_tol) | (slope > 0)
    t_a = t_n[ia]
    if up.any():
        jump = _solve(mat, path, jseg, t_a, tr.i_n[ia], np.maximum(ons.psi0, 0.0), up, pts, where)
    else:  # no jump in the block: the landing is the onset
        jump = _no_jump(jseg, t_a, tr.i_n[ia], tr.Q_n[ia], tr.Qt_n[ia], eta_t_n)
    sv = jump.sv
    Zv_j, D_j = sv.Zv, sv.Ed * ons.dZs
    # hardening from the landing point
    dH = b.dH[:, ia]
    dh = tr.h[ia] - ons.h_s
    dD = rm._dev(dH)
    hseg = _coef_segment(mat, sv.eta, Zv_j, D_j, jump.s, dh, dD, tr.c0[ia])
    on_yield = b.alpha[ia] <= alpha_tol  # the step starts at the committed state
    hseg.nu, hseg.dnu = _start_rate(mat, tr, ia, hseg, sv, on_yield)
    hseg.wh, hseg.dwh = _weight_slope(tr, ia, on_yield)
    w = 1.0 / sv.eta
    Zv_r = Zv_j + dh * w
    with np.errstate(divide="ignore", invalid="ignore"):
        r2_r = (hseg.a0 + w * (2.0 * hseg.a1 + hseg.a2 * w)) / (Zv_r * Zv_r)
        phi_r = np.log(sv.Q) + 2.5 * np.log(Zv_r) + mat._G(r2_r, derivative=False)[0] - hseg.c0
    go = (phi_r > 0) & (Zv_r > 0) & (sv.Q > 0) & ~jump.sat
    hard = _solve(mat, path, hseg, jump.t, jump.i, phi_r, go, pts, where)
    # the start's rate must predict the step: where it does not (|q| > 1/2 at the end: the
    # quadratic ln eta is no model of the step), the segment again without it
    q = (1.0 + hard.sv.kv) * (hard.sv.L - hseg.nu)
    off = np.abs(q) > 0.5  # nan (no rate) compares False
    if off.any():
        hseg.nu = np.where(off, np.nan, hseg.nu)
        hseg.wh = np.where(off, 0.0, hseg.wh)
        hseg.dnu[:, off] = 0.0
        hseg.dwh[:, off] = 0.0
        hard = _solve(mat, path, hseg, jump.t, jump.i, phi_r, go, pts, where)
    sh = hard.sv
    t_o[ia] = hard.t
    sat_o[ia] = jump.sat | hard.sat
    b.t_j[ia], b.i_j[ia], b.eta_j[ia] = jump.t, jump.i, sv.eta
    b.i_new[ia], b.eta_new[ia] = hard.i, sh.eta
    Zv_1 = sh.Zv
    D_1 = sh.Ed * D_j + sh.bd * dD
    return CompactionBreaking(a, ia, b, ons, jump, hard, Zv_j, D_j, Zv_1, D_1)


def _start_rate(mat, tr, ia, seg, sv, use):
    """The rate nu of ln eta per unit of the hardening segment at its start (the continuous
    consistency there, :func:`breakmat.models.shen_liu_2019.compaction.factors`) and d nu/d eps, where ``use``
    (points whose step starts on yield: the committed state, with the step's whole strain
    increment, then the landing of any crushing jump, ``sv``: both independent of the strain);
    nan and 0 elsewhere. From phi = 0 with dZ = dH/eta + tau F(Z) d ln eta, F the compaction
    direction (:mod:`breakmat.models.shen_liu_2019.compaction`): dt (Q_t/Q + tau (eta_t/eta) g_Z . F) = -(g_Z .
    H'(eps_a) d eps/eta_a + (5/3) m . d eps/(1 - eps_v,a)), d eps = eps - eps_a per unit of
    the segment, g_Z the yield's gradient (without its shear part on the cone)."""
    nu = np.full(seg.Zv_a.size, np.nan)
    dnu = np.zeros_like(seg.D_a)
    k = np.flatnonzero(use)
    if not k.size:
        return nu, dnu
    law = mat.compaction
    En = tr.En[:, ia][:, k]
    dE = tr.E[:, ia][:, k] - En
    bn, dbn, en = tr.beta_n[ia][k], tr.dbeta_n[ia][k], seg.eta_a[k]
    Zv, D = seg.Zv_a[k], seg.D_a[:, k]
    Za = _eng(Zv, D)
    # on the cone the return keeps rho at rho_M: the yield there depends on Z_v alone
    r2 = rm._dot(D, D) / (Zv * Zv)
    r2 = np.where(seg.s_a[k] >= law.r2_max * (1.0 - 1e-12), law.r2_max * (1.0 + 1e-9), r2)
    gZ = rm.yield_gradient(mat, Za, (Zv, r2))
    F = _eng(law.tau * seg.cv_a[k] * Zv, law.tau * seg.cd_a[k] * D)
    lq = sv.eta_t[k] / en
    den = sv.Q_t[k] / sv.Q[k] + lq * rm._plain(gZ, F)
    # the covector of the numerator: H'(eps_a)^T gZ / eta_a + (5/3) m/(1 - eps_v,a)
    cov = (bn / en) * gZ
    cov[:3] += -(dbn / en) * rm._plain(En, gZ) + (5.0 / 3.0) / (1.0 + En[0] + En[1] + En[2])
    ok = den < 0
    with np.errstate(divide="ignore", invalid="ignore"):
        g = np.where(ok, -lq / den, 0.0)
    nu[k] = np.where(ok, g * rm._plain(cov, dE), np.nan)
    dnu[:, k] = g * cov
    return nu, dnu


def _weight_slope(tr, ia, use):
    """The slope wh of the weight 1 + wh (lam - 1/2) of the Hertz increment along the step,
    dh/dlam = h'(eps_v(lam)) Delta eps_v, linear between the step's ends: wh = (h'_1 - h'_n)
    Delta eps_v / Delta h, and d wh/d eps, where ``use`` (0 elsewhere)."""
    x, xa = tr.ev[ia], tr.ev_n[ia]
    hp, hpa = tr.hp[ia], tr.hp_n[ia]
    dh, d = tr.h[ia] - tr.h_n[ia], x - xa
    ok = use & (np.abs(dh) > 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        a = hp - hpa
        wh = np.where(ok, a * d / dh, 0.0)
        # d/d eps_v with h'' = (5/3) h'/(1 - eps_v), then d eps_v/d eps = -m
        dw = np.where(ok, ((5.0 / 3.0) * hp / (1.0 - x) * d + a) / dh - wh * hp / dh, 0.0)
    dwh = np.zeros((tr.E.shape[0], wh.size))
    dwh[:3] = -dw
    return wh, dwh


@dataclass
class _Start:
    """The values of a segment at its start (E = 1) that its users read (:func:`_no_jump`)."""

    Zv: np.ndarray
    Ed: np.ndarray
    eta: np.ndarray
    eta_t: np.ndarray
    Q: np.ndarray
    Q_t: np.ndarray
    L: np.ndarray
    kv: np.ndarray
    kd: np.ndarray


def _no_jump(seg, t_a, i_a, Q, Q_t, eta_t) -> _Solved:
    """The crushing jump of a block where no point jumps: every point stays at its onset."""
    one, zero = np.ones_like(t_a), np.zeros_like(t_a)
    sv = _Start(seg.Zv_a, one, seg.eta_a, eta_t, Q, Q_t, zero, zero, zero)
    sol = _Solved(seg, t_a.copy(), seg.s_a.copy(), i_a.copy(), np.full(t_a.size, NONE),
                  np.zeros(t_a.size, dtype=bool), sv)  # fmt: skip
    sol.trivial = True
    return sol


def _solve(mat, path, seg: Segment, t0, start0, phi0, walking, pts, where) -> _Solved:
    """The segment's (t, s) on its points: the walk of :mod:`breakmat.models.shen_liu_2019.compaction_roots` where
    ``walking`` (phi(t0) = ``phi0`` >= 0; exact for a crushing jump, a start for a hardening
    stretch), then Newton in (t, s) (in s alone at the path end); (t0, s_a) elsewhere.
    ``pts`` maps the points to the block's indices (for failures, recorded in ``where``)."""
    law = mat.compaction
    t, s, i = t0.copy(), seg.s_a.copy(), start0.copy()
    mode = np.full(t0.size, NONE)
    sat = np.zeros(t0.size, dtype=bool)
    wk = np.flatnonzero(walking)
    if wk.size:
        roots = mat._compaction_roots(path)
        tol = dict(root_tol=mat.root_tol, yield_tol=mat.yield_tol, max_iter=mat.max_iter)
        res = roots.walk(t0[wk], phi0[wk], start0[wk], seg, wk, mat._G, **tol)
        rm.check(res, pts[wk], where)
        t[wk], i[wk], sat[wk] = res["t"], res["interval"], res["saturated"]
        mode[wk] = np.where(res["saturated"], TFIXED, FREE)
        v = _newton(mat, path, seg, t, s, i, mode, wk, t0, pts, where)
        if wk.size == t.size:  # every point walked: the last evaluation is the state
            return _Solved(seg, t, s, i, mode, sat, v)
    return _Solved(seg, t, s, i, mode, sat, evaluate(law, path, seg, t, i, s, mat._G))


def _newton(mat, path, seg, t, s, i, mode, idx, t_lo, pts, where, s_tol=1e-13):
    """Newton in (t, s) on F1 = F2 = 0 (in s on F2 where t is fixed) for the points ``idx``,
    in place; a point has converged when its correction is below ``root_tol`` in t (or |F1|
    below ``yield_tol``) and ``s_tol`` in s, and stays where it is; returns the segment's values
    (:func:`~breakmat.models.shen_liu_2019.compaction.evaluate`) at the points ``idx`` of the last evaluation, once
    all have converged."""
    law = mat.compaction
    roots = mat._path_roots(path)
    t_hi = path.t[-1]
    sub = seg if idx.size == t.size else _Sub(seg, idx)
    # first Newton in t at the start's s (the walk's root is that of a nearby rule), without
    # the s-derivatives, until the correction is small enough that the next one is below
    # root_tol (quadratic convergence); then in (t, s), which confirms it
    free = np.flatnonzero(mode[idx] == FREE)
    for _ in range(mat.max_iter):
        if not free.size:
            break
        k = idx[free]
        sk = sub if free.size == idx.size else _Sub(sub, free)
        F1, F1_t = evaluate(law, path, sk, t[k], i[k], s[k], mat._G, light=True)
        with np.errstate(divide="ignore", invalid="ignore"):
            dt = -F1 / F1_t
        ok = np.isfinite(dt)
        dt = np.where(ok, dt, 0.0)
        t[k] = np.minimum(np.maximum(t[k] + dt, t_lo[k]), t_hi)
        i[k] = roots.locate(clip_to_path(path, t[k]))
        free = free[ok & (np.abs(dt) > np.sqrt(mat.root_tol) * (1.0 + np.abs(t[k])))]
    moving = np.arange(idx.size)
    for _ in range(mat.max_iter):
        v = evaluate(law, path, sub, t[idx], i[idx], s[idx], mat._G)
        free = mode[idx] == FREE
        det = v.F1_t * v.F2_s - v.F1_s * v.F2_t
        with np.errstate(divide="ignore", invalid="ignore"):
            dt = np.where(free, (v.F1_s * v.F2 - v.F2_s * v.F1) / det, 0.0)
            ds = np.where(free, (v.F2_t * v.F1 - v.F1_t * v.F2) / det, -v.F2 / v.F2_s)
        # t converged: a correction below root_tol, or the yield met to its rounding (where the
        # iterate alone may cycle by an ulp)
        done_t = (np.abs(dt) <= mat.root_tol * (1.0 + np.abs(t[idx]))) | (
            np.abs(v.F1) <= mat.yield_tol
        )
        done = (done_t | ~free) & (np.abs(ds) <= s_tol)
        moving = moving[~done[moving]]
        if not moving.size:
            return v
        k = idx[moving]
        t[k] = np.minimum(np.maximum(t[k] + dt[moving], t_lo[k]), t_hi)
        s[k] = np.minimum(np.maximum(s[k] + ds[moving], 0.0), law.r2_max)
        i[k] = roots.locate(clip_to_path(path, t[k]))
    res = {"converged": np.zeros(moving.size, dtype=bool), "phi": np.full(moving.size, np.inf)}
    rm.check(res, pts[idx[moving]], where)
    return v


class _Sub:
    """The points ``idx`` of a :class:`~breakmat.models.shen_liu_2019.compaction.Segment` (its fields indexed)."""

    def __init__(self, seg, idx):
        for name, v in vars(seg).items():
            setattr(self, name, v if v is None or isinstance(v, bool) else v[..., idx])


# ---------------------------------------------------------------------- the tangent


class Jac:
    """dX/d eps = A I + u (x) m + sum of vec (x) cov over ``terms`` (a dict: equal names share
    their covector), component-major: A (k,), u, vec, cov (ncomp, k)."""

    def __init__(self, A, u, terms=None):
        self.A, self.u, self.terms = A, u, dict(terms or {})

    def add(self, name, vec, cov):
        if name in self.terms:
            vec = vec + self.terms[name][0]
        self.terms[name] = (vec, cov)

    def scaled(self, Ev, Ed):
        """S J with S = E_d I + (E_v - E_d)/3 m (x) m (module docstring)."""
        c = (Ev - Ed) / 3.0

        def S(x):
            y = Ed * x
            y[:3] += c * (x[0] + x[1] + x[2])
            return y

        u = S(self.u)
        u[:3] += c * self.A
        return Jac(Ed * self.A, u, {n: (S(v), cv) for n, (v, cv) in self.terms.items()})

    def plus(self, other):
        out = Jac(self.A + other.A, self.u + other.u, self.terms)
        for n, (v, cv) in other.terms.items():
            out.add(n, v, cv)
        return out

    def gT(self, g):
        """The covector g^T J."""
        out = self.A * g
        out[:3] += rm._plain(g, self.u)
        for vec, cov in self.terms.values():
            out += rm._plain(g, vec) * cov
        return out


def _eng(Zv, D):
    """The engineering-shear vector with Z_v and dev Z (tensor components) ``D``."""
    Z = D.copy()
    Z[:3] -= Zv / 3.0
    Z[3:] *= 2.0
    return Z


def _rho_gradient(Z, Zv, r2, capped):
    """d rho^2/dZ (a covector; 0 where capped): (2/Z_v^2)(dev Z + rho^2 Z_v m)."""
    g = (2.0 / (Zv * Zv)) * dev_tensor(Z, Zv)
    g[:3] += 2.0 * r2 / Zv
    g[:, capped] = 0.0
    return g


def _segment_jac(mat, sol: _Solved, Ja: Jac, JdH, dc0, dt_a, ds_a, deta_a, name):
    """dZ/d eps at the end of a segment (module docstring) from that of its start ``Ja``, of its
    Delta H ``JdH`` (None for a jump), the covectors of its c0, t_a, s_a and eta_a (None:
    zero); ``name`` tells the segment's terms from its start's. Returns the Jacobian and the
    covectors dt, ds of the end."""
    seg, v = sol.seg, sol.sv
    tau, wa = mat.compaction.tau, 1.0 / seg.eta_a
    dD = np.zeros_like(seg.D_a) if seg.dD is None else seg.dD

    def vec(Ev_x, Ed_x, bv_x, bd_x):
        return _eng(Ev_x * seg.Zv_a + bv_x * seg.dh, seg.D_a * Ed_x + dD * bd_x)

    J = Ja.scaled(v.Ev, v.Ed)
    if JdH is not None:
        J = J.plus(JdH.scaled(v.bv, v.bd))
    if ds_a is not None:  # the start's coefficients
        cv, cd = 0.5 * tau * seg.dcv_a, 0.5 * tau * seg.dcd_a
        Ev_c, Ed_c = v.Ev * v.L * cv, v.Ed * v.L * cd
        J.add(name + "ds_a", vec(Ev_c, Ed_c, v.bv_k * cv, v.bd_k * cd), ds_a)
    if seg.dnu is not None:  # the start's rate of ln eta, the weight of the Hertz increment
        J.add(name + "dnu", vec(0.0, 0.0, v.bv_n, v.bd_n), seg.dnu)
        J.add(name + "dwh", vec(0.0, 0.0, v.bv_w, v.bd_w), seg.dwh)
    if deta_a is not None:  # the start's eta (the landing point of a jump)
        Ev_e, Ed_e = -v.Ev * v.kv * wa, -v.Ed * v.kd * wa
        bv_e, bd_e = -(v.bv + v.bv_L) * wa, -(v.bd + v.bd_L) * wa
        J.add(name + "deta_a", vec(Ev_e, Ed_e, bv_e, bd_e), deta_a)
    Z = _eng(v.Zv, v.Ed * seg.D_a + v.bd * dD)
    gZ = rm.yield_gradient(mat, Z, (v.Zv, v.r2))
    gR = _rho_gradient(Z, v.Zv, v.r2, v.capped)
    F1e = J.gT(gZ)
    if dc0 is not None:
        F1e -= dc0
    F2e = -J.gT(gR)
    zero = np.zeros_like(F1e)
    dt = zero if dt_a is None else dt_a.copy()
    ds = zero if ds_a is None else ds_a.copy()
    free, fix = sol.mode == FREE, sol.mode == TFIXED
    det = v.F1_t * v.F2_s - v.F1_s * v.F2_t
    with np.errstate(divide="ignore", invalid="ignore"):
        dt_f = -(v.F2_s * F1e - v.F1_s * F2e) / det
        ds_f = -(v.F1_t * F2e - v.F2_t * F1e) / det
        ds_x = -F2e / v.F2_s
    dt = np.where(free, dt_f, np.where(fix, 0.0, dt))
    ds = np.where(free, ds_f, np.where(fix, ds_x, ds))
    J.add(name + "dt", vec(v.Ev_t, v.Ed_t, v.bv_t, v.bd_t), dt)
    J.add(name + "ds", vec(v.Ev_s, v.Ed_s, v.bv_s, v.bd_s), ds)
    return J, dt, ds


def dZ(mat, tr, cb: CompactionBreaking | None):
    """Z at the end of the step before the cone return and its Jacobian (A, u, terms) in the
    form of :func:`breakmat.models.shen_liu_2019.return_mapping.dZ`, for the block (the elastic trial at the points
    that do not break)."""
    E, eta_n, beta, dbeta = tr.E, tr.eta_n, tr.beta, tr.dbeta
    w = 1.0 / eta_n
    A, u = w * beta, -(w * dbeta) * E
    if cb is None:
        return tr.Ztr, A, u, [], None
    a, ia, b, ons = cb.a, cb.ia, cb.b, cb.ons
    Es, al, en = b.Es[:, ia], b.alpha[ia], eta_n[ia]
    Ea, ba, dba = E[:, ia], beta[ia], dbeta[ia]
    mvec = np.zeros_like(Es)
    mvec[:3] = 1.0
    # Z* = Z_n + (H(eps*) - H_n)/eta_n, eps* = eps_n + alpha (eps - eps_n)
    Js = Jac(al * b.beta_s[ia] / en, -(al * b.dbeta_s[ia] / en) * Es)
    dE = Ea - tr.En[:, ia]
    ev_s = -(Es[0] + Es[1] + Es[2])
    dc0s = (-(5.0 / 3.0) / (1.0 - ev_s)) * (al * mvec)
    inter = np.flatnonzero((b.alpha > 0) & (b.alpha < 1))
    any_inter = bool(inter.size)
    if any_inter:
        dal_full, vk = rm.onset_gradient(mat, tr, b, inter)
        dal = dal_full[:, ia]
        v_al = np.zeros_like(E)
        v_al[:, inter] = vk
        Js.add("alpha", v_al[:, ia] / en, dal)
        dc0s += (-(5.0 / 3.0) / (1.0 - ev_s) * (dE[0] + dE[1] + dE[2])) * dal
    JdH = Jac(ba - en * Js.A, -dba * Ea - en * Js.u)
    for n, (v, c) in Js.terms.items():
        JdH.add(n, -en * v, c)
    ds_s = None
    if any_inter:
        gR = _rho_gradient(ons.Zs, ons.Zv_s, ons.r2_s, ons.r2_s > mat.compaction.r2_max)
        ds_s = Js.gT(gR)
    dc0s = dc0s if any_inter else None
    if cb.jump.trivial:  # every point stays at its onset: Z_j = Z*, t_j = t_n, s_j = s*
        Jj, dt_j = Js, np.zeros_like(Es)
        ds_j = np.zeros_like(Es) if ds_s is None else ds_s
    else:
        Jj, dt_j, ds_j = _segment_jac(mat, cb.jump, Js, None, dc0s, None, ds_s, None, "jump_")
    dc0 = (-(5.0 / 3.0) / (1.0 - tr.ev[ia])) * mvec
    deta_j = cb.jump.sv.eta_t * dt_j
    J1, _, _ = _segment_jac(mat, cb.hard, Jj, JdH, dc0, dt_j, ds_j, deta_j, "hard_")
    Z = tr.Ztr.copy()
    Z[:, ia] = _eng(cb.Zv_1, cb.D_1)
    A = A.copy()
    A[ia] = J1.A
    u = u.copy()
    u[:, ia] = J1.u
    terms = []
    for vec, cov in J1.terms.values():
        if a.size == E.shape[1]:
            terms.append((vec, cov))
        else:
            fv, fc = np.zeros_like(E), np.zeros_like(E)
            fv[:, a], fc[:, a] = vec, cov
            terms.append((fv, fc))
    return Z, A, u, terms, None


# ---------------------------------------------------------------------- energies


def step_energies(mat, path, tr, cb, Ztr, Z, sig, ret, t_n, moved, zr, out):
    """The step's released energy, shear dissipation, surface energy, compaction dissipation and
    plastic Hertz strain increment per point (THEORY 8 and 10; :mod:`breakmat.models.shen_liu_2019.compaction`,
    Energies and plastic strain of a segment) into the five arrays ``out`` (the last (m,
    ncomp)); ``moved`` are the points whose path coordinate moved
    (:func:`breakmat.models.shen_liu_2019.return_mapping.gradation_into`)."""
    rel_o, shear_o, surf_o, comp_o, hp_o = out
    for o in out:
        o[...] = 0.0
    eta_1 = tr.eta_n if cb is None else cb.b.eta_new
    if ret.size:  # backward Euler: eta_{n+1} sigma_{n+1} : (Z_trial - Z_{n+1})
        shear_o[ret] = eta_1[ret] * rm._plain(sig[:, ret], Ztr[:, ret] - Z[:, ret])
    if not moved.size:
        return
    ia, ons, jv, hv = cb.ia, cb.ons, cb.jump.sv, cb.hard.sv
    tau = mat.compaction.tau
    psi_s = rm.psi(mat, ons.Zs)
    psi_j = rm.psi(mat, _eng(cb.Zv_j, cb.D_j))
    Z1 = Z[:, ia]
    psi_1 = rm.psi(mat, Z1, tuple(x[ia] for x in zr))
    eta_n, eta_j = tr.eta_n[ia], jv.eta
    rel = integral(psi_s, psi_j, eta_n, jv.L, tau) + integral(psi_j, psi_1, eta_j, hv.L, 0.0)
    rel_o[ia] = rel
    comp_o[ia] = tau * rel
    # Delta h_p = k/(1+k) (Delta h - Delta(eta Z_v)), dev alike (module docstring of
    # breakmat.models.shen_liu_2019.compaction): the jump (Delta H = 0), then the hardening to the state before the
    # cone return
    eta_1 = hv.eta
    kj, kh = jv.kv / (1.0 + jv.kv), hv.kv / (1.0 + hv.kv)
    dhp = kj * (eta_n * ons.Zv_s - eta_j * cb.Zv_j)
    dhp += kh * (cb.hard.seg.dh - (eta_1 * cb.Zv_1 - eta_j * cb.Zv_j))
    kj, kh = jv.kd / (1.0 + jv.kd), hv.kd / (1.0 + hv.kd)
    dDp = kj * (eta_n * ons.dZs - eta_j * cb.D_j)
    dDp += kh * (cb.hard.seg.dD - (eta_1 * cb.D_1 - eta_j * cb.D_j))
    hp_o[ia] = _eng(dhp, dDp).T
    surf_o[moved.idx] = rm.surface_energy(mat, path, tr, cb.b, moved)

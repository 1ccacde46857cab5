r"""Plastic compaction from breakage (THEORY 10): the law, and one segment of its step rule.

The law
    With the coupling angle :math:`\omega` (``coupling_angle``, :math:`\tau = \tan^2\omega`) the
    plastic Hertz strain :math:`H_p` moves while the point breaks, by the energy rule
    :math:`\sigma:dH_p = \tau\,d\Phi_b`, :math:`d\Phi_b = -\Psi(Z)\,d\eta` (THEORY 8), along the
    normal of the modified-Cam-clay ellipse :math:`f = q^2 + M_p^2 p(p - p_c)` through the current
    stress, :math:`M_p^2 = x^2 + 3x`, :math:`x = 3(1-K_0)/(1+2K_0)`:

    .. math:: \frac{\partial f}{\partial\sigma} = g = 3s - \frac{M_p^2p^2 - q^2}{3p}\,I,
              \qquad \sigma:g = M_p^2p^2 + q^2,\qquad
              dH_p = \tau\,d\Phi_b\,\frac{g}{\sigma:g}

    (:func:`direction`; s = dev sigma). This is THEORY 10's
    :math:`dH_p = dh_p[-\tfrac13 I + \sqrt{3/2}\,(2\eta_s/(M_p^2-\eta_s^2))\,n]` with
    :math:`dh_p = \tau\,d\Phi_b(M_p^2-\eta_s^2)/(p(M_p^2+\eta_s^2))`, written without the
    singular unit deviator n: :math:`-\mathrm{tr}\,dH_p = dh_p` and
    :math:`d\varepsilon^p_v : d\varepsilon^p_s = (M_p^2 - \eta_s^2) : 2\eta_s`. The elastic law of
    THEORY 3 acts on the rest, :math:`dZ = (dH - dH_p)/\eta`.

In Z (the potential of THEORY 3)
    With :math:`\Psi = AZ_v^{5/2}f(\rho)`, :math:`p = AZ_v^{3/2}g(\rho)` and
    :math:`\mathrm{dev}\,\sigma = 4bAZ_v^{3/2}(1+\rho^2)\,\mathrm{dev}Z/Z_v`
    (:mod:`breakmat.models.shen_liu_2019.elasticity`), :math:`\Psi\,g/(\sigma:g)` is homogeneous of degree 1 in Z and
    keeps its volumetric and deviatoric parts apart:

    .. math:: \Psi\frac{g}{\sigma:g} = -c_v(\rho^2)\,\frac{Z_v}{3}I + c_d(\rho^2)\,\mathrm{dev}Z,
              \qquad c_v = \frac{f\,(M_p^2g^2 - k)}{g\,(M_p^2g^2 + k)},\quad
              c_d = \frac{12b\,f\,(1+\rho^2)}{M_p^2g^2 + k},

    :math:`k = (q/(AZ_v^{3/2}))^2 = 24b^2(1+\rho^2)^2\rho^2` (:meth:`CompactionLaw.coef`). So
    :math:`dZ_v = \tau c_v Z_v\,d\ln\eta + dh/\eta`, :math:`d\,\mathrm{dev}Z = \tau c_d\,\mathrm{dev}
    Z\,d\ln\eta + d\,\mathrm{dev}H/\eta`. Properties (tested in ``tests/test_compaction_law.py``):
    on the isotropic axis :math:`c_v = 2/5`; on the oedometric ray (:math:`\rho^2 = 2/3`)
    :math:`c_v = c_d = 2/5` for every :math:`K_0` (THEORY 10's :math:`(1+16b/9)(1+2K_0)/3 = 1`), so
    there :math:`dh_p = -\tfrac25\tau Z_v\,d\eta` with :math:`dH_p` uniaxial and the lateral ratio
    stays :math:`K_0`; :math:`c_d < c_v` below the ray and :math:`c_d > c_v` above it, so at a fixed
    strain compaction draws :math:`\rho` towards the ray. Along any breakage at a fixed strain
    :math:`\sigma:dZ = \tau\Psi\,d\ln\eta`, i.e. :math:`\Psi \propto \eta^\tau` exactly.

The step rule of one segment (a crushing jump or a hardening stretch)
    From :math:`(Z_a, \eta_a)` at path coordinate :math:`t_a` to t, with the Hertz strain
    increment :math:`\Delta H` of the segment (zero for a jump), :math:`L = \ln(\eta(t)/\eta_a)`,
    the integrating factors :math:`E_v = e^{k_vL}`, :math:`E_d = e^{k_dL}` with the trapezoidal
    exponents :math:`k_{v,d} = \tfrac\tau2(c_{v,d}(\rho_a^2) + c_{v,d}(s))`,

    .. math:: Z_v = E_vZ_{v,a} + \beta_v\Delta h,\qquad \mathrm{dev}Z = E_d\,\mathrm{dev}Z_a
              + \beta_d\,\mathrm{dev}\Delta H,\qquad \beta_{v,d} = \tfrac12\left(E_{v,d}/\eta_a
              + 1/\eta(t)\right),

    and s the (capped) :math:`\rho^2` of the end state: :math:`s = \min(\rho^2, \rho_M^2)`, the
    compaction of the returned state on the shear cone. It is the trapezoidal rule in
    :math:`\eta^{-1}` of :mod:`breakmat.models.shen_liu_2019.return_mapping` (:math:`E = 1` for :math:`\tau = 0`) on
    the integrating-factor form :math:`d(Z/E) = dH/(\eta E)`: second order, exact for a crushing
    jump on the isotropic axis and the oedometric ray (constant c), and
    :math:`E \in (0, 1]` for any jump. :class:`Segment` evaluates it with its derivatives in t
    and s; :mod:`breakmat.models.shen_liu_2019.compaction_step` solves it with the yield.

Energies and plastic strain of a segment
    With :math:`I_k(X_a, X_1) = \eta_a\,\tfrac12(X_a + X_1 e^{-kL})(1 - e^{(1+k)L})/(1+k)`
    (:func:`integral`, :math:`\approx -\int X\,d\eta`, exact for :math:`X \propto \eta^k`, the
    trapezoid for k = 0): :math:`\Delta\Phi_b = I_\tau(\Psi_a, \Psi_1)` over a crushing jump
    (exact there: :math:`\Psi\propto\eta^\tau`), :math:`I_0` over a hardening stretch, and
    :math:`\Delta\Phi_p = \tau\,\Delta\Phi_b`. The plastic strain follows from
    :math:`d(\eta Z_v) = Z_v\,d\eta + dh - dh_p` and :math:`Z_v\,d\eta = -dh_p/k_v`:
    :math:`\Delta h_p = \tfrac{k_v}{1+k_v}(\Delta h - \Delta(\eta Z_v))`, and alike
    :math:`\Delta\,\mathrm{dev}H_p = \tfrac{k_d}{1+k_d}(\mathrm{dev}\Delta H -
    \Delta(\eta\,\mathrm{dev}Z))` (Z before the cone return), exact for constant
    coefficients (the isotropic axis, the oedometric ray, a crushing jump).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .elasticity import lateral_shear_ratio
from .yield_roots import cubic

#: c_v = c_d on the isotropic axis and the oedometric ray: compaction along Z (radial)
RADIAL = 0.4


class CompactionLaw:
    """The coefficients of THEORY 10 for one material: ``tau`` = tan^2(omega), ``b`` of the
    potential (THEORY 3), ``k0`` and the cone's ``r2_max`` = rho_M^2 (THEORY 6, the cap of
    rho^2)."""

    def __init__(self, tau: float, b: float, k0: float, r2_max: float):
        x = lateral_shear_ratio(k0)
        self.tau = float(tau)
        self.b = float(b)
        self.Mp2 = x * x + 3.0 * x
        self.r2_max = float(r2_max)

    def coef(self, r2):
        """c_v, c_d (module docstring) and their derivatives in rho^2 at ``r2`` (clipped to
        [0, r2_max]; the derivatives are 0 beyond r2_max)."""
        b, Mp2 = self.b, self.Mp2
        over = r2 > self.r2_max
        r = np.minimum(np.maximum(r2, 0.0), self.r2_max)
        f = 1.0 + b * r * (2.0 + r)
        df = 2.0 * b * (1.0 + r)
        g = 2.5 + b * r * (1.0 - 1.5 * r)
        dg = b * (1.0 - 3.0 * r)
        k = 24.0 * b * b * (1.0 + r) ** 2 * r
        dk = 24.0 * b * b * (1.0 + r) * (1.0 + 3.0 * r)
        P = Mp2 * g * g
        dP = 2.0 * Mp2 * g * dg
        iden = 1.0 / (P + k)
        dden = dP + dk
        cv = f * (P - k) * iden / g
        dcv = ((df * (P - k) + f * (dP - dk)) * iden - cv * (dg + g * dden * iden)) / g
        cd = 12.0 * b * f * (1.0 + r) * iden
        dcd = 12.0 * b * (df * (1.0 + r) + f) * iden - cd * dden * iden
        if np.any(over):
            dcv = np.where(over, 0.0, dcv)
            dcd = np.where(over, 0.0, dcd)
        return cv, cd, dcv, dcd


def direction(sigma, Mp2):
    """The compaction direction g / (sigma : g) of the module docstring at stresses ``sigma``
    (..., ncomp; tensor shear, tension positive), as an engineering-shear strain vector: so that
    sigma . N = 1 (the plain dot product of the layouts). For checks; the update works in Z."""
    sigma = np.asarray(sigma, dtype=float)
    p = -sigma[..., :3].sum(-1) / 3.0
    s = sigma.copy()
    s[..., :3] += p[..., None]
    q2 = 1.5 * ((s[..., :3] ** 2).sum(-1) + 2.0 * (s[..., 3:] ** 2).sum(-1))
    g = 3.0 * s
    g[..., 3:] *= 2.0  # engineering shear
    g[..., :3] -= ((Mp2 * p * p - q2) / (3.0 * p))[..., None]
    return g / (Mp2 * p * p + q2)[..., None]


def moments(z, n_max=5):
    """M_n(z) = int_0^1 lam^n e^(z lam) dlam for n = 0..n_max: for |z| < 1 M_(n_max) by its series
    sum_j z^j/(j! (n_max + j + 1)) (as many terms as the largest |z| needs for 1e-16) and the
    stable downward recurrence M_(n-1) = (e^z - z M_n)/n; elsewhere the upward one."""
    ez = np.exp(z)
    small = np.abs(z) < 1.0
    zs = np.where(small, z, 0.0)
    zmax = float(np.abs(zs).max()) if zs.size else 0.0
    terms = int(np.searchsorted(_SERIES_REACH, zmax))
    acc = np.full_like(zs, 1.0 / (math.factorial(terms) * (n_max + terms + 1)))
    for j in range(terms - 1, -1, -1):
        acc = acc * zs + 1.0 / (math.factorial(j) * (n_max + j + 1))
    M = [acc]
    for n in range(n_max, 0, -1):
        M.append((ez - zs * M[-1]) / n)
    M = M[::-1]
    if not small.all():
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            up = [np.expm1(z) / z]
            for n in range(1, n_max + 1):
                up.append((ez - n * up[-1]) / z)
        M = [np.where(small, a, b) for a, b in zip(M, up, strict=True)]
    return M


#: _SERIES_REACH[T]: the largest |z| for which the series of :func:`moments` to z^T is exact to
#: 1e-16 (the first omitted term, z^(T+1)/(T+1)!, below it)
_SERIES_REACH = np.array([(1e-16 * math.factorial(T + 1)) ** (1.0 / (T + 1)) for T in range(40)])


def factors(L, k, wa, nu=None, wh=None):
    """The integrating factor E = e^(kL) and beta = E I/eta_a (module docstring), with
    dbeta/dL and dbeta/dk; ``wa`` = 1/eta_a. Without ``nu``, I = phi_1(z) = (e^z - 1)/z,
    z = -(1+k) L (ln eta linear along the segment); with the start's rate ``nu`` of ln eta per
    unit of the segment (nan: none), the quadratic ln eta of the module docstring, I to
    second order in q = (1+k)(L - nu) (clipped to [-1, 1]), with the linear weight
    1 + ``wh`` (lam - 1/2) of the Hertz increment along the segment, and also dbeta/dnu and
    dbeta/dwh."""
    if nu is not None:
        return _factors_curved(L, k, wa, nu, wh)
    E = np.exp(k * L)
    z = -(1.0 + k) * L
    small = np.abs(z) < 1e-3
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        back = np.exp(-L)
        beta = wa * (back - E) / z
        b_L = wa * ((-back - k * E) + (1.0 + k) * (back - E) / z) / z
        b_k = wa * L * (-E + (back - E) / z) / z
    if small.any():
        zs = np.where(small, z, 0.0)
        phi = 1.0 + zs * (0.5 + zs * (1.0 / 6.0 + zs * (1.0 / 24.0 + zs / 120.0)))
        dphi = 0.5 + zs * (1.0 / 3.0 + zs * (0.125 + zs * (1.0 / 30.0 + zs / 144.0)))
        beta = np.where(small, wa * E * phi, beta)
        b_L = np.where(small, wa * E * (k * phi - (1.0 + k) * dphi), b_L)
        b_k = np.where(small, wa * E * L * (phi - dphi), b_k)
    return E, beta, b_L, b_k


def _factors_curved(L, k, wa, nu, wh):
    """:func:`factors` with the start's rate nu and the weight's slope wh."""
    E = np.exp(k * L)
    k1 = 1.0 + k
    z = -k1 * L
    q = k1 * (L - nu)
    free = np.abs(q) <= 1.0  # nan (no rate) is not free: q = 0 there
    q = np.where(free, q, np.where(q > 1.0, 1.0, np.where(q < -1.0, -1.0, 0.0)))
    M0, M1, M2, M3, M4, M5 = moments(z)
    h2 = 0.5 * q * q
    d1, d2, d3 = M1 - M2, M2 - 2.0 * M3 + M4, M3 - 2.0 * M4 + M5
    # int g (lam - 1/2) to first order in q, for the weight of the Hertz increment
    c1, c2 = 1.5 * M2 - M3 - 0.5 * M1, 1.5 * M3 - M4 - 0.5 * M2  # of lam (1-lam)(lam - 1/2)
    Jw = (M1 - 0.5 * M0) + q * c1
    Jw_z = (M2 - 0.5 * M1) + q * c2
    Jw_q = np.where(free, c1, 0.0)
    w = 0.0 if wh is None else wh
    I = M0 + q * d1 + h2 * d2 + w * Jw
    I_z = M1 + q * (M2 - M3) + h2 * d3 + w * Jw_z
    I_q = np.where(free, d1 + q * d2, 0.0) + w * Jw_q
    beta = wa * E * I
    b_L = wa * E * (k * I - k1 * I_z + k1 * I_q)
    b_k = wa * E * (L * I - L * I_z + (L - np.where(free, nu, L)) * I_q)
    b_n = -wa * E * k1 * I_q
    return E, beta, b_L, b_k, b_n, wa * E * Jw


def integral(X_a, X_1, eta_a, L, k):
    """I_k(X_a, X_1) of the module docstring (X_a, X_1 scalars or (ncomp, m) vectors)."""
    with np.errstate(over="ignore"):
        back = np.exp(-k * L)
    return eta_a * 0.5 * (X_a + X_1 * back) * (-np.expm1((1.0 + k) * L) / (1.0 + k))


@dataclass
class Segment:
    """One segment of the step rule (module docstring) for k points, component-major.

    ``eta_a``, ``lneta_a``: eta and ln eta at the start; ``Zv_a`` and ``D_a`` (tensor
    components, (ncomp, k)): Z_v and dev Z there; ``s_a``: its capped rho^2, with ``cv_a``,
    ``cd_a``, ``dcv_a``, ``dcd_a`` the coefficients and their slopes there; ``dh`` and ``dD``
    (tensor components): the segment's Delta h and dev Delta H; ``a0``, ``a1``, ``a2``:
    |dev Z_a|^2, dev Z_a : dev Delta H and |dev Delta H|^2; ``c0``: C - (5/3) ln(1+e) at the
    segment's strain (the yield is ln Q + (5/2) ln Z_v + G(rho^2) - c0). ``radial``: the
    coefficients are 2/5 whatever s (the crushing jump, :mod:`breakmat.models.shen_liu_2019.compaction_step`); the
    start's are then 2/5 too. ``nu`` and ``dnu``: the start's rate of ln eta per unit of the
    segment (nan where unknown, the default) and its derivative in the strain (a covector,
    (ncomp, k); None: zero), and ``wh``, ``dwh``: the slope of the weight of the Hertz
    increment along the segment (0 by default) and its derivative, for :func:`factors`."""

    eta_a: np.ndarray
    lneta_a: np.ndarray
    Zv_a: np.ndarray
    D_a: np.ndarray
    s_a: np.ndarray
    cv_a: np.ndarray
    cd_a: np.ndarray
    dcv_a: np.ndarray
    dcd_a: np.ndarray
    dh: np.ndarray
    dD: np.ndarray | None
    a0: np.ndarray
    a1: np.ndarray
    a2: np.ndarray
    c0: np.ndarray
    radial: bool = False
    nu: np.ndarray | None = None
    dnu: np.ndarray | None = None
    wh: np.ndarray | None = None
    dwh: np.ndarray | None = None

    def __post_init__(self):
        if self.nu is None:
            self.nu = np.full_like(self.Zv_a, np.nan)
        if self.wh is None:
            self.wh = np.zeros_like(self.Zv_a)


@dataclass
class SegmentValues:
    """The segment at (t, s) (:func:`evaluate`): eta, its slope in t and Q, Q_t there; L, k_v,
    k_d, E_v, E_d, beta_v, beta_d; Z_v, |dev Z|^2, rho^2 and the capped flag of the end state;
    the yield F1 and F2 = s - min(rho^2, r2_max) with their derivatives in t and s (``F1_t``,
    ``F1_s``, ``F2_t``, ``F2_s``); the t- and s-derivatives of E, beta and Z_v (``Ev_t``, ...),
    the yield's G' at the end state (0 where capped), and the derivatives of beta in L and k
    (``bv_L``, ``bd_L``, ``bv_k``, ``bd_k``) and in nu (``bv_n``, ``bd_n``) and wh (``bv_w``, ``bd_w``)."""

    eta: np.ndarray
    eta_t: np.ndarray
    Q: np.ndarray
    Q_t: np.ndarray
    L: np.ndarray
    kv: np.ndarray
    kd: np.ndarray
    Ev: np.ndarray
    Ed: np.ndarray
    bv: np.ndarray
    bd: np.ndarray
    Zv: np.ndarray
    N2: np.ndarray
    r2: np.ndarray
    capped: np.ndarray
    F1: np.ndarray
    F2: np.ndarray
    F1_t: np.ndarray
    F1_s: np.ndarray
    F2_t: np.ndarray
    F2_s: np.ndarray
    Ev_t: np.ndarray
    Ed_t: np.ndarray
    bv_t: np.ndarray
    bd_t: np.ndarray
    Ev_s: np.ndarray
    Ed_s: np.ndarray
    bv_s: np.ndarray
    bd_s: np.ndarray
    dG: np.ndarray
    bv_L: np.ndarray
    bd_L: np.ndarray
    bv_k: np.ndarray
    bd_k: np.ndarray
    bv_n: np.ndarray
    bd_n: np.ndarray
    bv_w: np.ndarray
    bd_w: np.ndarray


def evaluate(law: CompactionLaw, path, seg: Segment, t, i, s, gterm, light=False):
    """The segment at path coordinates ``t`` (in path intervals ``i``) and coefficient argument
    ``s`` (module docstring), with the derivatives the Newton iterations and the tangent need:
    a :class:`SegmentValues`; ``gterm`` is the material's yield shear term (G capped at the
    cone). With ``light``, only the yield F1 and dF1/dt."""
    u = np.minimum(np.maximum(t, path.t[0]), path.t[-1]) - path.t.take(i)
    eta, eta_t = cubic(path.cubics["eta"], i, u)
    Q, Q_t = cubic(path.cubics["Q"], i, u)
    tau = law.tau
    if seg.radial:
        cv = cd = np.full_like(s, RADIAL)
        dcv = dcd = np.zeros_like(s)
    elif np.array_equal(s, seg.s_a):  # the start's s (the axis, the ray): its coefficients
        cv, cd, dcv, dcd = seg.cv_a, seg.cd_a, seg.dcv_a, seg.dcd_a
    else:
        cv, cd, dcv, dcd = law.coef(s)
    kv = 0.5 * tau * (seg.cv_a + cv)
    kd = 0.5 * tau * (seg.cd_a + cd)
    L = np.log(eta) - seg.lneta_a
    wa = 1.0 / seg.eta_a
    Ev, bv, bv_L, bv_k, bv_n, bv_w = factors(L, kv, wa, seg.nu, seg.wh)
    if np.all(np.abs(kd - kv) <= 1e-13 * kv):  # the axis, the ray, a jump: one factor
        Ed, bd, bd_L, bd_k, bd_n, bd_w = Ev, bv, bv_L, bv_k, bv_n, bv_w
    else:
        Ed, bd, bd_L, bd_k, bd_n, bd_w = factors(L, kd, wa, seg.nu, seg.wh)
    Zv = Ev * seg.Zv_a + bv * seg.dh
    N2 = Ed * Ed * seg.a0 + 2.0 * Ed * bd * seg.a1 + bd * bd * seg.a2
    iz = 1.0 / Zv
    r2 = N2 * iz * iz
    lq = eta_t / eta
    Ev_t, Ed_t = Ev * kv * lq, Ed * kd * lq
    bv_t, bd_t = bv_L * lq, bd_L * lq
    Ev_s, Ed_s = Ev * L * 0.5 * tau * dcv, Ed * L * 0.5 * tau * dcd
    bv_s, bd_s = bv_k * 0.5 * tau * dcv, bd_k * 0.5 * tau * dcd

    def zv_n2_r2(Ev_x, Ed_x, bv_x, bd_x):
        Zv_x = Ev_x * seg.Zv_a + bv_x * seg.dh
        N2_x = 2.0 * (Ed * Ed_x * seg.a0 + (Ed_x * bd + Ed * bd_x) * seg.a1 + bd * bd_x * seg.a2)
        return Zv_x, (N2_x - 2.0 * r2 * Zv * Zv_x) * iz * iz

    Zv_t, r2_t = zv_n2_r2(Ev_t, Ed_t, bv_t, bd_t)
    with np.errstate(divide="ignore", invalid="ignore"):
        G, dG = gterm(r2)
        F1 = np.log(Q) + 2.5 * np.log(Zv) + G - seg.c0
    F1_t = Q_t / Q + 2.5 * Zv_t * iz + dG * r2_t
    if light:
        return F1, F1_t
    Zv_s, r2_s = zv_n2_r2(Ev_s, Ed_s, bv_s, bd_s)
    capped = r2 > law.r2_max
    F1_s = 2.5 * Zv_s * iz + dG * r2_s
    free = ~capped
    F2 = s - np.minimum(r2, law.r2_max)
    F2_t = -np.where(free, r2_t, 0.0)
    F2_s = 1.0 - np.where(free, r2_s, 0.0)
    return SegmentValues(
        eta, eta_t, Q, Q_t, L, kv, kd, Ev, Ed, bv, bd, Zv, N2, r2, capped,
        F1, F2, F1_t, F1_s, F2_t, F2_s, Ev_t, Ed_t, bv_t, bd_t, Ev_s, Ed_s, bv_s, bd_s, dG,
        bv_L, bd_L, bv_k, bd_k, bv_n, bd_n, bv_w, bd_w,
    )  # fmt: skip


__all__ = [
    "RADIAL",
    "CompactionLaw",
    "Segment",
    "SegmentValues",
    "direction",
    "evaluate",
    "factors",
    "integral",
]

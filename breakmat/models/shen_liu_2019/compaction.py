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
    (:mod:`breakmat.elasticity`), :math:`\Psi\,g/(\sigma:g)` is homogeneous of degree 1 in Z and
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
    :math:`\eta^{-1}` of :mod:`breakmat.return_mapping` (:math:`E = 1` for :math:`\tau = 0`) on
    the integrating-factor form :math:`d(Z/E) = dH/(\eta E)`: second order, exact for a crushing
    jump on the isotropic axis and the oedometric ray (constant c), and
    :math:`E \in (0, 1]` for any jump. :class:`Segment` evaluates it with its derivatives in t
    and s; :mod:`breakmat.compaction_step` solves it with the yield.

Energies and plastic strain of a segment
    With :math:`I_k(X_a, X_1) = \eta_a\,\tfrac12(X_a + X_1 e^{-kL})(1 - e^{(1+k)L})/(1+k)`
    (:func:`integral`, :math:`\approx -\int X\,d\eta` for :math:`X \propto \eta^k`, exact for
    that, the trapezoid for k = 0): :math:`\Delta\Phi_b = I_\tau(\Psi_a, \Psi_1)`,
    :math:`\Delta h_p = k_vI_{k_v}(Z_{v,a}, Z_{v,1})`, :math:`\Delta\,\mathrm{dev}H_p =
    k_dI_{k_d}(\mathrm{dev}Z_a, \mathrm{dev}Z_1)` and :math:`\Delta\Phi_p = \tau\,\Delta\Phi_b`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .elasticity import lateral_shear_ratio
from .yield_roots import cubic

#: c_v = c_d on the isotropic axis and the oedometric ray: compaction along Z (radial)
RADIAL = 0.4


class CompactionLaw:
    """The coefficients of THEORY 10 for one material: ``tau`` = tan^2(omega), ``b`` of the
    potential (THEORY 3), ``k0`` and the cone's ``r2_max`` = rho_M^2 (THEORY 6, the cap of
    rho^2). ``c_max`` bounds c_v on [0, r2_max] (the walk's skip-ahead,
    :mod:`breakmat.compaction_roots`)."""

    def __init__(self, tau: float, b: float, k0: float, r2_max: float):
        x = lateral_shear_ratio(k0)
        self.tau = float(tau)
        self.b = float(b)
        self.Mp2 = x * x + 3.0 * x
        self.r2_max = float(r2_max)
        grid = np.linspace(0.0, self.r2_max, 4001)
        cv, _, dcv, _ = self.coef(grid)
        # c_v is smooth: its grid maximum plus the largest rise within half a cell
        self.c_max = float(cv.max() + np.abs(dcv).max() * 0.5 * (grid[1] - grid[0]))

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
    coefficients are 2/5 whatever s (the crushing jump, :mod:`breakmat.compaction_step`); the
    start's are then 2/5 too."""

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

    def walk_args(self, tau):
        """The per-point arguments of the walk at s = s_a (:mod:`breakmat.compaction_roots`):
        (ln eta_a, 1/eta_a, k_v, k_d, Z_v,a, Delta h, c0, a0, a1, a2)."""
        return (
            self.lneta_a,
            1.0 / self.eta_a,
            tau * self.cv_a,
            tau * self.cd_a,
            self.Zv_a,
            self.dh,
            self.c0,
            self.a0,
            self.a1,
            self.a2,
        )


@dataclass
class SegmentValues:
    """The segment at (t, s) (:func:`evaluate`): eta, its slope in t and Q, Q_t there; L, k_v,
    k_d, E_v, E_d, beta_v, beta_d; Z_v, |dev Z|^2, rho^2 and the capped flag of the end state;
    the yield F1 and F2 = s - min(rho^2, r2_max) with their derivatives in t and s (``F1_t``,
    ``F1_s``, ``F2_t``, ``F2_s``); the t- and s-derivatives of E, beta and Z_v (``Ev_t``, ...),
    and the yield's G' at the end state (0 where capped)."""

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


def evaluate(law: CompactionLaw, path, seg: Segment, t, i, s, gterm) -> SegmentValues:
    """The segment at path coordinates ``t`` (in path intervals ``i``) and coefficient argument
    ``s`` (module docstring), with the derivatives the Newton iterations and the tangent need;
    ``gterm`` is the material's yield shear term (G capped at the cone)."""
    u = np.minimum(np.maximum(t, path.t[0]), path.t[-1]) - path.t.take(i)
    eta, eta_t = cubic(path.cubics["eta"], i, u)
    Q, Q_t = cubic(path.cubics["Q"], i, u)
    tau = law.tau
    if seg.radial:
        cv = cd = np.full_like(s, RADIAL)
        dcv = dcd = np.zeros_like(s)
    else:
        cv, cd, dcv, dcd = law.coef(s)
    kv = 0.5 * tau * (seg.cv_a + cv)
    kd = 0.5 * tau * (seg.cd_a + cd)
    L = np.log(eta) - seg.lneta_a
    Ev, Ed = np.exp(kv * L), np.exp(kd * L)
    ie = 1.0 / eta
    wa = 1.0 / seg.eta_a
    bv, bd = 0.5 * (Ev * wa + ie), 0.5 * (Ed * wa + ie)
    Zv = Ev * seg.Zv_a + bv * seg.dh
    N2 = Ed * Ed * seg.a0 + 2.0 * Ed * bd * seg.a1 + bd * bd * seg.a2
    iz = 1.0 / Zv
    r2 = N2 * iz * iz
    lq = eta_t * ie
    Ev_t, Ed_t = Ev * kv * lq, Ed * kd * lq
    bv_t, bd_t = 0.5 * (Ev_t * wa - lq * ie), 0.5 * (Ed_t * wa - lq * ie)
    Ev_s, Ed_s = Ev * L * 0.5 * tau * dcv, Ed * L * 0.5 * tau * dcd
    bv_s, bd_s = 0.5 * Ev_s * wa, 0.5 * Ed_s * wa

    def zv_n2_r2(Ev_x, Ed_x, bv_x, bd_x):
        Zv_x = Ev_x * seg.Zv_a + bv_x * seg.dh
        N2_x = 2.0 * (Ed * Ed_x * seg.a0 + (Ed_x * bd + Ed * bd_x) * seg.a1 + bd * bd_x * seg.a2)
        return Zv_x, (N2_x - 2.0 * r2 * Zv * Zv_x) * iz * iz

    Zv_t, r2_t = zv_n2_r2(Ev_t, Ed_t, bv_t, bd_t)
    Zv_s, r2_s = zv_n2_r2(Ev_s, Ed_s, bv_s, bd_s)
    capped = r2 > law.r2_max
    with np.errstate(divide="ignore", invalid="ignore"):
        G, dG = gterm(r2)
        F1 = np.log(Q) + 2.5 * np.log(Zv) + G - seg.c0
    F1_t = Q_t / Q + 2.5 * Zv_t * iz + dG * r2_t
    F1_s = 2.5 * Zv_s * iz + dG * r2_s
    free = ~capped
    F2 = s - np.minimum(r2, law.r2_max)
    F2_t = -np.where(free, r2_t, 0.0)
    F2_s = 1.0 - np.where(free, r2_s, 0.0)
    return SegmentValues(
        eta, eta_t, Q, Q_t, L, kv, kd, Ev, Ed, bv, bd, Zv, N2, r2, capped,
        F1, F2, F1_t, F1_s, F2_t, F2_s, Ev_t, Ed_t, bv_t, bd_t, Ev_s, Ed_s, bv_s, bd_s, dG,
    )  # fmt: skip


__all__ = ["RADIAL", "CompactionLaw", "Segment", "SegmentValues", "direction", "evaluate", "integral"]

r"""Hertzian elastic law of THEORY section 3 (strain driven).

Layouts (documented once, here)
    ``"axisymmetric"``: 4 components ``[rr, zz, tt, rz]``; ``"3d"``: 6 components
    ``[xx, yy, zz, yz, xz, xy]``. Strain-like vectors (strain, H, Z) carry ENGINEERING shear
    (:math:`\gamma = 2\varepsilon`); stress carries tensor shear. Tensors are tension positive;
    the axial (oedometer) direction is ``zz``.

Hertz strain
    The paper's compression law (35), :math:`-de/(1+e) = \tfrac53\Theta(e)\eta p^{-1/3}dp`, has the
    exact integral :math:`h(\varepsilon_v) = \tfrac52\Theta_0\eta p^{2/3}` for fixed eta, with

    .. math:: h(x) = \tfrac32\left((1-x)^{-2/3}-1\right),\qquad 1+e = (1+e_0)(1-\varepsilon_v),

    :math:`\varepsilon_v = -\mathrm{tr}\,\varepsilon`. The tensor Hertz strain is
    :math:`H = \beta(\varepsilon_v)\varepsilon`, :math:`\beta = h/\varepsilon_v`, :math:`\beta(0)=1`,
    so that :math:`-\mathrm{tr} H = h`.

Stress from the normalised elastic strain Z: a stored-energy potential (THEORY 3)
    With :math:`Z_v = -\mathrm{tr}Z`, :math:`N = |\mathrm{dev}Z|` (tensor norm: the engineering
    shear components of ``Z`` count half, :math:`N^2 = \sum_i d_i^2 + \tfrac12\sum_k Z_k^2`) and
    :math:`\rho = N/Z_v`,

    .. math:: \Psi(Z) = A Z_v^{5/2} f(\rho),\quad f = 1 + 2b\rho^2 + b\rho^4,\quad
              A = \tfrac25(\tfrac52\Theta_0)^{-3/2},\quad b = \tfrac38 x,\quad
              x = \frac{3(1-K_0)}{1+2K_0},

    and :math:`\sigma = \partial\Psi/\partial Z` (the stress vector, tensor shear, is the gradient
    with respect to the engineering-shear vector ``Z``):

    .. math:: p = A Z_v^{3/2} g(\rho),\quad g = \tfrac52 f - \rho f' = \tfrac52 + b\rho^2
              - \tfrac32 b\rho^4,\qquad \mathrm{dev}\,\sigma = 4bA Z_v^{3/2}(1+\rho^2)\,\hat d,

    :math:`\hat d = \mathrm{dev}Z/Z_v` (tensor components). The Hessian is polynomial in
    :math:`\rho^2` (no singularity at :math:`\rho = 0`):

    .. math:: \frac{\partial\sigma}{\partial Z} = A Z_v^{1/2}\Big[\big(\tfrac{15}4
              - \tfrac12 b\rho^2 + \tfrac{15}4 b\rho^4\big)\,m\otimes m
              - (2b - 6b\rho^2)(m\otimes\hat d + \hat d\otimes m) + 8b\,\hat d\otimes\hat d
              + 4b(1+\rho^2)\,J\Big],

    :math:`J = \partial\hat n/\partial Z\,N + \hat n\otimes\hat n` the deviatoric projector in
    mixed form (:math:`\delta_{ij} - 1/3` on the normal block, 1/2 on the shear diagonal).
    Properties (tested in ``tests/test_potential.py``): at :math:`\rho = 0`,
    :math:`p = (Z_v/(\tfrac52\Theta_0))^{3/2}` (the paper's (35) exactly); on the oedometric ray
    (:math:`\rho^2 = 2/3`) :math:`p` is the same function of :math:`Z_v` and :math:`q/p = x`,
    i.e. :math:`\sigma_r/\sigma_z = K_0`; :math:`q/p = R(\rho) = \sqrt{3/2}\,4b\rho(1+\rho^2)/g`
    rises monotonically from 0 to infinity on :math:`[0,\rho_0)`,
    :math:`\rho_0^2 = (b + \sqrt{b^2+15b})/(3b)`; the Hessian is positive definite where
    :math:`p > 0`. Closed elastic cycles in Z do no net work. No tension: :math:`Z_v \le 0`
    gives zero stress (and energy).

Yield in terms of Z (THEORY 4 and 7)
    The yield (41) needs :math:`\tfrac53\ln p = \tfrac52\ln Z_v + G(\rho^2) + \text{const}`,
    with :math:`G = \tfrac53\ln(g/\tfrac52)` for ``breakage_driver = "p"`` and, for
    ``"energy"`` (:math:`p_\Psi = (\Psi/\Theta_0)^{3/5}`), :math:`G = \ln f`
    (:func:`yield_shear_term`). Both vanish at :math:`\rho = 0`.

Bulk modulus (34)
    :math:`K = 3p^{1/3}/(5\Theta(e)\eta)`, tangent with respect to the natural volumetric strain.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from ..._validate import as_float_array, first_bad
from ...contract import Layout
from .micro import eta as eta_fn
from .micro import theta
from .validate import check_gradation


def hertz_h(x):
    """h(x) = (3/2)((1-x)^(-2/3) - 1) and h'(x) = (1-x)^(-5/3), for x < 1."""
    lg = np.log1p(-x)
    return 1.5 * np.expm1(-(2.0 / 3.0) * lg), np.exp(-(5.0 / 3.0) * lg)


def hertz_terms(x):
    """h(x), h'(x), beta(x) = h(x)/x with beta(0) = 1, and beta'(x), in one pass; series for
    |x| < 1e-4 (the volumetric strain x is an array)."""
    h, hp = hertz_h(x)
    small = np.abs(x) < 1e-4
    if small.any():
        xs = np.where(small, 1.0, x)
        beta = np.where(small, 1 + x * (5 / 6 + x * (20 / 27 + x * 55 / 81)), h / xs)
        dbeta = np.where(small, 5 / 6 + x * (40 / 27 + x * 55 / 27), (hp * xs - h) / (xs * xs))
    else:
        beta = h / x
        dbeta = (hp * x - h) / (x * x)
    return h, hp, beta, dbeta


def hertz_vector(strain):
    """The Hertz strain H = beta(eps_v) eps (engineering shear), (..., ncomp)."""
    strain = np.asarray(strain, dtype=float)
    return hertz_terms(-strain[..., :3].sum(-1))[2][..., None] * strain


def hertz_strain(strain, layout: Layout):
    """H = beta(eps_v) eps and dH/deps = beta I - beta'(eps_v) eps (x) m; also eps_v, h, h'."""
    m = layout.m
    ev = -(strain[..., :3].sum(-1))
    h, hp, beta, dbeta = hertz_terms(ev)
    H = beta[..., None] * strain
    dH = beta[..., None, None] * np.eye(layout.ncomp) - dbeta[..., None, None] * (
        strain[..., :, None] * m
    )
    return ev, h, hp, H, dH


def lateral_shear_ratio(k0: float) -> float:
    """x = 3(1 - K0)/(1 + 2 K0): q/p on the oedometric ray (THEORY 3)."""
    return 3.0 * (1.0 - k0) / (1.0 + 2.0 * k0)


@dataclass(frozen=True)
class HertzPotential:
    """The stored-energy potential Psi(Z) = A Z_v^(5/2) f(rho) of THEORY 3 (module docstring).

    ``theta0`` is Theta_0 = Theta(e0) (m^3/J^(2/3)... units of Pa^(-2/3)), ``k0`` the lateral
    ratio K0 of the oedometric ray, in (0, 1).
    """

    theta0: float
    k0: float

    @property
    def A(self) -> float:
        """A = (2/5) ((5/2) Theta_0)^(-3/2), Pa."""
        return 0.4 * (2.5 * self.theta0) ** -1.5

    @property
    def b(self) -> float:
        """b = 3x/8, x = 3(1 - K0)/(1 + 2 K0)."""
        return 0.375 * lateral_shear_ratio(self.k0)

    @property
    def rho_0(self) -> float:
        """rho at which p reaches 0: rho_0^2 = (b + sqrt(b^2 + 15 b)) / (3 b)."""
        b = self.b
        return float(np.sqrt((b + np.sqrt(b * b + 15.0 * b)) / (3.0 * b)))

    def stress_ratio(self, rho):
        """q/p = R(rho) = sqrt(3/2) 4 b rho (1 + rho^2) / g(rho), g = 5/2 + b rho^2 - 3/2 b rho^4."""
        rho = np.asarray(rho, dtype=float)
        b, r2 = self.b, rho * rho
        return np.sqrt(1.5) * 4.0 * b * rho * (1.0 + r2) / (2.5 + b * r2 - 1.5 * b * r2 * r2)

    def cone_ratio(self, M: float) -> float:
        """rho_M with R(rho_M) = M (R rises monotonically from 0 to infinity on [0, rho_0))."""
        if not M > 0:
            raise ValueError(f"M must be > 0; got {M!r}")
        r0 = self.rho_0
        return float(
            brentq(
                lambda r: float(self.stress_ratio(r)) - M,
                0.0,
                r0 * (1 - 1e-15),
                xtol=1e-15,
                rtol=1e-15,
            )
        )

    def energy(self, Z):
        """Psi(Z), J/m^3 (per unit of eta: the stored energy is eta Psi, THEORY 8); 0 where
        Z_v <= 0. ``Z``: (..., ncomp), engineering shear."""
        Z = np.asarray(Z, dtype=float)
        Zv, r2, pos = zv_rho2(np.moveaxis(Z, -1, 0))
        Zvp = np.where(pos, Zv, 0.0)
        b = self.b
        return self.A * Zvp**2.5 * (1.0 + 2.0 * b * r2 + b * r2 * r2)

    def stress(self, Z, layout: Layout, tangent: bool = True):
        """sigma(Z) (..., ncomp) and dsigma/dZ (..., ncomp, ncomp) (None if not ``tangent``);
        zero where Z_v <= 0 (no tension)."""
        Z = np.asarray(Z, dtype=float)
        lead, nc = Z.shape[:-1], Z.shape[-1]
        sig, C, _, _, _ = potential_cm(Z.reshape(-1, nc).T, self.A, self.b, layout.shear, tangent)
        sig = sig.T.reshape(lead + (nc,))
        if C is not None:
            C = C.transpose(2, 0, 1).reshape(lead + (nc, nc))
        return sig, C


def zv_rho2(Z):
    """Z_v, rho^2 = |dev Z|^2 / Z_v^2 (with Z_v replaced by 1 where Z_v <= 0) and the mask
    Z_v > 0, for component-major ``Z`` (ncomp, ...)."""
    Zv = -(Z[0] + Z[1] + Z[2])
    pos = Zv > 0
    Zvp = np.where(pos, Zv, 1.0)
    dn = Z[:3] + Zvp / 3.0
    N2 = (dn * dn).sum(0) + 0.5 * (Z[3:] * Z[3:]).sum(0)
    return Zv, N2 / (Zvp * Zvp), pos


def dev_tensor(Z, Zv):
    """dev Z in tensor components (normal: Z_i + Z_v/3, shear: Z_k/2), component-major."""
    d = np.empty_like(Z)
    d[:3] = Z[:3] + Zv / 3.0
    d[3:] = 0.5 * Z[3:]
    return d


def potential_cm(Z, A, b, shear, tangent=True, zv_r2=None):
    """sigma = dPsi/dZ and dsigma/dZ (module docstring) for component-major ``Z`` (ncomp, m).

    Returns sigma (ncomp, m), dsigma/dZ (ncomp, ncomp, m) or None, Z_v, rho^2 and the mask
    Z_v > 0 (zero stress and tangent elsewhere). ``zv_r2``: :func:`zv_rho2` of ``Z`` if the
    caller has it already.
    """
    Zv, r2, pos = zv_rho2(Z) if zv_r2 is None else zv_r2
    every = bool(pos.all())
    Zvp = Zv if every else np.where(pos, Zv, 1.0)
    sq = np.sqrt(Zvp)
    s32 = A * Zvp * sq
    g = 2.5 + b * r2 - 1.5 * b * r2 * r2
    dh = dev_tensor(Z, Zvp)
    dh /= Zvp  # d-hat
    k = 4.0 * b * (1.0 + r2) * s32
    sig = k * dh
    sig[:3] -= s32 * g
    if not every:
        sig[:, ~pos] = 0.0
    if not tangent:
        return sig, None, Zv, r2, pos
    c = A * sq
    if not every:
        c = np.where(pos, c, 0.0)
    a_mm = c * (3.75 - 0.5 * b * r2 + 3.75 * b * r2 * r2)
    a_md = -c * (2.0 * b - 6.0 * b * r2)
    a_dd = 8.0 * b * c
    a_J = 4.0 * b * (1.0 + r2) * c
    C = (a_dd * dh)[:, None] * dh[None]
    amd = a_md * dh
    C[:3] += amd[None]
    C[:, :3] += amd[:, None]
    P3 = np.eye(3) - 1.0 / 3.0  # a_mm + a_J (delta_ij - 1/3) on the normal block
    on, off = a_mm + a_J * P3[0, 0], a_mm + a_J * P3[0, 1]
    for i in range(3):
        for j in range(3):
            C[i, j] += on if i == j else off
    for i in shear:
        C[i, i] += 0.5 * a_J
    return sig, C, Zv, r2, pos


def yield_shear_term(
    r2, b, driver: str = "p", r2_max=np.inf, derivative: bool = True, value: bool = True
):
    """G(rho^2) and dG/d(rho^2) of the yield (module docstring, Yield in terms of Z), with
    rho^2 capped at ``r2_max`` (the shear cone, THEORY 6: dG = 0 beyond it). G is None if not
    ``value``, dG None if not ``derivative``.

    ``driver`` "p": G = (5/3) ln(g / (5/2)), -inf where p <= 0 (rho >= rho_0); "energy":
    G = ln f.
    """
    over = r2 > r2_max
    capped = bool(over.any())
    r = np.where(over, r2_max, r2) if capped else r2
    G = dG = None
    if driver == "p":
        gh = (0.4 * b) * r
        gh += 1.0
        t = (0.6 * b) * r
        t *= r
        gh -= t  # 1 + 0.4 b r - 0.6 b r^2
        if value:
            pos = gh > 0
            if pos.all():
                G = np.log(gh)
                G *= 5.0 / 3.0
            else:
                with np.errstate(divide="ignore", invalid="ignore"):
                    G = np.where(pos, (5.0 / 3.0) * np.log(np.where(pos, gh, 1.0)), -np.inf)
        if derivative:
            with np.errstate(divide="ignore", invalid="ignore"):
                dG = (5.0 / 3.0) * (0.4 * b - 1.2 * b * r) / gh
    else:
        f = 1.0 + 2.0 * b * r + b * r * r
        if value:
            G = np.log(f)
        if derivative:
            dG = (2.0 * b + 2.0 * b * r) / f
    if capped and derivative:
        dG = np.where(over, 0.0, dG)
    return G, dG


def shear_ratio(Z):
    """rho = |dev Z| / Z_v per point (tensor norm; engineering shear in ``Z``); inf where
    Z_v <= 0 and dev Z != 0, 0 for Z = 0."""
    Z = np.asarray(Z, dtype=float)
    Zv = -Z[..., :3].sum(-1)
    dev = Z[..., :3] + Zv[..., None] / 3.0
    N = np.sqrt((dev * dev).sum(-1) + 0.5 * (Z[..., 3:] ** 2).sum(-1))
    with np.errstate(divide="ignore", invalid="ignore"):
        rho = np.where(Zv > 0, N / np.where(Zv > 0, Zv, 1.0), np.where(N > 0, np.inf, 0.0))
    return rho


def bulk_modulus(params, p, lam_min, D, e):
    """Elastic bulk modulus (34), K = 3 p^(1/3) / (5 Theta(e) eta(Gamma)), Pa.

    ``p`` (Pa, >= 0) is the mean stress and ``e`` the void ratio; K is the tangent with respect to
    the natural volumetric strain -de/(1+e).
    """
    lam, d = check_gradation(lam_min, D)
    p = as_float_array(p, "p")
    if np.any(p < 0):
        raise ValueError(f"p must be >= 0; got {first_bad(p, p < 0)}")
    e = as_float_array(e, "e")
    if np.any(e <= -1):
        raise ValueError(f"e must be > -1; got {first_bad(e, e <= -1)}")
    return 3.0 * np.cbrt(p) / (5.0 * theta(params.E, params.nu, params.c_s, e) * eta_fn(lam, d))

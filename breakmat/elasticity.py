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

Stress from the normalised elastic strain Z
    :math:`Z_v = -\mathrm{tr}Z`, :math:`p = (Z_v/(\tfrac52\Theta_0))^{3/2}`,
    :math:`\mathrm{dev}\,\sigma = 2G_s\,\mathrm{dev}Z`, :math:`G_s = g_s p/Z_v`,
    :math:`g_s = 3(1-K_0)/(2(1+2K_0))` (a constant secant Poisson's ratio :math:`K_0/(1+K_0)`),
    :math:`\sigma = -p\,I + \mathrm{dev}\,\sigma`. No tension: :math:`Z_v \le 0` gives zero stress.

Material stability (second-order work)
    With :math:`\mathrm{d}p = \tfrac32 (p/Z_v)\,\mathrm{d}Z_v` and :math:`\mathrm{d}G_s =
    \tfrac12 (G_s/Z_v)\,\mathrm{d}Z_v`, write :math:`\mathrm{dev}Z = N\hat n` (:math:`|\hat n| = 1`)
    and :math:`\mathrm{d}(\mathrm{dev}Z) = x\hat n + y_\perp`. The second-order work is

    .. math:: \mathrm{d}\sigma:\mathrm{d}Z = \tfrac32\frac{p}{Z_v}\mathrm{d}Z_v^2
              + \frac{G_s N}{Z_v}\,\mathrm{d}Z_v\,x + 2G_s(x^2 + |y_\perp|^2),

    positive definite if and only if :math:`\rho = N/Z_v < \rho_c = \sqrt{12/g_s}`, whatever the
    direction of :math:`\mathrm{dev}Z` (:func:`stable_shear_ratio`; :math:`\rho_c` = 4.90, i.e.
    :math:`q/p = \sqrt{72 g_s}` = 6.0, for :math:`K_0` = 0.4). Beyond it the law softens in
    shear as :math:`Z_v` falls (:math:`G_s \propto Z_v^{1/2}`) faster than the bulk stiffness
    can carry: a boundary-value problem loses uniqueness there (localisation) and a global Newton
    solve stalls. Oedometric and isotropic states have :math:`\rho` = 0.82 and 0; the top corner of
    a rough-walled oedometer reaches :math:`\rho` > 100 (``tests/test_stability.py``). The paper's
    model has no frictional limit on q/p that would keep states inside :math:`\rho_c`; neither
    this law nor THEORY adds one.

Bulk modulus (34)
    :math:`K = 3p^{1/3}/(5\Theta(e)\eta)`, tangent with respect to the natural volumetric strain.
"""

from __future__ import annotations

import numpy as np

from ._validate import as_float_array, check_gradation
from .contract import Layout
from .micro import eta as eta_fn
from .micro import theta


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


def hertz_beta(x):
    """beta(x) = h(x)/x with beta(0) = 1, and beta'(x); series for |x| < 1e-4."""
    return hertz_terms(np.asarray(x, dtype=float))[2:]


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


def shear_factor(k0: float) -> float:
    """g_s = 3(1 - K0) / (2(1 + 2 K0)): secant shear modulus G_s = g_s p / Z_v."""
    return 1.5 * (1.0 - k0) / (1.0 + 2.0 * k0)


def stress_from_Z(Z, theta0, g_s, layout: Layout, tangent: bool = True):
    """Stress sigma(Z) and dsigma/dZ (THEORY section 3); zero stress and tangent where Z_v <= 0.

    Z : (..., ncomp) normalised elastic strain (engineering shear). Returns (sigma, dsigma/dZ, p,
    Z_v); dsigma/dZ is None if ``tangent`` is False.
    """
    nc = layout.ncomp
    Zv = -Z[..., :3].sum(-1)
    pos = Zv > 0
    Zvp = np.where(pos, Zv, 1.0)
    p = np.where(pos, (Zvp / (2.5 * theta0)) ** 1.5, 0.0)
    G = g_s * p / Zvp
    dev = Z.copy()
    dev[..., :3] += Zvp[..., None] / 3.0
    sig = np.empty_like(Z)
    sig[..., :3] = -p[..., None] + 2.0 * G[..., None] * dev[..., :3]
    sh = list(layout.shear)
    sig[..., sh] = G[..., None] * Z[..., sh]
    sig = np.where(pos[..., None], sig, 0.0)
    if not tangent:
        return sig, None, p, Zv
    C = np.zeros(Z.shape + (nc,))
    a = (1.5 * p / Zvp)[..., None, None]
    Gz = (G / Zvp)[..., None]
    C[..., :3, :3] = a + 2.0 * G[..., None, None] * (np.eye(3) - 1.0 / 3.0)
    C[..., :3, :3] -= (Gz * dev[..., :3])[..., :, None]
    C[..., sh, :3] = -(0.5 * Gz * Z[..., sh])[..., :, None]
    for k in sh:
        C[..., k, k] = G
    C = np.where(pos[..., None, None], C, 0.0)
    return sig, C, p, Zv


def stable_shear_ratio(g_s: float) -> float:
    """rho_c = sqrt(12/g_s): the stress-from-Z law has positive second-order work dsigma:dZ for
    every dZ if and only if rho = |dev Z|/Z_v < rho_c (see Material stability above)."""
    return float(np.sqrt(12.0 / g_s))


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


def invariants(stress):
    """p = -tr(sigma)/3 and q = sqrt(3/2)|dev sigma| for tensor-shear stress vectors."""
    p = -stress[..., :3].sum(-1) / 3.0
    dev = stress[..., :3] + p[..., None]
    j2 = 0.5 * (dev * dev).sum(-1) + (stress[..., 3:] ** 2).sum(-1)
    return p, np.sqrt(3.0 * j2)


def strain_invariants(strain):
    """eps_v = -tr(eps) and eps_s = sqrt(2/3)|dev eps| for engineering-shear strain vectors."""
    ev = -strain[..., :3].sum(-1)
    dev = strain[..., :3] + ev[..., None] / 3.0
    norm2 = (dev * dev).sum(-1) + 0.5 * (strain[..., 3:] ** 2).sum(-1)
    return ev, np.sqrt(2.0 / 3.0 * norm2)


def bulk_modulus(params, p, lam_min, D, e):
    """Elastic bulk modulus (34), K = 3 p^(1/3) / (5 Theta(e) eta(Gamma)), Pa.

    ``p`` (Pa, >= 0) is the mean stress and ``e`` the void ratio; K is the tangent with respect to
    the natural volumetric strain -de/(1+e).
    """
    lam, d = check_gradation(lam_min, D)
    p = as_float_array(p, "p")
    if np.any(p < 0):
        raise ValueError(f"p must be >= 0; got {p.min()!r}")
    e = as_float_array(e, "e")
    if np.any(e <= -1):
        raise ValueError(f"e must be > -1; got {e.min()!r}")
    return 3.0 * np.cbrt(p) / (5.0 * theta(params.E, params.nu, params.c_s, e) * eta_fn(lam, d))

r"""Micromechanics of a Hertzian packing: eqs. (15)-(29) of Shen & Liu (2019).

Coordination number (22)
    :math:`C(\lambda) = 2 / (c_s\, A\, I(\lambda))`, with
    :math:`I(\lambda) = \int_\Lambda^1 k(\lambda,\lambda')\,\lambda'^{-1-D}\,d\lambda'`,
    :math:`k = 1-\sqrt{1-t^2}`, :math:`t = \lambda'/(\lambda+\lambda')`. In the monodisperse
    limit :math:`C = 2/(c_s(1-\sqrt3/2))`.

Gradation function (29)
    :math:`\eta(\Lambda,D) = A^{2/3}\int_\Lambda^1 \lambda^{2-D} I(\lambda)^{2/3}d\lambda
    \big/ \int_\Lambda^1 \lambda^{2-D} d\lambda`.

Numerical method
    With :math:`\lambda = e^x`, :math:`x = L\xi`, :math:`L = \ln\Lambda`, :math:`\xi\in[0,1]`,
    the kernel depends on :math:`x-x'` only, :math:`k = \kappa(u)`, :math:`u = L(\xi_i-\xi_j)`,
    :math:`t = 1/(1+e^u)`, and (29) becomes a ratio of Gauss-Legendre sums

    .. math:: \eta = \sum_i W_i\, m_i^{2/3},\qquad m_i = A I(\lambda_i) = \sum_j V_j\,\kappa_{ij},

    with the self-normalised weights :math:`V_j \propto \omega_j e^{DL(1-\xi_j)}` (number
    density) and :math:`W_i \propto \omega_i e^{(3-D)L\xi_i}` (mass density). Both integrands
    are smooth, so the rule converges exponentially; the node count grows with :math:`|L|`
    (``nodes_for``) and is fixed by a convergence test (``tests/test_micro.py``) at about
    1e-13 relative accuracy. The derivatives up to second order in :math:`(L, D)` are the exact
    derivatives of the quadrature rule (the nodes move with :math:`L`), not finite differences.
    :math:`\kappa` is evaluated as :math:`t^2/(1+\sqrt{1-t^2})` and :math:`1-t = e^u t` to avoid
    cancellation.

Hertz constant (15)-(17) and :math:`\Theta` (28)
    The printed (16) is dimensionally wrong. We take :math:`\Delta` as the deflection of *each*
    particle (half the centre approach of two identical spheres), so each particle stores half
    of each contact's energy in (18) and

    .. math:: \Omega^3 = \tfrac{9}{16}\left(\frac{1-\nu^2}{E}\right)^2 ,\qquad
              \Theta(e) = \tfrac65\,4^{1/3}\,\Omega\,(\pi c_s)^{2/3}(1+e)^{2/3}
              = \Theta_1 (1+e)^{2/3}.

    Elastic energy (27) :math:`u = \Theta\eta p^{5/3}` and bulk modulus (34)
    :math:`K = 3p^{1/3}/(5\Theta\eta)`.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from ..._validate import check_positive, shown
from ._derivs import check_order, finalize, from_log_coordinates
from .validate import check_gradation

#: Gauss-Legendre node counts used for the double integral, chosen from |ln lam_min|.
_BUCKETS = (8, 12, 16, 20, 24, 28, 32, 40, 48, 56, 64, 80, 96, 128, 160, 192, 256)

#: Points per vectorised block: keeps the (P, n, n) kernel arrays around 2-4 MB.
_BLOCK_ENTRIES = 400_000


def nodes_for(L: np.ndarray) -> np.ndarray:
    """Gauss-Legendre node count for each ``L = ln lam_min`` (convergence-tested rule)."""
    need = 10.0 + 1.9 * np.abs(np.asarray(L, dtype=float))
    idx = np.searchsorted(np.asarray(_BUCKETS), need)
    return np.asarray(_BUCKETS)[np.minimum(idx, len(_BUCKETS) - 1)]


@lru_cache(maxsize=64)
def _rule(n: int):
    x, w = np.polynomial.legendre.leggauss(n)
    xi = 0.5 * (x + 1.0)
    om = 0.5 * w
    delta = xi[:, None] - xi[None, :]
    return xi, om, np.log(om), delta


def _softmax(logits):
    m = logits.max(axis=-1, keepdims=True)
    v = np.exp(logits - m)
    return v / v.sum(axis=-1, keepdims=True)


def _kernel(L, xi, delta, order):
    """kappa(u), u = L (xi_i - xi_j), and d/dL, d2/dL2 of it; shapes (P, n, n).

    With q = e^u, t = 1/(1+q), rho = sqrt(q (q + 2)) = sqrt((1+q)^2 - 1):
    kappa = 1/((1+q)(1+q+rho)),  kappa'(u) = -q/(rho (1+q)^2),
    kappa''(u) = kappa'(u) [1 - (1+q)/(q+2) - 2q/(1+q)]. No cancellation for any u.
    """
    ex = np.exp(L[:, None] * xi)
    q = ex[:, :, None] / ex[:, None, :]
    s1 = 1.0 + q
    rho = np.sqrt(q * (q + 2.0))
    k = 1.0 / (s1 * (s1 + rho))
    if order == 0:
        return (k,)
    k1 = -q / (rho * s1 * s1)
    kL = k1 * delta
    if order == 1:
        return k, kL
    k2 = k1 * (1.0 - s1 / (q + 2.0) - 2.0 * q / s1)
    kLL = k2 * delta * delta
    return k, kL, kLL


def _weights(logits, dlog_L, dlog_D, dlog_LD, order):
    """Self-normalised weights and their derivatives.

    ``logits = ln(omega) + l(L, D)`` with l linear in each argument; dlog_* are d l/dL, d l/dD and
    d2 l/dL dD per node (arrays broadcastable to (P, n)).
    """
    V = _softmax(logits)
    if order == 0:
        return (V,)
    cL = dlog_L - (V * dlog_L).sum(-1, keepdims=True)
    cD = dlog_D - (V * dlog_D).sum(-1, keepdims=True)
    VL, VD = V * cL, V * cD
    if order == 1:
        return V, VL, VD
    cLD = dlog_LD - (V * dlog_LD).sum(-1, keepdims=True)
    sLL = (V * cL * cL).sum(-1, keepdims=True)
    sLD = (V * cL * cD).sum(-1, keepdims=True)
    sDD = (V * cD * cD).sum(-1, keepdims=True)
    VLL = V * (cL * cL - sLL)
    VLD = V * (cL * cD + cLD - sLD)
    VDD = V * (cD * cD - sDD)
    return V, VL, VD, VLL, VLD, VDD


def _mv(K, v):
    return np.einsum("pij,pj->pi", K, v)


def _eta_block(L, D, n, order):
    xi, _, log_om, delta = _rule(n)
    Lc, Dc = L[:, None], D[:, None]
    one_m = 1.0 - xi
    # number weights V_j ~ omega_j exp(D L (1 - xi_j)); mass weights W_i ~ omega_i exp((3-D) L xi_i)
    V = _weights(log_om + Dc * Lc * one_m, Dc * one_m, Lc * one_m, one_m, order)
    W = _weights(log_om + (3.0 - Dc) * Lc * xi, (3.0 - Dc) * xi, -Lc * xi, -xi, order)
    K = _kernel(L, xi, delta, order)
    m = _mv(K[0], V[0])
    g = m ** (2.0 / 3.0)
    eta = (W[0] * g).sum(-1)
    if order == 0:
        return (eta,)
    mL = _mv(K[0], V[1]) + _mv(K[1], V[0])
    mD = _mv(K[0], V[2])
    c1 = (2.0 / 3.0) * g / m
    gL, gD = c1 * mL, c1 * mD
    etaL = (W[1] * g + W[0] * gL).sum(-1)
    etaD = (W[2] * g + W[0] * gD).sum(-1)
    if order == 1:
        return eta, etaL, etaD
    mLL = _mv(K[0], V[3]) + 2.0 * _mv(K[1], V[1]) + _mv(K[2], V[0])
    mLD = _mv(K[0], V[4]) + _mv(K[1], V[2])
    mDD = _mv(K[0], V[5])
    c2 = -(1.0 / 3.0) * c1 / m
    gLL = c1 * mLL + c2 * mL * mL
    gLD = c1 * mLD + c2 * mL * mD
    gDD = c1 * mDD + c2 * mD * mD
    etaLL = (W[3] * g + 2.0 * W[1] * gL + W[0] * gLL).sum(-1)
    etaLD = (W[4] * g + W[1] * gD + W[2] * gL + W[0] * gLD).sum(-1)
    etaDD = (W[5] * g + 2.0 * W[2] * gD + W[0] * gDD).sum(-1)
    return eta, etaL, etaD, etaLL, etaLD, etaDD


def eta_LD(L, D, order: int = 2, n: int | None = None):
    """eta and its derivatives in (L = ln lam_min, D) for 1-D arrays L, D (no validation).

    Returns a tuple of 1 + 2 (order 1) or 1 + 5 (order 2) arrays:
    ``(eta, eta_L, eta_D, eta_LL, eta_LD, eta_DD)``. ``n`` overrides the node count.
    """
    L = np.asarray(L, dtype=float).ravel()
    D = np.asarray(D, dtype=float).ravel()
    nout = (1, 3, 6)[order]
    out = [np.empty_like(L) for _ in range(nout)]
    counts = np.full(L.shape, n) if n is not None else nodes_for(L)
    for nn in np.unique(counts):
        idx = np.flatnonzero(counts == nn)
        block = max(1, _BLOCK_ENTRIES // int(nn * nn))
        for start in range(0, idx.size, block):
            sel = idx[start : start + block]
            res = _eta_block(L[sel], D[sel], int(nn), order)
            for o, r in zip(out, res, strict=True):
                o[sel] = r
    return tuple(out)


def eta(lam_min, D, order: int = 0):
    """Gradation function eta(Lam, D) of eq. (29), vectorised, by the quadrature above.

    Parameters
    ----------
    lam_min, D : array_like
        Size ratio 0 < lam_min < 1 and fractal dimension 0 <= D <= 3 (broadcast together).
    order : {0, 1, 2}
        0 returns an array like the broadcast inputs. 1 returns a :class:`~breakmat.Derivatives`
        ``(value, d_lam, d_D)``; 2 adds ``(d_lam_lam, d_lam_D, d_D_D)``. Derivatives are exact
        derivatives of the quadrature rule.

    Accuracy is better than 1e-12 relative for 1e-8 <= lam_min <= 0.999 and 0 <= D <= 3. For
    many points in that range, :func:`.tables.eta` interpolates it from a table.
    """
    order = check_order(order)
    lam, d = check_gradation(lam_min, D)
    shape = lam.shape
    L = np.log(lam).ravel()
    res = eta_LD(L, d.ravel(), order)
    res = [r.reshape(shape) for r in res]
    return finalize(order, from_log_coordinates(lam, order, *res))


def coordination_number(lam, lam_min, D, c_s):
    """Mean coordination number C(lam) of a particle of relative size lam = r/r_max, eq. (22).

    ``lam`` must lie in [lam_min, 1]; all arguments broadcast together. ``c_s`` > 0 is the
    linear packing (shadow) coefficient.
    """
    lam_min, d = check_gradation(lam_min, D)
    cs = check_positive(c_s, "c_s")
    x = check_positive(lam, "lam")
    x, lam_min, d, cs = np.broadcast_arrays(x, lam_min, d, cs)
    bad = (x < lam_min * (1 - 1e-12)) | (x > 1.0 + 1e-12)
    if np.any(bad):
        i = tuple(np.argwhere(bad)[0])
        raise ValueError(
            f"lam must lie in [lam_min, 1]; got lam={shown(x[i])} with lam_min={shown(lam_min[i])}"
        )
    shape = x.shape
    L = np.log(lam_min).ravel()
    X = np.log(np.minimum(x, 1.0)).ravel()
    Dr = d.ravel()
    out = np.empty_like(L)
    counts = nodes_for(L)
    for nn in np.unique(counts):
        sel = np.flatnonzero(counts == nn)
        xi, _, log_om, _ = _rule(int(nn))
        Ls, Ds = L[sel, None], Dr[sel, None]
        V = _softmax(log_om + Ds * Ls * (1.0 - xi))
        u = X[sel, None] - Ls * xi
        q = np.exp(u)
        t = 1.0 / (1.0 + q)
        r = np.sqrt(q * t * (1.0 + t))
        out[sel] = (V * (t * t / (1.0 + r))).sum(-1)
    return (2.0 / (cs.ravel() * out)).reshape(shape)


def hertz_omega(E, nu):
    """Hertz constant Omega of (15) in Pa^(-2/3): Omega^3 = (9/16) ((1 - nu^2)/E)^2.

    Corrected form of the printed (16): Delta is the deflection of each particle of a pair of
    identical spheres, so that Delta = Omega r^(-1/3) f^(2/3).
    """
    E = check_positive(E, "E")
    nu = np.asarray(nu, dtype=float)
    return (9.0 / 16.0) ** (1.0 / 3.0) * ((1.0 - nu * nu) / E) ** (2.0 / 3.0)


def theta_1(E, nu, c_s):
    """Theta_1 = (6/5) 4^(1/3) Omega (pi c_s)^(2/3), so that Theta(e) = Theta_1 (1+e)^(2/3), (28)."""
    cs = check_positive(c_s, "c_s")
    return 1.2 * 4.0 ** (1.0 / 3.0) * hertz_omega(E, nu) * (np.pi * cs) ** (2.0 / 3.0)


def theta(E, nu, c_s, e):
    """Theta(e) of eq. (28) in Pa^(-2/3)."""
    e = check_positive(np.asarray(e, dtype=float) + 1.0, "1 + e") - 1.0
    return theta_1(E, nu, c_s) * (1.0 + e) ** (2.0 / 3.0)

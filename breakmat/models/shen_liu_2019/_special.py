r"""Exponential moment functions used by the gradation algebra.

With :math:`L = \ln\Lambda < 0` all gradation integrals reduce to

.. math::  E_k(a, L) = \int_L^0 x^k e^{a x}\,dx = (-L)\,L^k\,\varphi_k(aL),
           \qquad \varphi_k(c) = \int_0^1 y^k e^{c y}\,dy .

:math:`E_0(a, L) = (1-\Lambda^a)/a` is the factor that appears in (2), (4) and (33); it has a
removable singularity at :math:`a = 0` (limit :math:`-L = -\ln\Lambda`). The functions
:math:`\varphi_k` are evaluated by their Taylor series for :math:`|c| < 2` and by the stable
upward recurrence :math:`\varphi_k = (e^c - k\varphi_{k-1})/c` otherwise, so every quantity is
continuous to rounding error across D = 0, 2 and 3.
"""

from __future__ import annotations

import numpy as np

_N_SERIES = 30


def phis(kmax: int, c: np.ndarray) -> np.ndarray:
    r""":math:`[\varphi_0(c), \dots, \varphi_{k_{max}}(c)]`, stacked on a new first axis.

    The orders share the series terms :math:`c^m/m!` (:math:`|c| < 2`) and :math:`e^c` (the
    recurrence), so all of them cost little more than one.
    """
    c = np.asarray(c, dtype=float)
    out = np.empty((kmax + 1,) + c.shape)
    small = np.abs(c) < 2.0
    every_small = bool(small.all())
    none_small = not every_small and not bool(small.any())
    if not none_small:
        cs = c if every_small else c[small]
        # sum_m c^m / (m! (k + m + 1))
        term = np.ones_like(cs)
        accs = [np.full_like(cs, 1.0 / (k + 1)) for k in range(kmax + 1)]
        for m in range(1, _N_SERIES):
            term = term * cs / m
            for k in range(kmax + 1):
                accs[k] += term / (k + m + 1)
        for k in range(kmax + 1):
            if every_small:
                out[k] = accs[k]
            else:
                out[k][small] = accs[k]
    if not every_small:
        cl = c if none_small else c[~small]
        ec = np.exp(cl)
        val = np.expm1(cl) / cl
        for j in range(kmax + 1):
            if j:
                val = (ec - j * val) / cl
            if none_small:
                out[j] = val
            else:
                out[j][~small] = val
    return out


def phi(k: int, c: np.ndarray) -> np.ndarray:
    r""":math:`\varphi_k(c) = \int_0^1 y^k e^{cy} dy` for k = 0, 1, 2, 3, vectorised."""
    return phis(k, c)[k]


def moments(a: np.ndarray, L: np.ndarray, order: int = 2):
    r"""Value and derivatives of :math:`E(a, L) = (1 - e^{aL})/a`.

    Returns ``(E, E_a, E_L, E_aa, E_aL, E_LL)`` (derivatives only up to ``order``), where

    - :math:`E_a = \int_L^0 x e^{ax}dx`, :math:`E_{aa} = \int_L^0 x^2 e^{ax}dx`,
    - :math:`E_L = -e^{aL}`, :math:`E_{aL} = -L e^{aL}`, :math:`E_{LL} = -a e^{aL}`.
    """
    a = np.asarray(a, dtype=float)
    L = np.asarray(L, dtype=float)
    c = a * L
    ph = phis(min(order, 2), c)
    E = -L * ph[0]
    if order == 0:
        return (E,)
    eaL = np.exp(c)
    E_a = -L * L * ph[1]
    E_L = -eaL
    if order == 1:
        return E, E_a, E_L
    E_aa = -L * L * L * ph[2]
    E_aL = -L * eaL
    E_LL = -a * eaL
    return E, E_a, E_L, E_aa, E_aL, E_LL

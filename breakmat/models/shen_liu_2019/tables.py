r"""Tabulated gradation function eta (29) and breakage factor Q: a fast path for many points.

This module interpolates the direct quadrature (:func:`.micro.eta_LD`, behind
:func:`breakmat.eta`, which stays the reference) by piecewise Chebyshev polynomials in
:math:`(L, D)`, :math:`L = \ln\Lambda`, over the domain :math:`10^{-8} \le \Lambda \le 0.999`,
:math:`0 \le D \le 3` (``LAM_RANGE``, ``D_RANGE``). :func:`eta` is the table-backed
counterpart of :func:`breakmat.eta`; ``tests/test_tables.py`` checks the table against the
quadrature.

What is tabulated
    With :math:`s` the dimensionless specific surface (33) (closed form,
    :func:`.gradation.specific_surface_LD`) split Q into its two terms,

    .. math:: Q = Q_\Lambda + Q_D,\qquad Q_\Lambda = -\frac{\eta_L}{s_L} > 0,\qquad
              Q_D = -\frac{\eta_D}{s_D},

    (subscripts are partial derivatives in :math:`(L, D)`, and :math:`\eta_L/s_L =
    (\partial\eta/\partial\Lambda)/(\partial s/\partial\Lambda)`). Three smooth fields are
    interpolated:

    .. math:: T_1 = \ln\eta,\qquad T_2 = \ln\frac{Q_\Lambda}{-L},\qquad T_3 = \frac{Q_D}{Q_\Lambda},
              \qquad T_4 = \frac{\eta_D}{\eta}.

    Logarithms, because :math:`\eta` spans 7 and :math:`Q_\Lambda` 17 decades over the domain;
    the factor :math:`-L` removes the zero of :math:`Q_\Lambda` at :math:`\Lambda = 1`
    (:math:`Q_\Lambda \propto -L`, :math:`Q_D \propto L^2`). Then

    .. math:: \eta = e^{T_1},\quad Q_\Lambda = -L\,e^{T_2},\quad Q = Q_\Lambda(1 + T_3),\quad
              \eta_L = -s_L Q_\Lambda,\quad \eta_D = \eta\,T_4 .

    The first derivatives of eta thus come from tabulated values (no differentiated
    interpolant): :math:`\eta_L` keeps the relative accuracy of :math:`Q_\Lambda`,
    :math:`\eta_D` the absolute accuracy of :math:`\partial_D\ln\eta` (it crosses zero near
    the minimum of eta in D). :math:`T_3` is not used for :math:`\eta_D`: where
    :math:`Q_D \ll Q_\Lambda` (small D, small Lambda) :math:`s_D Q_\Lambda \gg \eta`.
    The derivatives of Q and the second derivatives of eta use the derivatives of the
    interpolants: :math:`\partial_L Q_\Lambda = Q_\Lambda(1/L + \partial_L T_2)`,
    :math:`\partial_D Q_\Lambda = Q_\Lambda\,\partial_D T_2`, and
    :math:`\eta_{LL} = -(s_{LL} Q_\Lambda + s_L\,\partial_L Q_\Lambda)`,
    :math:`\eta_{LD} = \eta_L T_4 + \eta\,\partial_L T_4`,
    :math:`\eta_{DD} = \eta\,(T_4^2 + \partial_D T_4)`.

Patches
    The fields are smooth in L over wide intervals, but in D they vary on the scale
    :math:`1/|L|` (through :math:`\Lambda^{D}`, :math:`\Lambda^{2-D}`, :math:`\Lambda^{3-D}`).
    The L range is therefore cut at ``L_BREAKS`` and each L interval is cut into equal D
    intervals of width at most ``d_width_L / |L_lo|`` (``L_lo`` the interval's lower end). Every
    patch carries a tensor-product Chebyshev interpolant of degree ``(n_L - 1, n_D - 1)`` through
    the Chebyshev points of the first kind (never on a patch edge, so never at D = 0 or 3).

Accuracy (``tests/test_tables.py``)
    Against the direct quadrature on 2e4 random points: eta 1e-13 relative, d eta/d lam_min 1e-12
    relative, d eta/d D 1e-12 of eta; Q 1e-10 of the scale :math:`|Q_\Lambda| + |Q_D|` (Q crosses
    zero at ultimate gradations, so a plain relative error means nothing there) for
    :math:`\Lambda \le 0.99`. For :math:`0.99 < \Lambda \le 0.999` the direct Q itself scatters by
    up to a few 1e-9 relative with the node count (rounding in the :math:`\eta_D/s_D` term, both
    factors vanish as :math:`\Lambda \to 1`); the table, whose last L interval reaches past L = 0
    (``L_END``) so that no Chebyshev point lies near it, agrees with it to that scatter. The
    table (60 patches, 15k quadrature points) is built at first use and kept in memory
    (:func:`eta_table`). Build time and speed-up: ``tests/benchmarks/bench_tables.py`` and
    ``docs/performance.md``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ._derivs import check_order, finalize, from_log_coordinates
from .gradation import specific_surface_LD
from .micro import eta_LD
from .validate import check_gradation

#: Tabulated domain of lam_min and D.
LAM_RANGE = (1e-8, 0.999)
D_RANGE = (0.0, 3.0)

#: Interior cuts of the L = ln(lam_min) range.
L_BREAKS = (-14.0, -10.5, -8.0, -6.0, -4.5, -3.0, -2.0, -1.0, -0.5)

#: Upper end of the last L interval. It lies beyond ln(0.999), at L > 0 (lam_min > 1), where the
#: quadrature formulas continue analytically; on [-0.5, 0.5] the Chebyshev points nearest to
#: L = 0 are at |L| = 0.056, away from L = 0,
#: where the direct eta_D (which vanishes like L^4) and so Q_D lose digits to rounding.
L_END = 0.5

#: Version of the table layout; change it when the construction changes.
TABLE_VERSION = "cheb-3"


def _cheb_nodes(n: int) -> np.ndarray:
    """Chebyshev points of the first kind on [-1, 1]."""
    return np.cos(np.pi * (np.arange(n) + 0.5) / n)


def _cheb_coef_matrix(n: int) -> np.ndarray:
    """A with c = A f: Chebyshev coefficients from values at the first-kind points."""
    T = np.cos(np.outer(np.arange(n), np.arccos(_cheb_nodes(n))))
    A = (2.0 / n) * T
    A[0] *= 0.5
    return A


def _cheb_basis(x: np.ndarray, n: int, deriv: bool):
    """T_j(x) and, if ``deriv``, T_j'(x) for j < n; shapes (P, n).

    Built row by row in (n, P) arrays, so that each step of the recurrence is a contiguous
    vector operation, and returned as their transposed views.
    """
    T = np.empty((n, x.size))
    T[0] = 1.0
    if n > 1:
        T[1] = x
    for j in range(2, n):
        np.multiply(x, T[j - 1], out=T[j])
        T[j] *= 2.0
        T[j] -= T[j - 2]
    if not deriv:
        return T.T, None
    dT = np.empty_like(T)
    dT[0] = 0.0
    if n > 1:
        dT[1] = 1.0
    for j in range(2, n):  # T_j' = 2 T_{j-1} + 2 x T_{j-1}' - T_{j-2}'
        np.multiply(x, dT[j - 1], out=dT[j])
        dT[j] += T[j - 1]
        dT[j] *= 2.0
        dT[j] -= dT[j - 2]
    return T.T, dT.T


def _rows_times(T: np.ndarray, C: np.ndarray, block: int = 256) -> np.ndarray:
    """T @ C as a stack of (block, k) @ (k, n) products.

    Each product is then below OpenBLAS's threading threshold, so it runs on one thread (why:
    ``docs/performance.md``).
    """
    m = T.shape[0]
    nb = -(-m // block)
    if nb <= 1:
        return T @ C
    Tp = np.zeros((nb * block, T.shape[1]))
    Tp[:m] = T
    return (Tp.reshape(nb, block, -1) @ C).reshape(nb * block, -1)[:m]


def table_fields(L, D):
    """The tabulated fields (T1, .., T4) = (ln eta, ln(Q_lam/(-L)), Q_D/Q_lam, eta_D/eta), directly."""
    e, eL, eD = eta_LD(L, D, order=1)
    _, sL, sD = specific_surface_LD(L, D, order=1)
    QL = -eL / sL
    ratio = QL / -L
    if np.any(~(ratio > 0)):
        i = int(np.flatnonzero(~(ratio > 0))[0])
        raise RuntimeError(f"Q_lam/(-L) = {ratio[i]!r} <= 0 at L = {L[i]!r}, D = {D[i]!r}")
    return np.log(e), np.log(ratio), (-eD / sD) / QL, eD / e


@dataclass(frozen=True)
class EtaTable:
    """Piecewise Chebyshev table of eta and Q over ``LAM_RANGE`` x ``D_RANGE``.

    Attributes
    ----------
    L_edges : (nLi + 1,) array
        Edges of the L = ln(lam_min) intervals, increasing.
    d_counts : (nLi,) int array
        Number of equal D intervals on [0, 3] in each L interval.
    offsets : (nLi,) int array
        Index of the first patch of each L interval.
    coef : (npatch, 4, n_L, n_D) array
        Chebyshev coefficients of (T1, .., T4) on each patch (see the module docstring).
    """

    L_edges: np.ndarray
    d_counts: np.ndarray
    offsets: np.ndarray
    coef: np.ndarray

    @property
    def n_patches(self) -> int:
        return self.coef.shape[0]

    # ------------------------------------------------------------------ evaluation in (L, D)

    def _locate(self, L, D):
        iL = np.clip(np.searchsorted(self.L_edges, L, side="right") - 1, 0, self.L_edges.size - 2)
        La, Lb = self.L_edges[iL], self.L_edges[iL + 1]
        nd = self.d_counts[iL]
        w = (D_RANGE[1] - D_RANGE[0]) / nd
        iD = np.clip(np.floor((D - D_RANGE[0]) / w).astype(int), 0, nd - 1)
        Da = D_RANGE[0] + iD * w
        xl = (2.0 * L - (La + Lb)) / (Lb - La)
        xd = 2.0 * (D - Da) / w - 1.0
        return self.offsets[iL] + iD, xl, xd, 2.0 / (Lb - La), 2.0 / w

    def fields(self, L, D, deriv: bool = False, which=(0, 1, 2, 3)):
        """(T1, .., T4) at 1-D arrays L, D; with ``deriv`` also their L and D derivatives.

        Returns an array of shape (4, P), or three of them ``(T, T_L, T_D)``. The points are
        sorted by patch, and each patch is one matrix product with its coefficients. Only the
        fields listed in ``which`` are evaluated (the other rows are NaN).
        """
        L = np.asarray(L, dtype=float).ravel()
        D = np.asarray(D, dtype=float).ravel()
        _, _, nL, nD = self.coef.shape
        which = list(which)
        nf = len(which)
        pid, xl, xd, sl, sd = self._locate(L, D)
        # a stable sort of small integers is a radix sort in numpy
        order = np.argsort(pid.astype(np.int16), kind="stable")
        bounds = np.searchsorted(pid[order], np.arange(self.n_patches + 1))
        xl, xd, sl, sd = xl[order], xd[order], sl[order], sd[order]
        nout = 3 if deriv else 1
        out = np.full((nout, 4, L.size), np.nan)
        for k in np.flatnonzero(np.diff(bounds)):
            s = slice(bounds[k], bounds[k + 1])
            TL, dTL = _cheb_basis(xl[s], nL, deriv)
            TD, dTD = _cheb_basis(xd[s], nD, deriv)
            Ck = self.coef[k, which].transpose(1, 0, 2).reshape(nL, nf * nD)
            rows = _rows_times(TL, Ck).reshape(-1, nf, nD)
            out[0, which, s] = np.einsum("pfj,pj->fp", rows, TD)
            if deriv:
                out[2, which, s] = np.einsum("pfj,pj->fp", rows, dTD) * sd[s]
                drows = _rows_times(dTL, Ck).reshape(-1, nf, nD)
                out[1, which, s] = np.einsum("pfj,pj->fp", drows, TD) * sl[s]
        res = np.empty_like(out)
        res[..., order] = out
        if deriv:
            return res[0], res[1], res[2]
        return res[0]

    def eta_LD(self, L, D, order: int = 0):
        """Like :func:`.micro.eta_LD`: (eta, eta_L, eta_D[, eta_LL, eta_LD, eta_DD])."""
        L = np.asarray(L, dtype=float).ravel()
        D = np.asarray(D, dtype=float).ravel()
        if order == 0:
            return (np.exp(self.fields(L, D, which=(0,))[0]),)
        s = specific_surface_LD(L, D, order=order)
        if order == 1:
            T = self.fields(L, D, which=(0, 1, 3))
        else:
            T, TL, TD = self.fields(L, D, deriv=True)
        eta = np.exp(T[0])
        QL = -L * np.exp(T[1])
        eL, eD = -s[1] * QL, eta * T[3]
        if order == 1:
            return eta, eL, eD
        eLL = -(s[3] * QL + s[1] * QL * (1.0 / L + TL[1]))
        eLD = eL * T[3] + eta * TL[3]
        eDD = eta * (T[3] * T[3] + TD[3])
        return eta, eL, eD, eLL, eLD, eDD

    def q_LD(self, L, D, order: int = 0):
        """Like :func:`.breakage.q_LD`: (Q,) or (Q, Q_L, Q_D)."""
        L = np.asarray(L, dtype=float).ravel()
        D = np.asarray(D, dtype=float).ravel()
        if order == 0:
            T = self.fields(L, D, which=(1, 2))
            return (-L * np.exp(T[1]) * (1.0 + T[2]),)
        T, TL, TD = self.fields(L, D, deriv=True, which=(1, 2))
        QL = -L * np.exp(T[1])
        Q = QL * (1.0 + T[2])
        dL = QL * ((1.0 / L + TL[1]) * (1.0 + T[2]) + TL[2])
        dD = QL * (TD[1] * (1.0 + T[2]) + TD[2])
        return Q, dL, dD

    # ------------------------------------------------------------------ public API in (lam_min, D)

    def _inputs(self, lam_min, D):
        lam, d = check_gradation(lam_min, D)
        bad = (lam < LAM_RANGE[0]) | (lam > LAM_RANGE[1])
        if np.any(bad):
            v = lam[bad].ravel()[0]
            raise ValueError(
                f"lam_min must lie in [{LAM_RANGE[0]:g}, {LAM_RANGE[1]:g}] for the eta table; "
                f"got {v!r} (use breakmat.eta, the quadrature, outside it)"
            )
        return lam, d

    def eta(self, lam_min, D, order: int = 0):
        """eta(lam_min, D) of (29) from the table; mirrors :func:`breakmat.eta` (order 0, 1, 2)."""
        order = check_order(order)
        lam, d = self._inputs(lam_min, D)
        res = self.eta_LD(np.log(lam).ravel(), d.ravel(), order)
        res = [r.reshape(lam.shape) for r in res]
        return finalize(order, from_log_coordinates(lam, order, *res))

    def q(self, lam_min, D, order: int = 0):
        """Q(lam_min, D) from the table; mirrors :func:`breakmat.breakage_q` (order 0 or 1)."""
        order = check_order(order)
        if order == 2:
            raise ValueError("order must be 0 or 1 for q; got 2")
        lam, d = self._inputs(lam_min, D)
        res = self.q_LD(np.log(lam).ravel(), d.ravel(), order)
        res = [r.reshape(lam.shape) for r in res]
        return finalize(order, from_log_coordinates(lam, order, *res))


def build_table(
    n_L: int = 14,
    n_D: int = 18,
    d_width_L: float = 3.5,
    L_breaks=L_BREAKS,
    L_end: float = L_END,
) -> EtaTable:
    """Build the table by direct quadrature at the Chebyshev points of every patch.

    Parameters
    ----------
    n_L, n_D : int
        Chebyshev points per patch in L and in D (degree + 1).
    d_width_L : float
        D intervals in an L interval [L_lo, L_hi] are at most ``d_width_L / |L_lo|`` wide.
    L_breaks : sequence of float
        Interior cuts of the L range, increasing.
    L_end : float
        Upper end of the last L interval, beyond ln(0.999) (see ``L_END``).
    """
    L_lo = np.log(LAM_RANGE[0])
    L_hi = max(float(L_end), np.log(LAM_RANGE[1]))
    edges = np.concatenate([[L_lo], np.asarray(L_breaks, dtype=float), [L_hi]])
    if np.any(np.diff(edges) <= 0):
        raise ValueError(f"L_breaks must increase inside ({L_lo:g}, {L_hi:g}); got {L_breaks!r}")
    span = D_RANGE[1] - D_RANGE[0]
    counts = np.maximum(1, np.ceil(span * np.abs(edges[:-1]) / d_width_L)).astype(int)
    offsets = np.concatenate([[0], np.cumsum(counts)[:-1]])
    xl, xd = _cheb_nodes(n_L), _cheb_nodes(n_D)
    Ls, Ds = [], []
    for i, nd in enumerate(counts):
        La, Lb = edges[i], edges[i + 1]
        Lnodes = 0.5 * (La + Lb) + 0.5 * (Lb - La) * xl
        w = span / nd
        for j in range(nd):
            Dnodes = D_RANGE[0] + w * (j + 0.5 * (1.0 + xd))
            LL, DD = np.meshgrid(Lnodes, Dnodes, indexing="ij")
            Ls.append(LL.ravel())
            Ds.append(DD.ravel())
    F = np.stack(table_fields(np.concatenate(Ls), np.concatenate(Ds)))
    npatch = int(counts.sum())
    F = F.reshape(F.shape[0], npatch, n_L, n_D)
    AL, AD = _cheb_coef_matrix(n_L), _cheb_coef_matrix(n_D)
    coef = np.einsum("ai,fpij,bj->pfab", AL, F, AD)
    return EtaTable(L_edges=edges, d_counts=counts, offsets=offsets, coef=coef)


@lru_cache(maxsize=1)
def eta_table() -> EtaTable:
    """The default :class:`EtaTable`, built at first use and kept in memory."""
    return build_table()


def eta(lam_min, D, order: int = 0):
    """eta(lam_min, D) of (29) from the default table (:func:`eta_table`): the interpolated
    counterpart of :func:`breakmat.eta` (same arguments and returns), for
    ``LAM_RANGE[0] <= lam_min <= LAM_RANGE[1]`` (a ``ValueError`` outside it)."""
    return eta_table().eta(lam_min, D, order)


__all__ = [
    "EtaTable",
    "build_table",
    "eta",
    "eta_table",
    "LAM_RANGE",
    "D_RANGE",
    "TABLE_VERSION",
]

r"""Loss of ellipticity of a material tangent: the acoustic tensor (Rudnicki & Rice 1975).

A tangent :math:`\mathbb{D} = \partial\sigma/\partial\varepsilon` admits a discontinuity of the
strain rate across a band of normal :math:`n` (a shear band) where the acoustic tensor

.. math:: Q_{jk}(n) = n_i\,\mathbb{D}_{ijkl}\,n_l

is singular, :math:`\det Q(n) = 0`. Where :math:`\det Q(n) > 0` for every :math:`n` the rate
problem is elliptic: its solution is unique and converges under mesh refinement. Where some
:math:`\det Q(n) \le 0` it is not: a rate-independent boundary-value problem there has
solutions that localise into bands as narrow as the mesh allows, its discrete tangent changes
the sign of its determinant between nearby states, and no Newton globalisation makes the
solution converge as the mesh is refined (docs/model.md, "Loss of ellipticity on the cone").

The indicator
    :func:`ellipticity` returns, per point,

    .. math:: \chi = \frac{\min_n \det Q(n)}{\max_n |\det Q(n)|} \in [-1, 1],

    scale free: 1 for an isotropic elastic tangent (:math:`\det Q` the same for every
    :math:`n`), at most 0 where the tangent has lost ellipticity, 0 for a zero tangent. On a
    path from an elliptic state the first loss is a zero of :math:`\det Q(n)` for some
    :math:`n` (Rudnicki & Rice), which :math:`\chi \le 0` detects; a tangent with two
    negative eigenvalues of :math:`Q(n)` at every :math:`n` (in 3d) is not detected. The
    normals are sampled: in the ``"axisymmetric"`` layout in the r-z plane (a band of an
    axisymmetric solution is a cone or a cylinder; its normal lies in the meridian plane, and the
    hoop strain :math:`u_r/r` is continuous across it, so :math:`Q` is 2 x 2 over (r, z)) at
    ``n_normals`` angles in :math:`[0, \pi)`; in ``"3d"`` on ``n_normals`` points of a
    Fibonacci half-sphere (:math:`\det Q(-n) = \det Q(n)`).

Components
    The layouts of :class:`breakmat.contract.Layout`: stress vectors with tensor shear, strain
    vectors with engineering shear, so that :math:`\mathbb{D}_{ijkl}` is the entry of the
    tangent matrix at the Voigt indices of (ij) and (kl), for every index pair.
"""

from __future__ import annotations

import numpy as np

from ._validate import as_float_array
from .contract import get_layout

__all__ = ["acoustic_determinants", "ellipticity", "normals"]

#: Voigt index of the tensor components (i, j) in the plane (r, z) of the axisymmetric layout
#: [rr, zz, tt, rz], and in 3d [xx, yy, zz, yz, xz, xy]
_VOIGT = {
    "axisymmetric": np.array([[0, 3], [3, 1]]),
    "3d": np.array([[0, 5, 4], [5, 1, 3], [4, 3, 2]]),
}
#: points per block of :func:`acoustic_determinants` (bounds the temporaries' memory)
_BLOCK = 4096


def normals(layout: str = "axisymmetric", n_normals: int = 180) -> np.ndarray:
    """The sampled band normals of :func:`ellipticity`, ``(n_normals, d)`` unit vectors:
    (n_r, n_z) at angles k pi / n_normals in the axisymmetric layout, a Fibonacci half-sphere
    in 3d (module docstring, The indicator)."""
    name = get_layout(layout).name
    if int(n_normals) != n_normals or n_normals < 4:
        raise ValueError(f"n_normals must be an integer >= 4; got {n_normals!r}")
    k = np.arange(int(n_normals))
    if name == "axisymmetric":
        th = np.pi * k / n_normals
        return np.stack([np.sin(th), np.cos(th)], axis=1)
    z = (k + 0.5) / n_normals  # n_z in (0, 1): the upper half-sphere
    phi = np.pi * (3.0 - np.sqrt(5.0)) * k
    s = np.sqrt(1.0 - z * z)
    return np.stack([s * np.cos(phi), s * np.sin(phi), z], axis=1)


def acoustic_determinants(tangent, layout: str = "axisymmetric", n=None) -> np.ndarray:
    r""":math:`\det Q(n)` of each tangent at each normal: ``(..., len(n))``, Pa^d.

    ``tangent``: ``(..., ncomp, ncomp)`` matrices of the layout; ``n``: ``(k, d)`` normals
    (default :func:`normals`), d = 2 (r, z) in the axisymmetric layout, 3 in 3d.
    """
    lay = get_layout(layout)
    D = as_float_array(tangent, "tangent")
    if D.shape[-2:] != (lay.ncomp, lay.ncomp):
        raise ValueError(
            f"tangent must have shape (..., {lay.ncomp}, {lay.ncomp}) in the {lay.name} layout; "
            f"got {D.shape}"
        )
    V = _VOIGT[lay.name]
    d = V.shape[0]
    n = normals(lay.name) if n is None else as_float_array(n, "n")
    if n.ndim != 2 or n.shape[1] != d:
        raise ValueError(f"n must have shape (k, {d}); got {n.shape}")
    lead = D.shape[:-2]
    D = D.reshape(-1, lay.ncomp, lay.ncomp)
    out = np.empty((D.shape[0], n.shape[0]))
    # C_(il)(jk) = D[V_ij, V_kl], so that Q(n)_jk = (n_i n_l) C_(il)(jk)
    a = np.arange(d * d)  # the pair (i, l) at a = i*d + l, the pair (j, k) at a = j*d + k
    rows = V[(a // d)[:, None], (a // d)[None, :]]  # V_ij
    cols = V[(a % d)[None, :], (a % d)[:, None]]  # V_kl
    if d == 2:  # det Q(n) is a quartic form in (n_r, n_z): five coefficients per point
        basis = np.stack([n[:, 0] ** (4 - k) * n[:, 1] ** k for k in range(5)])
    else:  # Q(n) itself, one matrix product per block: (m (jk), (il)) @ ((il), normals)
        basis = np.einsum("ai,al->ail", n, n).reshape(len(n), d * d).T
    for lo in range(0, D.shape[0], _BLOCK):
        C = D[lo : lo + _BLOCK][:, rows, cols]  # (m, (il), (jk))
        m = C.shape[0]
        if d == 2:
            out[lo : lo + m] = _quartic(C) @ basis
        else:
            Q = (C.transpose(0, 2, 1).reshape(m * d * d, d * d) @ basis).reshape(m, d * d, -1)
            out[lo : lo + m] = np.linalg.det(np.moveaxis(Q, 1, -1).reshape(m, -1, d, d))
    return out.reshape(lead + (n.shape[0],))


def _quartic(C) -> np.ndarray:
    r"""The coefficients (m, 5) of :math:`\det Q(n) = \sum_k c_k n_r^{4-k} n_z^k` in 2-D from
    ``C`` (m, (il), (jk)): :math:`Q = n_r^2 A + n_r n_z B + n_z^2 E` with :math:`A = C_{(rr)}`,
    :math:`B = C_{(rz)} + C_{(zr)}`, :math:`E = C_{(zz)}`, and
    :math:`\det(X + Y) = \det X + \det Y + t(X, Y)`,
    :math:`t(X, Y) = X_{00} Y_{11} + Y_{00} X_{11} - X_{01} Y_{10} - Y_{01} X_{10}`."""
    A, B, E = C[:, 0], C[:, 1] + C[:, 2], C[:, 3]

    def det(X):
        return X[:, 0] * X[:, 3] - X[:, 1] * X[:, 2]

    def t(X, Y):
        return X[:, 0] * Y[:, 3] + Y[:, 0] * X[:, 3] - X[:, 1] * Y[:, 2] - Y[:, 1] * X[:, 2]

    return np.stack([det(A), t(A, B), t(A, E) + det(B), t(B, E), det(E)], axis=1)


def ellipticity(tangent, layout: str = "axisymmetric", n_normals: int = 180) -> np.ndarray:
    r"""The indicator :math:`\chi = \min_n \det Q(n) / \max_n |\det Q(n)|` of each tangent
    (module docstring, The indicator): shape ``(...)`` of ``tangent``'s leading axes; at most 0
    where the tangent has lost ellipticity, 0 for a zero tangent."""
    det = acoustic_determinants(tangent, layout, normals(layout, n_normals))
    top = np.abs(det).max(axis=-1)
    return np.divide(det.min(axis=-1), top, out=np.zeros_like(top), where=top > 0)

r"""The radial return of a state outside the shear cone :math:`\rho \le \rho_M` (THEORY 6)
at fixed :math:`Z_v`, and its derivative, for the return mapping (:mod:`.return_mapping`)."""

from __future__ import annotations

import numpy as np

from .elasticity import zv_rho2


def cone_return(mat, Z, zv_r2=None):
    """The radial return of THEORY 6 at fixed Z_v: dev Z -> (rho_M/rho) dev Z where
    rho > rho_M (and Z_v > 0). Returns Z, the returned points, dZ/dZ_trial there,
    (ncomp, ncomp, k): m (x) m/3 + s P_dev - (s/Z_v) delta (x) (m + d/(rho^2 Z_v)),
    s = rho_M/rho, delta = dev Z (engineering shear), d its tensor components, and
    :func:`~.elasticity.zv_rho2` of the returned Z. ``zv_r2``: that of ``Z`` if
    the caller has it."""
    Zv, r2, pos = zr = zv_rho2(Z) if zv_r2 is None else zv_r2
    ret = np.flatnonzero(pos & (r2 > mat.r2_max))
    if not ret.size:
        return Z, ret, None, zr
    nc = Z.shape[0]
    Zr, zv, q2 = Z[:, ret], Zv[ret], r2[ret]
    s = np.sqrt(mat.r2_max / q2)
    delta = Zr.copy()
    delta[:3] += zv / 3.0
    Z = Z.copy()
    Z[:, ret] = s * delta
    Z[:3, ret] -= zv / 3.0
    d = delta.copy()
    d[3:] *= 0.5
    cov = d / (q2 * zv)
    cov[:3] += 1.0
    Rp = -(s / zv * delta)[:, None] * cov[None]
    Rp[:3, :3] += 1.0 / 3.0 + s * (np.eye(3) - 1.0 / 3.0)[:, :, None]
    for k in range(3, nc):
        Rp[k, k] += s
    Zv, r2, pos = Zv.copy(), r2.copy(), pos.copy()
    Zv[ret], r2[ret], pos[ret] = zv_rho2(Z[:, ret])
    return Z, ret, Rp, (Zv, r2, pos)

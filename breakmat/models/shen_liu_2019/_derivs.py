"""Container for a scalar field of the gradation and its derivatives in (lam_min, D)."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class Derivatives(NamedTuple):
    """A function of the gradation Gamma = (lam_min, D) with its first and second derivatives.

    Fields that were not requested are ``None``. ``d_lam`` is the derivative with respect to
    ``lam_min`` itself (not its logarithm).
    """

    value: np.ndarray
    d_lam: np.ndarray | None = None
    d_D: np.ndarray | None = None
    d_lam_lam: np.ndarray | None = None
    d_lam_D: np.ndarray | None = None
    d_D_D: np.ndarray | None = None


def from_log_coordinates(lam, order, f, f_L=None, f_D=None, f_LL=None, f_LD=None, f_DD=None):
    """Convert derivatives in (L = ln lam, D) to derivatives in (lam, D).

    d/dlam = (1/lam) d/dL,  d2/dlam2 = (d2/dL2 - d/dL) / lam^2,  d2/dlam dD = (d2/dL dD) / lam.
    """
    if order == 0:
        return Derivatives(f)
    inv = 1.0 / lam
    if order == 1:
        return Derivatives(f, f_L * inv, f_D)
    return Derivatives(f, f_L * inv, f_D, (f_LL - f_L) * inv * inv, f_LD * inv, f_DD)


def check_order(order) -> int:
    if order not in (0, 1, 2):
        raise ValueError(f"order must be 0, 1 or 2; got {order!r}")
    return int(order)


def finalize(order: int, res: Derivatives):
    """``order = 0`` returns the bare array; otherwise the :class:`Derivatives` tuple."""
    return res.value if order == 0 else res


__all__ = ["Derivatives", "from_log_coordinates", "check_order", "finalize"]

"""Tensor algebra of the material contract's vectors (THEORY section 0).

Stress vectors carry tensor shear components, strain vectors engineering shear strains
(:class:`breakmat.contract.Layout`); normal components come first. Tensors are tension
positive, the invariants compression positive.
"""

from __future__ import annotations

import numpy as np

__all__ = ["invariants", "strain_invariants"]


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

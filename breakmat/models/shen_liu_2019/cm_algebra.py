"""Component-major algebra of the return mapping: inner products and per-point matrix
products of (ncomp, m) vectors and (ncomp, ncomp, m) matrices, summed in a fixed order (the
result does not depend on m, unlike a BLAS or einsum reduction)."""

from __future__ import annotations

import numpy as np


def _subset(idx, n):
    """``idx`` (sorted unique indices into n points), or ``slice(None)`` if it holds them all."""
    return slice(None) if idx.size == n else idx



def _dot(x, y):
    """Inner product of component-major tensors given by their tensor components (normal
    components once, shear ones twice), (ncomp, m) -> (m,)."""
    out = x[0] * y[0] + x[1] * y[1] + x[2] * y[2]
    for k in range(3, x.shape[0]):
        out = out + 2.0 * x[k] * y[k]
    return out



def _plain(x, y):
    """Contraction of a covector with a vector, component by component, (ncomp, m) -> (m,)."""
    return (x * y).sum(0)



def matvec(C, u):
    """C u per point for component-major C (ncomp, ncomp, m) and u (ncomp, m), summed in a
    fixed order (the result does not depend on m, unlike a BLAS or einsum reduction)."""
    out = C[:, 0] * u[0]
    for j in range(1, u.shape[0]):
        out += C[:, j] * u[j]
    return out



def matmul(C, R):
    """C R per point for component-major matrices (ncomp, ncomp, m), fixed summation order."""
    return np.stack([matvec(C, R[:, k]) for k in range(R.shape[1])], axis=1)

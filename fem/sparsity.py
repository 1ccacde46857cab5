r"""The sparsity pattern of the Newton matrices, and the work that depends only on it.

The pattern of the free-DOF tangent is fixed for a run: :class:`KeptPattern` keeps one for the
material stiffness plus the boundary terms' entries, :class:`Condensation` splits a matrix of it
on the free and fixed DOFs with index maps computed once, and :class:`PatternTracker` tells a linear
solver when its symbolic work (an ordering, an analysis) must be redone.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import csr_matrix

__all__ = ["Condensation", "KeptPattern"]


class Condensation:
    r"""Split of a CSR matrix on the free and fixed DOFs, with the index work cached.

    :math:`K_{ff}\,\delta u_f = r_f - K_{fc}\,\delta u_c` is the system of the free DOFs.
    The entries of ``K`` that land in :math:`K_{ff}` and :math:`K_{fc}` (and their new column
    numbers) depend only on the sparsity pattern; they are computed once per pattern (the
    :class:`~fem.assembly.FastAssembler` gives every matrix the same pattern arrays), so each
    iteration only gathers ``K.data``.
    """

    def __init__(self, free: np.ndarray, fixed: np.ndarray, n: int):
        self.free, self.fixed, self.n = free, fixed, n
        self._pattern = None

    def _build(self, K: csr_matrix):
        n = self.n
        row = np.repeat(np.arange(n), np.diff(K.indptr))
        isfree = np.zeros(n, dtype=bool)
        isfree[self.free] = True
        number = np.full(n, -1, dtype=np.int64)
        number[self.free] = np.arange(len(self.free))
        number[self.fixed] = np.arange(len(self.fixed))
        rf = isfree[row]
        parts = {}
        for name, cmask, ncols in (
            ("ff", isfree, len(self.free)),
            ("fc", ~isfree, len(self.fixed)),
        ):
            sel = np.flatnonzero(rf & cmask[K.indices])
            counts = np.bincount(number[row[sel]], minlength=len(self.free))
            indptr = np.zeros(len(self.free) + 1, dtype=K.indptr.dtype)
            np.cumsum(counts, out=indptr[1:])
            parts[name] = (sel, number[K.indices[sel]].astype(K.indices.dtype), indptr, ncols)
        self._pattern = (K.indptr, K.indices, parts)

    def split(self, K) -> tuple[csr_matrix, csr_matrix]:
        """``(K_ff, K_fc)`` as CSR matrices."""
        K = K.tocsr()
        p = self._pattern
        if p is None or not _same_pattern(p[0], p[1], K):
            if not K.has_canonical_format:
                K = K.copy()
                K.sum_duplicates()
            self._build(K)
        parts = self._pattern[2]
        out = []
        for name in ("ff", "fc"):
            sel, indices, indptr, ncols = parts[name]
            M = csr_matrix((K.data[sel], indices, indptr), shape=(len(self.free), ncols))
            M.has_sorted_indices = True
            out.append(M)
        return out[0], out[1]


class KeptPattern:
    r""":math:`K + E` on a sparsity pattern kept for the run.

    ``K`` is the material stiffness (the assembler's pattern, fixed for the run) and ``E`` the
    boundary terms' :math:`K_b + C_b K`, whose entries sit on a few rows and appear and vanish
    with the terms' state (a node that sticks or slips). scipy's sparse sum drops the entries
    that vanish, so the pattern of :math:`K + E` would change from one iteration to the next,
    and with it the work kept per pattern (:class:`Condensation`'s index maps, the fill-reducing
    ordering of :mod:`fem.ordering`). Here :math:`E` is scattered into a kept pattern, the
    assembler's extended by every entry :math:`E` has had so far (explicit zeros where an entry
    vanished), so the sum keeps one pattern, and the same index arrays, unless :math:`E`
    brings an entry never seen before.
    """

    def __init__(self):
        self._base = None  # (indptr, indices) of K the kept pattern was built for
        self._indptr = self._indices = self._keys = self._kmap = None

    def _keys_of(self, indptr, indices, n) -> np.ndarray:
        rows = np.repeat(np.arange(len(indptr) - 1, dtype=np.int64), np.diff(indptr))
        return rows * n + indices

    def _reset(self, K: csr_matrix):
        self._base = (K.indptr, K.indices)
        self._indptr, self._indices = K.indptr, K.indices
        self._keys = self._keys_of(K.indptr, K.indices, K.shape[1])
        self._kmap = None  # K's entries are the kept pattern's, in order

    def _extend(self, K: csr_matrix, E: csr_matrix):
        ones = csr_matrix((np.ones(len(self._indices)), self._indices, self._indptr), K.shape)
        U = (ones + csr_matrix((np.ones(E.nnz), E.indices, E.indptr), K.shape)).tocsr()
        U.sort_indices()
        self._indptr, self._indices = U.indptr, U.indices.astype(K.indices.dtype)
        self._keys = self._keys_of(U.indptr, U.indices, K.shape[1])
        self._kmap = np.searchsorted(self._keys, self._keys_of(K.indptr, K.indices, K.shape[1]))

    def add(self, K: csr_matrix, E, overwrite_K: bool = False) -> csr_matrix:
        """:math:`K + E` (``E`` may be None) on the kept pattern.

        With ``overwrite_K`` the sum may be formed in ``K.data`` (when the kept pattern is
        ``K``'s own), which the caller then must not use again: the Newton solver's ``K`` is a
        fresh matrix of the assembler, and a copy of its entries (50 MB at 200k DOFs) is spared
        (``docs/performance.md``).
        """
        K = K if isinstance(K, csr_matrix) else csr_matrix(K)
        if not K.has_sorted_indices:
            K = K.copy()
            K.sum_duplicates()
        b = self._base
        if b is None or not _same_pattern(b[0], b[1], K):
            self._reset(K)
        pos = None
        if E is not None:
            E = csr_matrix(E)
            E.sum_duplicates()
            keys = self._keys_of(E.indptr, E.indices, K.shape[1])
            pos = np.searchsorted(self._keys, keys)
            inside = pos < len(self._keys)
            inside[inside] = self._keys[pos[inside]] == keys[inside]
            if not inside.all():
                self._extend(K, E)
                pos = np.searchsorted(self._keys, keys)
        if self._kmap is None:
            if pos is None:
                return K  # nothing to add, and K's pattern is the kept one
            data = K.data if overwrite_K else K.data.copy()
        else:
            data = np.zeros(len(self._indices))
            data[self._kmap] = K.data
        if pos is not None:
            data[pos] += E.data  # E canonical: its positions are distinct
        out = csr_matrix((data, self._indices, self._indptr), shape=K.shape)
        out.has_sorted_indices = True
        out.has_canonical_format = True
        return out


def _same_array(a: np.ndarray, b: np.ndarray) -> bool:
    """True when ``a`` and ``b`` view the same memory with the same layout (no data read)."""
    return (
        a.__array_interface__["data"][0] == b.__array_interface__["data"][0]
        and a.shape == b.shape
        and a.strides == b.strides
        and a.dtype == b.dtype
    )


def _same_pattern(indptr: np.ndarray, indices: np.ndarray, A) -> bool:
    """True when ``A`` has the sparsity pattern ``(indptr, indices)``: the same memory (no data
    read, the common case: one run's matrices share their index arrays) or equal arrays."""
    return (_same_array(indptr, A.indptr) and _same_array(indices, A.indices)) or (
        indptr.shape == A.indptr.shape
        and indices.shape == A.indices.shape
        and np.array_equal(indptr, A.indptr)
        and np.array_equal(indices, A.indices)
    )


class PatternTracker:
    """The sparsity pattern a symbolic analysis was done for; ``changed(A)`` compares cheaply
    (the condensed matrices of one run share their index arrays, :class:`Condensation`)."""

    def __init__(self):
        self._indptr = self._indices = None

    def changed(self, A) -> bool:
        if self._indptr is not None and _same_pattern(self._indptr, self._indices, A):
            return False
        self._indptr, self._indices = A.indptr.copy(), A.indices.copy()
        return True

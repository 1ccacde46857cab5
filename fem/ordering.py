r"""Fill-reducing orderings of the Newton matrices, computed once per sparsity pattern.

The tangent's sparsity pattern is fixed for a run, so the ordering that keeps the fill of its
LU factors small is too. :func:`fill_ordering` computes a symmetric ordering :math:`p` from
the pattern of :math:`A + A^T` (the tangents are structurally symmetric, and their symmetric
part is positive definite, so diagonal pivots are the rule):

- METIS multilevel nested dissection (pymetis) when it is installed: for the meshes of a 2-D
  problem, :math:`O(n \log n)` fill and :math:`O(n^{3/2})` operations. METIS runs on the
  graph of *supervariables* (the rows of :math:`A + A^T` with the same pattern, the two
  displacement components of a node), weighted by their size: a quarter of the edges;
- otherwise SuperLU's multiple minimum degree on :math:`A^T + A` (``MMD_AT_PLUS_A``, the
  column permutation of one factorisation).

:class:`SymmetricPermutation` forms :math:`P A P^T` (:math:`(PAP^T)_{ij} = A_{p_i p_j}`) for
every matrix of the pattern with one gather of ``A.data``.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import csc_matrix, csr_matrix
from scipy.sparse.linalg import splu

__all__ = ["SymmetricPermutation", "fill_ordering", "have_metis", "supervariables"]


def have_metis() -> bool:
    """True when pymetis can be imported."""
    try:
        import pymetis  # noqa: F401
    except ImportError:
        return False
    return True


def _symmetric_pattern(A) -> csr_matrix:
    """The pattern of :math:`A + A^T` without the diagonal, sorted (values are 1)."""
    A = csr_matrix(A)
    P = csr_matrix((np.ones(A.nnz), A.indices, A.indptr), shape=A.shape)
    S = (P + P.T).tocsr()
    S.setdiag(0)
    S.eliminate_zeros()
    S.sort_indices()
    return S


def supervariables(S: csr_matrix) -> np.ndarray:
    """Number of the supervariable of every row of the symmetric pattern ``S``: rows with the
    same closed neighbourhood (their columns and the row itself) are one supervariable.

    Rows are grouped by a hash of the closed neighbourhood (its size and two sums over its
    indices); every member of a group is then compared entry by entry with the group's first
    row and split off when they differ, so the grouping is exact."""
    n = S.shape[0]
    C = (S + csr_matrix((np.ones(n), (np.arange(n), np.arange(n))), shape=S.shape)).tocsr()
    C.sort_indices()
    size = np.diff(C.indptr)
    rows = np.repeat(np.arange(n), size)
    w = np.random.default_rng(12345).random(n)
    keys = (np.bincount(rows, w[C.indices], n), np.bincount(rows, C.indices, n), size)
    order = np.lexsort(keys)
    new = np.zeros(n, dtype=bool)
    new[1:] = np.any([np.diff(k[order]) != 0 for k in keys], axis=0)
    group = np.empty(n, dtype=np.int64)
    group[order] = np.cumsum(new)
    first = np.full(group.max() + 1, n, dtype=np.int64)
    np.minimum.at(first, group, np.arange(n))
    rep = first[group]  # the group's first row; same size as row i by the hash
    offset = np.arange(C.nnz) - C.indptr[rows]
    differs = np.bincount(rows, C.indices != C.indices[C.indptr[rep[rows]] + offset], n) > 0
    out = group.copy()
    out[differs] = group.max() + 1 + np.arange(int(differs.sum()))
    _, out = np.unique(out, return_inverse=True)
    return out.ravel()


def _metis(S: csr_matrix) -> np.ndarray:
    import pymetis

    n = S.shape[0]
    sv = supervariables(S)
    m = int(sv.max()) + 1
    # the quotient graph: supervariables adjacent when any of their rows are
    rows = np.repeat(np.arange(n), np.diff(S.indptr))
    Q = csr_matrix((np.ones(S.nnz), (sv[rows], sv[S.indices])), shape=(m, m))
    Q.setdiag(0)
    Q.eliminate_zeros()
    Q.sort_indices()
    weights = np.bincount(sv, minlength=m)
    if m == 1:
        order = np.zeros(1, dtype=np.int64)
    else:
        adjacency = pymetis.CSRAdjacency(Q.indptr.astype(np.int32), Q.indices.astype(np.int32))
        order = np.asarray(pymetis.nested_dissection(adjacency, vweights=weights.tolist())[0])
    rank = np.empty(m, dtype=np.int64)
    rank[order] = np.arange(m)
    return np.argsort(rank[sv], kind="stable")


def _mmd(A) -> np.ndarray:
    A = csr_matrix(A)
    S = _symmetric_pattern(A)
    # a diagonally dominant matrix of the pattern: SuperLU keeps its diagonal pivots, and the
    # column permutation is then the symmetric minimum-degree ordering
    M = csc_matrix(S + csr_matrix((S.getnnz(axis=1) + 1.0, (np.arange(S.shape[0]),) * 2)))
    lu = splu(M, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options={"SymmetricMode": True})
    return np.argsort(lu.perm_c)


def fill_ordering(A, method: str = "auto") -> np.ndarray:
    r"""A symmetric fill-reducing ordering ``p`` of the square sparse matrix ``A``: row and
    column ``p[k]`` of ``A`` become the ``k``-th of :math:`P A P^T`.

    ``method``: ``"metis"`` (nested dissection, needs pymetis), ``"mmd"`` (SuperLU's multiple
    minimum degree on :math:`A^T + A`) or ``"auto"`` (METIS when installed)."""
    if method not in ("auto", "metis", "mmd"):
        raise ValueError(f"ordering method must be 'auto', 'metis' or 'mmd'; got {method!r}")
    if A.shape[0] != A.shape[1]:
        raise ValueError(f"fill_ordering needs a square matrix; got shape {A.shape}")
    if A.shape[0] == 0:
        return np.zeros(0, dtype=np.int64)
    if method == "metis" or (method == "auto" and have_metis()):
        return _metis(_symmetric_pattern(A))
    return _mmd(A)


class SymmetricPermutation:
    r""":math:`B = P A P^T` for the matrices of one sparsity pattern, as CSC arrays.

    The index work is done once (:math:`B`'s ``indptr`` and ``indices`` and the gather map of
    ``A.data``); :meth:`data` is then one gather. ``perm`` is the ordering ``p``
    (:math:`B_{ij} = A_{p_i p_j}`): :math:`A x = b` is :math:`B\,(x_p) = b_p`. CSC, the
    storage SuperLU factorises: a CSR matrix read as CSC is the transpose, whose triangular
    solves (``trans="T"``) are slower than those of the matrix itself (``docs/performance.md``,
    "fem.linalg and fem.ordering: the figures behind their choices").
    """

    def __init__(self, A: csr_matrix, perm: np.ndarray):
        A = csr_matrix(A)
        self.perm = np.asarray(perm, dtype=np.int64)
        # entries numbered 1..nnz (exact in float64), permuted; the numbers are the gather map
        numbered = csr_matrix((np.arange(1, A.nnz + 1, dtype=float), A.indices, A.indptr), A.shape)
        B = csc_matrix(numbered[self.perm][:, self.perm])
        B.sort_indices()
        self.gather = B.data.astype(np.int64) - 1
        self.indptr, self.indices, self.shape = B.indptr, B.indices, A.shape

    def data(self, A: csr_matrix) -> np.ndarray:
        """The entries of :math:`P A P^T` in this pattern's (CSC) order."""
        return A.data[self.gather]

    def matrix(self, A: csr_matrix) -> csc_matrix:
        """:math:`P A P^T` as a CSC matrix."""
        return csc_matrix((self.data(A), self.indices, self.indptr), shape=self.shape)

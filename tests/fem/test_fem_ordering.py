"""The fill-reducing ordering kept per sparsity pattern (fem.ordering) and SuperLU on it."""

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.sparse.linalg import splu, spsolve

import fem.direct as direct
from fem import ordering
from fem.direct import SuperLU
from fem.linalg import ReusedFactorisation
from fem.ordering import SymmetricPermutation, fill_ordering, have_metis, supervariables

METHODS = ["mmd"] + (["metis"] if have_metis() else [])


def grid_elasticity_like(n: int, seed: int = 0) -> sp.csr_matrix:
    """A non-symmetric matrix with the pattern of a 2-DOF-per-node 9-point stencil on an
    n x n grid (as a Q1 vector problem), diagonally dominant: nodes couple to their 8
    neighbours, both components to both."""
    rng = np.random.default_rng(seed)
    idx = np.arange(n * n).reshape(n, n)
    rows, cols = [], []
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            a = idx[max(0, -di) : n - max(0, di), max(0, -dj) : n - max(0, dj)].ravel()
            b = idx[max(0, di) : n + min(0, di), max(0, dj) : n + min(0, dj)].ravel()
            for ca in (0, 1):
                for cb in (0, 1):
                    rows.append(2 * a + ca)
                    cols.append(2 * b + cb)
    rows, cols = np.concatenate(rows), np.concatenate(cols)
    A = sp.csr_matrix((rng.uniform(-1, 1, rows.size), (rows, cols)), shape=(2 * n * n,) * 2)
    A = A + sp.diags(np.abs(A).sum(axis=1).A1 + 1.0)
    A.sort_indices()
    return A.tocsr()


def lu_fill(A, perm) -> int:
    B = A[perm][:, perm].tocsc()
    lu = splu(B, permc_spec="NATURAL", diag_pivot_thresh=0.0)
    return lu.L.nnz + lu.U.nnz


def test_supervariables_are_the_nodes_of_a_two_component_pattern():
    A = grid_elasticity_like(7)
    sv = supervariables(ordering._symmetric_pattern(A))
    assert sv.max() + 1 == 49
    # the two components of a node share their supervariable, different nodes do not
    assert np.array_equal(sv[0::2], sv[1::2])
    assert np.unique(sv[0::2]).size == 49


def test_supervariables_are_exact_on_random_patterns():
    """Every group's rows have the same closed neighbourhood, and rows of different groups
    differ (brute force over all pairs)."""
    rng = np.random.default_rng(3)
    for trial in range(20):
        n = 30
        M = sp.random(n, n, density=0.08, random_state=trial, format="csr")
        # duplicate some rows' patterns so that supervariables exist
        for i in rng.choice(n, 6, replace=False):
            j = rng.integers(n)
            M = M.tolil()
            M[i, :] = M[j, :]
            M[:, i] = M[:, j]
            M[i, j] = M[j, i] = 1.0
            M = M.tocsr()
        S = ordering._symmetric_pattern(M)
        sv = supervariables(S)
        D = (S + sp.eye(n)).toarray() != 0
        same = np.array([[np.array_equal(D[i], D[j]) for j in range(n)] for i in range(n)])
        assert np.array_equal(same, sv[:, None] == sv[None, :]), trial


@pytest.mark.parametrize("method", METHODS)
def test_fill_ordering_is_a_permutation_that_reduces_fill(method):
    """On a 40 x 40 grid the kept ordering fills far less than the natural (banded) order,
    and METIS's nested dissection no more than 1.1x minimum degree."""
    A = grid_elasticity_like(40)
    p = fill_ordering(A, method)
    assert np.array_equal(np.sort(p), np.arange(A.shape[0]))
    natural = lu_fill(A, np.arange(A.shape[0]))
    fill = lu_fill(A, p)
    assert fill < 0.6 * natural, (fill, natural)
    if method == "metis":
        assert fill <= 1.1 * lu_fill(A, fill_ordering(A, "mmd"))


def test_symmetric_permutation_is_p_a_pt():
    A = grid_elasticity_like(6, seed=4)
    p = np.random.default_rng(1).permutation(A.shape[0])
    P = SymmetricPermutation(A, p)
    A2 = A.copy()
    A2.data = np.random.default_rng(2).standard_normal(A.nnz)  # another matrix of the pattern
    B = P.matrix(A2)
    np.testing.assert_array_equal(B.toarray(), A2.toarray()[np.ix_(p, p)])


@pytest.mark.parametrize("method", METHODS + ["auto", "superlu"])
def test_superlu_on_the_kept_ordering_solves_to_round_off(method):
    A = grid_elasticity_like(12, seed=5)
    b = np.random.default_rng(6).standard_normal(A.shape[0])
    x = SuperLU(method).solve(A, b, 0.0)
    ref = spsolve(A.tocsc(), b)
    np.testing.assert_allclose(x, ref, rtol=0, atol=1e-12 * np.abs(ref).max())


def test_the_ordering_is_computed_once_per_pattern(monkeypatch):
    calls = []
    real = direct.fill_ordering

    def counting(A, method="auto"):
        calls.append(A.shape)
        return real(A, method)

    monkeypatch.setattr(direct, "fill_ordering", counting)
    A = grid_elasticity_like(8, seed=7)
    lin = ReusedFactorisation(SuperLU())
    b = np.ones(A.shape[0])
    for k in range(3):
        A2 = A.copy()
        A2.data = A.data * (1 + 0.1 * k)
        lin.reset()  # a step cut: the numerical factorisation goes, the ordering stays
        x = lin.solve(A2, b, 0.0)
        np.testing.assert_allclose(A2 @ x, b, atol=1e-12)
    assert len(calls) == 1
    B = grid_elasticity_like(9, seed=7)  # another pattern: ordered afresh
    lin.reset()
    np.testing.assert_allclose(B @ lin.solve(B, np.ones(B.shape[0]), 0.0), 1.0, atol=1e-12)
    assert len(calls) == 2


def test_bad_ordering_names_are_refused():
    with pytest.raises(ValueError, match="SuperLU ordering must be .*; got 'amd'"):
        SuperLU("amd")
    with pytest.raises(ValueError, match="ordering method must be .*; got 'nd'"):
        fill_ordering(sp.eye(3, format="csr"), "nd")
    with pytest.raises(ValueError, match=r"square matrix; got shape \(2, 3\)"):
        fill_ordering(sp.csr_matrix((2, 3)))

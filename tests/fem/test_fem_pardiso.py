"""MKL PARDISO as called by :class:`fem.linalg.Pardiso`, and the ``"auto"`` default.

The substitution GMRES applies (``precondition``) is not refined; the direct solve refines
when its residual asks for it; factorisations are bitwise reproducible (a resumed
``pardiso-reuse-run`` relies on it); ``"auto"`` takes PARDISO where pypardiso imports and
SuperLU where it does not.
"""

from __future__ import annotations

import gc
import sys

import numpy as np
import pytest
import scipy.sparse as sp

from fem import linalg
from fem.linalg import auto_linear_solver, available_linear_solvers, linear_solver

needs_pardiso = pytest.mark.skipif(
    "pardiso" not in available_linear_solvers(), reason="needs pypardiso, which is not installed"
)


def _plate(n=120, seed=1):
    """A non-symmetric 2-D five-point operator with a positive definite symmetric part
    (n^2 unknowns: large enough for MKL to run its threads)."""
    rng = np.random.default_rng(seed)
    T = sp.diags([-1.0, 2.0, -1.0], [-1, 0, 1], shape=(n, n))
    A = sp.kronsum(T, T) + sp.diags(rng.uniform(0.0, 0.2, n * n - 1), 1)
    return A.tocsr()


def _static_pivot_trap(n=200, seed=0):
    """A sparse matrix whose row 1 repeats row 0 but for 5e-14 of the diagonal and one entry:
    PARDISO's static pivoting loses accuracy on it without reporting a perturbed pivot."""
    rng = np.random.default_rng(seed)
    A = (sp.random(n, n, density=0.05, random_state=rng) + 4.0 * sp.eye(n)).tolil()
    A[1, :] = A[0, :]
    A[1, 1] += 5e-14 * A[0, 0]
    A[1, 3] += 0.1
    return A.tocsr(), rng.standard_normal(n)


def _relres(A, x, b):
    return np.linalg.norm(b - A @ x) / np.linalg.norm(b)


@needs_pardiso
def test_the_direct_solve_refines_where_the_substitution_is_inaccurate():
    A, b = _static_pivot_trap()
    lin = linear_solver("pardiso")
    solve = lin.factorize(A)
    assert _relres(A, solve.precondition(b), b) > 1e-8  # the substitution alone
    assert lin.perturbed_pivots == 0  # and PARDISO did not say so
    x = solve.solve(b)
    assert _relres(A, x, b) < 1e-13
    # the same system through scipy's SuperLU (partial pivoting), independently
    ref = sp.linalg.spsolve(A.tocsc(), b)
    assert _relres(A, ref, b) < 1e-13


@needs_pardiso
@pytest.mark.parametrize("n", [5, 9, 30, 120])
def test_the_substitution_is_unrefined_and_accurate_on_a_well_conditioned_matrix(n):
    # small matrices too: PARDISO's "improved" two-level factorisation (iparm(24) = 10) left
    # residuals from 0.4 |b| to overflow at 25 to 900 unknowns, without an error
    A = _plate(n)
    b = np.random.default_rng(2).standard_normal(A.shape[0])
    lin = linear_solver("pardiso")
    solve = lin.factorize(A)
    x = solve.precondition(b)
    assert lin.iparm[6] == 0  # iparm(7): refinement steps done
    assert _relres(A, x, b) < 1e-13
    np.testing.assert_array_equal(solve.solve(b), x)  # the residual check keeps it


@needs_pardiso
def test_factorisations_and_substitutions_are_reproducible_bit_for_bit():
    """Without MKL's conditional numerical reproducibility, on two threads, 1 to 5 of these 6
    refactorisations and up to 8 of 15 substitutions differed from the first in the last
    bits (measured in five runs)."""
    A = _plate(150)
    b = np.random.default_rng(3).standard_normal(A.shape[0])
    lin = linear_solver("pardiso")
    assert lin.reproducible
    x0 = lin.factorize(A).precondition(b)
    again = [lin.factorize(A).precondition(b) for _ in range(6)]
    solve = lin.factorize(A)
    again += [solve.precondition(b) for _ in range(15)]
    other = linear_solver("pardiso")  # another instance (a resumed run)
    again.append(other.factorize(A).precondition(b))
    del other
    gc.collect()  # releases its memory (phase -1)
    assert all(np.array_equal(x0, x) for x in again)


@needs_pardiso
def test_the_index_arrays_of_int64_or_unsorted_matrices_are_converted():
    A = _plate(40)
    b = np.ones(A.shape[0])
    B = sp.csr_matrix(
        (A.data, A.indices.astype(np.int64), A.indptr.astype(np.int64)), shape=A.shape
    )
    C = A.copy()
    C.has_sorted_indices = False
    perm = np.arange(C.indptr[1])[::-1]  # reverse the first row's entries
    C.indices[: C.indptr[1]] = C.indices[perm]
    C.data[: C.indptr[1]] = C.data[perm]
    for M in (B, C):
        assert _relres(A, linear_solver("pardiso").solve(M, b, 0.0), b) < 1e-13


@needs_pardiso
def test_auto_is_pardiso_where_it_is_installed():
    assert auto_linear_solver() == "pardiso-reuse-run"
    assert linear_solver("auto").name == "pardiso-reuse-run"


def test_auto_is_superlu_without_pypardiso(monkeypatch):
    monkeypatch.setitem(sys.modules, "pypardiso", None)
    linalg._installed.cache_clear()
    try:
        assert auto_linear_solver() == "superlu-reuse-run"
        lin = linear_solver("auto")
        assert lin.name == "superlu-reuse-run"
        A = _plate(30)
        b = np.ones(A.shape[0])
        assert _relres(A, lin.solve(A, b, 0.0), b) < 1e-13
    finally:
        linalg._installed.cache_clear()

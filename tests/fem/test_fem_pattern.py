"""One sparsity pattern for a run's linear solves (fem.sparsity.KeptPattern), and the work kept
per pattern done once on a frictional ring, whose boundary terms come and go with stick/slip."""

import numpy as np
import pytest
import scipy.sparse as sp
from fem_helpers import fe_config, installed

import fem.direct as direct
import fem.linalg as linalg
import fem.sparsity as sparsity
from fem.sparsity import KeptPattern


def _random_rows(n, rows, cols_per_row, rng, zero=False):
    r = np.repeat(rows, cols_per_row)
    c = rng.integers(0, n, r.size)
    v = np.zeros(r.size) if zero else rng.standard_normal(r.size)
    return sp.csr_matrix((v, (r, c)), shape=(n, n))


def test_sum_on_the_kept_pattern_equals_the_sum():
    rng = np.random.default_rng(0)
    n = 60
    K = sp.random(n, n, density=0.1, random_state=1, format="csr") + sp.eye(n, format="csr")
    K.sort_indices()
    kp = KeptPattern()
    seen = []
    for k in range(12):
        # a few rows, a changing set of entries; some iterations without any
        E = None if k % 4 == 3 else _random_rows(n, rng.choice(n, 4, replace=False), 3, rng)
        K2 = K.copy()
        K2.data = rng.standard_normal(K.nnz)  # the material stiffness changes too
        S = kp.add(K2, E)
        want = K2.toarray() + (0 if E is None else E.toarray())
        np.testing.assert_array_equal(S.toarray(), want)
        assert S.has_sorted_indices
        seen.append((S.indptr, S.indices))
    # the pattern only grows, so every result's pattern holds every earlier one
    last = sp.csr_matrix((np.ones(len(seen[-1][1])), seen[-1][1], seen[-1][0]), shape=(n, n))
    for indptr, indices in seen:
        P = sp.csr_matrix((np.ones(len(indices)), indices, indptr), shape=(n, n))
        assert (abs(P) - abs(last)).max() <= 0  # P's entries are in last's pattern


def test_the_pattern_is_kept_while_no_new_entry_comes():
    rng = np.random.default_rng(2)
    n = 40
    K = (sp.random(n, n, density=0.2, random_state=3, format="csr") + sp.eye(n)).tocsr()
    K.sort_indices()
    E1 = _random_rows(n, np.array([3, 7]), 5, rng)
    kp = KeptPattern()
    a = kp.add(K, E1)
    # the same entries with other values, some vanishing (stick instead of slip): same arrays
    E2 = E1.copy()
    E2.data = np.where(np.arange(E2.nnz) % 2 == 0, 0.0, 2 * E2.data)
    E2.eliminate_zeros()
    b = kp.add(K, E2)
    c = kp.add(K, None)
    for m in (b, c):  # the same memory: the kept per-pattern work is found without a compare
        assert sparsity._same_array(m.indices, a.indices) and sparsity._same_array(
            m.indptr, a.indptr
        )
    np.testing.assert_array_equal(c.toarray(), K.toarray())  # explicit zeros where E vanished
    np.testing.assert_array_equal(b.toarray(), K.toarray() + E2.toarray())


@pytest.mark.parametrize("overwrite", [False, True])
def test_overwrite_forms_the_sum_in_K_only_when_asked(overwrite):
    """``overwrite_K``: the same sum, in ``K.data`` itself (no copy) where the kept pattern is
    ``K``'s; without it ``K`` is left as it was."""
    rng = np.random.default_rng(4)
    n = 30
    K = (sp.random(n, n, density=0.2, random_state=5, format="csr") + sp.eye(n)).tocsr()
    K.sort_indices()
    rows = np.array([2, 11])  # E's entries inside K's pattern: the kept pattern stays K's
    cols = np.array([K.indices[K.indptr[r]] for r in rows])
    E = sp.csr_matrix((rng.standard_normal(2), (rows, cols)), shape=(n, n))
    before = K.toarray()
    S = KeptPattern().add(K, E, overwrite_K=overwrite)
    np.testing.assert_array_equal(S.toarray(), before + E.toarray())
    assert np.shares_memory(S.data, K.data) == overwrite
    if not overwrite:
        np.testing.assert_array_equal(K.toarray(), before)


@pytest.mark.parametrize(
    "linear",
    [
        "superlu-reuse-run",
        installed("pardiso-reuse-run"),
    ],
)
def test_a_frictional_ring_keeps_one_pattern_for_the_run(monkeypatch, linear):
    """On the Coulomb ring the boundary terms' entries come and go with the nodes' stick/slip
    state; the condensation's index maps and the fill-reducing ordering (SuperLU's kept
    ordering, PARDISO's phase 11) are built once."""
    from fem.run import run

    counts = {"build": 0, "order": 0}
    build, order = linalg.Condensation._build, direct.fill_ordering
    call = direct.Pardiso._call

    def counting_build(self, K):
        counts["build"] += 1
        return build(self, K)

    def counting_order(A, method="auto"):
        counts["order"] += 1
        return order(A, method)

    def counting_call(self, phase, A, b):
        counts["order"] += phase == 11
        return call(self, phase, A, b)

    monkeypatch.setattr(linalg.Condensation, "_build", counting_build)
    monkeypatch.setattr(direct, "fill_ordering", counting_order)
    monkeypatch.setattr(direct.Pardiso, "_call", counting_call)
    cfg = fe_config(
        mesh=(6, 6),
        boundary={"wall": "coulomb", "wall_friction": 0.2},
        loading={"steps": [8, 3]},
        solver={"linear": linear},
    )
    res = run(cfg, None, progress=False)
    slips = [r for r in res.reports if r.iterations > 0]
    assert len(slips) == 11
    assert counts == {"build": 1, "order": 1}

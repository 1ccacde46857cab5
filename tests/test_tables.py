"""The eta / Q table (breakmat.models.shen_liu_2019.tables) against the direct quadrature (breakmat.models.shen_liu_2019.micro.eta_LD).

The reference is computed here, at test time: 2e4 random points over the whole domain
1e-8 <= lam_min <= 0.999, 0 <= D <= 3, plus the domain edges and corners and both sides of every
patch edge. A slow test repeats it on 1.2e5 more points. Error measures (module docstring of
breakmat.models.shen_liu_2019.tables):

- eta: relative; d eta/d lam_min: relative; d eta/d D: relative to eta (it crosses zero);
- Q: relative to |Q_lam| + |Q_D| (Q crosses zero at ultimate gradations). For lam_min > 0.99 the
  direct Q scatters by up to ~5e-9 with the node count (rounding), and the bound there is 1e-10
  plus twice that scatter, measured per point over seven node counts;
- derivatives of Q and second derivatives of eta (differentiated interpolants): looser bounds.
"""

import numpy as np
import pytest

import breakmat as bm
from breakmat.models.shen_liu_2019 import tables
from breakmat.models.shen_liu_2019.breakage import q_LD
from breakmat.models.shen_liu_2019.gradation import specific_surface_LD
from breakmat.models.shen_liu_2019.micro import eta_LD

L_MIN, L_MAX = np.log(tables.LAM_RANGE[0]), np.log(tables.LAM_RANGE[1])
NEAR_ONE = np.log(0.99)


@pytest.fixture(scope="module")
def table():
    return tables.eta_table()


def edge_points(table, rng, n_per_edge=40):
    """Domain edges and corners, and points 1e-9 on either side of every patch edge."""
    L = [np.full(n_per_edge, L_MIN), np.full(n_per_edge, L_MAX)]
    D = [rng.uniform(0, 3, n_per_edge), rng.uniform(0, 3, n_per_edge)]
    for d in (0.0, 3.0):
        L.append(rng.uniform(L_MIN, L_MAX, n_per_edge))
        D.append(np.full(n_per_edge, d))
    L.append(np.array([L_MIN, L_MIN, L_MAX, L_MAX]))
    D.append(np.array([0.0, 3.0, 0.0, 3.0]))
    for edge in table.L_edges[1:-1]:
        for side in (-1e-9, 1e-9):
            L.append(np.full(n_per_edge, edge + side))
            D.append(rng.uniform(0, 3, n_per_edge))
    for i, nd in enumerate(table.d_counts):
        for j in range(1, nd):
            for side in (-1e-9, 1e-9):
                L.append(rng.uniform(table.L_edges[i], table.L_edges[i + 1], 4))
                D.append(np.full(4, 3.0 * j / nd + side))
    return np.concatenate(L), np.concatenate(D)


def sample(table, n, seed):
    rng = np.random.default_rng(seed)
    L = rng.uniform(L_MIN, L_MAX, n)
    D = rng.uniform(0.0, 3.0, n)
    Le, De = edge_points(table, rng)
    return np.concatenate([L, Le]), np.concatenate([D, De])


def errors(table, L, D):
    ref = eta_LD(L, D, order=2)
    tab = table.eta_LD(L, D, order=2)
    qr = q_LD(L, D, order=1)
    qt = table.q_LD(L, D, order=1)
    _, sL, sD = specific_surface_LD(L, D, order=1)
    scale = np.abs(ref[1] / sL) + np.abs(ref[2] / sD)  # |Q_lam| + |Q_D|
    e = ref[0]
    return {
        "eta": np.abs(tab[0] - e) / e,
        "eta_L": np.abs(tab[1] - ref[1]) / np.abs(ref[1]),
        "eta_D": np.abs(tab[2] - ref[2]) / e,
        "eta_2nd": np.max([np.abs(t - r) for t, r in zip(tab[3:], ref[3:], strict=True)], 0) / e,
        "Q": np.abs(qt[0] - qr[0]) / scale,
        "Q_1st": np.maximum(np.abs(qt[1] - qr[1]), np.abs(qt[2] - qr[2])) / scale,
    }


# bounds for lam_min <= 0.99; (bound for 0.99 < lam_min <= 0.999, where it differs)
BOUNDS = {
    "eta": (1e-10, 1e-10),
    "eta_L": (1e-10, 1e-10),
    "eta_D": (1e-10, 1e-10),
    "eta_2nd": (3e-9, 3e-9),
    "Q": (1e-10, 1e-8),
    "Q_1st": (3e-8, 1e-5),
}


def q_scatter(L, D, counts=(12, 16, 20, 24, 32, 48, 64)):
    """Spread of the direct Q over node counts, relative to |Q_lam| + |Q_D| (its rounding noise)."""
    _, sL, sD = specific_surface_LD(L, D, order=1)
    qs = []
    for n in counts:
        _, eL, eD = eta_LD(L, D, order=1, n=n)
        qs.append(-(eL / sL + eD / sD))
    qs = np.array(qs)
    return (qs.max(0) - qs.min(0)) / (np.abs(eL / sL) + np.abs(eD / sD))


def check(table, n, seed):
    L, D = sample(table, n, seed)
    err = errors(table, L, D)
    near = L > NEAR_ONE
    # near lam_min = 1 the bound on Q is twice the quadrature's own scatter over seven node
    # counts (a sample of its rounding noise), plus 1e-10
    spread = q_scatter(L[near], D[near])
    ratio = err["Q"][near] / (1e-10 + 2.0 * spread)
    assert np.all(ratio <= 1.0), (ratio.max(), err["Q"][near].max())
    report = {"Q_near_one_vs_scatter": float(ratio.max())}
    for name, e in err.items():
        bulk, top = BOUNDS[name]
        report[name] = (float(e[~near].max()), float(e[near].max()))
        assert e[~near].max() <= bulk, (name, report[name], L[np.argmax(e)], D[np.argmax(e)])
        assert e[near].max() <= top, (name, report[name])
    return report


def test_table_matches_quadrature_over_the_domain(table):
    check(table, 20_000, seed=0)


@pytest.mark.slow
def test_table_matches_quadrature_dense(table):
    for seed in (1, 2, 3):
        check(table, 40_000, seed=seed)


def test_public_api_mirrors_eta_and_breakage_q(table):
    rng = np.random.default_rng(7)
    lam = np.exp(rng.uniform(L_MIN, L_MAX, (5, 4)))
    D = rng.uniform(0, 3, (5, 4))
    assert table.eta(lam, D).shape == (5, 4)
    np.testing.assert_allclose(table.eta(lam, D), bm.eta(lam, D), rtol=1e-10)
    for o in (1, 2):
        t, r = table.eta(lam, D, order=o), bm.eta(lam, D, order=o)
        assert type(t) is type(r)
        np.testing.assert_allclose(t.value, r.value, rtol=1e-10)
        np.testing.assert_allclose(t.d_lam, r.d_lam, rtol=1e-9)
    q, qr = table.q(lam, D, order=1), bm.breakage_q(lam, D, order=1)
    np.testing.assert_allclose(q.value, qr.value, rtol=1e-8, atol=1e-14)
    assert np.isscalar(table.eta(0.5, 1.0)) or np.ndim(table.eta(0.5, 1.0)) == 0
    assert table.eta(0.5, 1.0) == pytest.approx(0.243866145791, rel=1e-11)
    assert table.eta(0.1, 1.65) == pytest.approx(0.125819695039, rel=1e-11)


def test_tables_eta_uses_the_table_and_breakmat_eta_the_quadrature(table):
    lam, D = np.array([1e-6, 0.3]), np.array([2.5, 0.7])
    np.testing.assert_array_equal(tables.eta(lam, D), table.eta(lam, D))
    np.testing.assert_array_equal(bm.eta(lam, D), eta_LD(np.log(lam), D, order=0)[0])
    d = tables.eta(lam, D, order=1)
    np.testing.assert_array_equal(d.d_D, table.eta(lam, D, order=1).d_D)


def test_table_is_cached(table):
    assert tables.eta_table() is table


@pytest.mark.parametrize("lam", [1e-9, 0.9995])
def test_outside_the_table_raises(table, lam):
    with pytest.raises(ValueError, match="lam_min"):
        table.eta(lam, 1.0)
    with pytest.raises(ValueError, match="lam_min"):
        tables.eta(lam, 1.0)
    bm.eta(lam, 1.0)  # the quadrature still works there


@pytest.mark.parametrize("bad", [(0.5, 3.1), (0.5, -0.1), (np.nan, 1.0)])
def test_bad_gradation_raises(table, bad):
    with pytest.raises(ValueError):
        table.q(*bad)

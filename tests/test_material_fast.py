"""The blocked, closed-form implementation of ShenLiu2019.update: independent of the blocking,
closed-form tangent equal to the dense composition, power-form path pieces equal to the Hermite
form, error reports with the indices of the whole call."""

import numpy as np
import pytest

import breakmat as bm
from breakmat.models.shen_liu_2019.elasticity import hertz_strain

P = bm.Parameters(E=100e9, nu=0.09, G_f=300.0, c_s=3.0, r_max=1e-3, e0=0.6)
# gradations whose paths harden, soften then harden (partial jump), crush to lam_floor, reach D = 3
GRADATIONS = [(0.1, 1.5), (0.15, 0.8), (0.05, 0.5), (0.5, 1.0), (0.3, 1.0)]


_MATERIALS = {}


def material(layout="axisymmetric", **kw):
    """A material sharing the paths of GRADATIONS, built once (they do not depend on the layout)."""
    if not _MATERIALS:
        _MATERIALS["base"] = bm.ShenLiu2019(P)
    mat = bm.ShenLiu2019(P, layout=layout, **kw)
    base = _MATERIALS["base"]
    for lam, D in GRADATIONS:
        base.path(lam, D)
    mat.paths, mat._path_index = base.paths, base._path_index
    return mat


def mixed_problem(n=60, seed=0, layout="axisymmetric"):
    rng = np.random.default_rng(seed)
    mat = material(layout)
    pick = rng.integers(0, len(GRADATIONS), n)
    lam = np.array([GRADATIONS[k][0] for k in pick])
    D = np.array([GRADATIONS[k][1] for k in pick])
    st = mat.initial_state((n,), lam, D)
    nc = mat.layout.ncomp
    ax = mat.layout.axial
    # a first step that breaks most points, then a mixed step from there
    eps1 = np.zeros((n, nc))
    eps1[:, ax] = -rng.uniform(0.0, 0.12, n)
    st1 = mat.update(eps1, st)[2]
    eps2 = eps1.copy()
    eps2[:, ax] -= rng.uniform(-0.01, 0.03, n)
    eps2[:, 3] = rng.uniform(-2e-3, 2e-3, n)
    eps2[rng.random(n) < 0.1, :3] = 1e-3  # a few in tension
    return mat, st1, eps2


@pytest.mark.parametrize("layout", ["axisymmetric", "3d"])
def test_result_does_not_depend_on_block_size(layout):
    mat, st, eps = mixed_problem(layout=layout)
    ref = mat.update(eps, st)
    assert 0 < np.count_nonzero(ref[2].t > st.t) < eps.shape[0]
    for bs in (1, 7, 64):
        mat.block_size = bs
        got = mat.update(eps, st)
        assert np.array_equal(got[0], ref[0]) and np.array_equal(got[1], ref[1])
        for name in ("Z", "t", "lam_min", "D", "saturated"):
            assert np.array_equal(getattr(got[2], name), getattr(ref[2], name)), name


def test_closed_form_tangent_equals_dense_composition_on_elastic_steps():
    """Elastic step: dsigma/deps = dsigma/dZ(Z) H'(eps) / eta_n, assembled densely here."""
    mat = bm.ShenLiu2019(P, layout="3d")
    rng = np.random.default_rng(1)
    st = mat.initial_state((50,), 0.1, 1.5)
    eps = rng.uniform(-2e-3, 2e-3, (50, 6))
    eps[:, :3] -= 4e-3
    eps[:3] = 0.0  # eps_v = 0: the series branch of beta
    s, C, new = mat.update(eps, st)
    assert np.all(new.t == 0)
    sz, Cz = mat.law.stress(new.Z, mat.layout)
    dH = hertz_strain(eps, mat.layout)[4]
    eta = bm.eta(0.1, 1.5)
    dense = np.einsum("pij,pjk->pik", Cz, dH) / eta
    scale = np.abs(dense).max(axis=(1, 2), keepdims=True)
    assert np.max(np.abs(C - dense) / scale) < 1e-12
    assert np.allclose(s, sz, rtol=1e-14)


def test_power_form_pieces_equal_hermite():
    mat = material()
    path = mat.paths[mat.path(0.15, 0.8)]
    rng = np.random.default_rng(2)
    t = np.concatenate([rng.uniform(0, path.t_end, 2000), path.t])
    pt = path.at(t)
    i = path.locate(t)
    u = t - path.t[i]
    for name in ("L", "D", "s", "eta", "Q"):
        c0, c1, c2, c3 = (c[i] for c in path.cubics[name])
        val = ((c3 * u + c2) * u + c1) * u + c0
        der = (3 * c3 * u + 2 * c2) * u + c1
        ref, dref = getattr(pt, name), getattr(pt, name + "_t")
        assert np.max(np.abs(val - ref)) <= 1e-13 * np.abs(ref).max(), name
        assert np.max(np.abs(der - dref)) <= 1e-11 * np.abs(dref).max(), name


def test_non_convergence_reports_every_failed_point():
    mat, st, eps = mixed_problem(n=40, seed=3)
    broke = np.flatnonzero(mat.update(eps, st)[2].t > st.t)
    tight = material(max_iter=1, block_size=6)
    with pytest.raises(bm.BreakageError) as info:
        tight.update(eps, st)
    flat = info.value.indices[:, 0]
    assert flat.size and np.all(np.diff(flat) > 0) and set(flat) <= set(broke)
    assert len(set(flat // 6)) > 1  # several blocks failed; all are reported


def test_empty_point_sets():
    """No points is a valid (empty) state and update, not an error from numpy."""
    mat = bm.ShenLiu2019(
        bm.Parameters(E=94.79e9, nu=0.09, G_f=77.91, c_s=3.0, r_max=0.85e-3, e0=0.8)
    )
    for shape in ((0,), (2, 0)):
        state = mat.initial_state(shape, 0.25, 1.0)
        stress, tangent, new = mat.update(np.zeros(shape + (4,)), state)
        assert stress.shape == shape + (4,) and tangent.shape == shape + (4, 4)
        assert new.t.shape == shape


def test_breaking_points_land_on_the_yield_surface():
    """y = Theta_1 r_max Q ((1+e) p)^(5/3) / (c G_f) - 1 from the returned stress and void ratio
    and the path's Hermite form (``path.at``, not the power form the walk uses): 0 to 1e-12 where
    the gradation moved (a loose stop of the root left 2.6e-7), <= 0 where it did not."""
    from breakmat.tensor import invariants

    mat, st, eps = mixed_problem(n=2000, seed=1)
    stress, _, new = mat.update(eps, st)
    p, _ = invariants(stress)
    e = mat.void_ratio(new.strain)
    y = np.full(p.shape, -1.0)
    for pid in np.unique(new.path_id):
        m = (new.path_id == pid) & (p > 0)
        Q = mat.paths[pid].at(new.t[m]).Q
        scale = mat.params.c * mat.params.G_f
        y[m] = mat.theta_1 * mat.params.r_max * Q * ((1 + e[m]) * p[m]) ** (5 / 3) / scale - 1
    broke = (new.t > st.t) & ~new.saturated
    assert broke.sum() > 300
    assert np.max(np.abs(y[broke])) < 1e-12
    assert np.max(y[~broke & ~new.saturated]) < 1e-12


def test_first_below_equals_the_first_node_at_or_below_the_bound():
    """PathRoots.first_below (exponential search over the range-minimum table) against its
    definition: the first node k >= first with Q_k <= q (N if none), on real paths and on bounds
    below, between and above the path's Q, with starts beyond the table and nan bounds."""
    from breakmat.models.shen_liu_2019.path_roots import PathRoots

    rng = np.random.default_rng(7)
    mat = material()
    for path in mat.paths:
        roots = PathRoots(path)
        Q, N = path.Q, path.Q.size
        m = 2000
        first = rng.integers(0, N + 3, m)
        q = rng.uniform(Q.min() - 0.1 * np.ptp(Q), Q.max() + 0.1 * np.ptp(Q), m)
        q[:20] = np.nan
        q[20:40] = np.inf
        q[40:60] = -np.inf
        want = np.full(m, N)
        for k in range(m):
            hit = np.flatnonzero(Q[first[k] :] <= q[k])
            if hit.size:
                want[k] = first[k] + hit[0]
        assert np.array_equal(roots.first_below(first, q), want)


def test_grid_locate_equals_binary_search():
    """PathRoots.locate (grid cell, then node by node) equals BreakagePath.locate on every
    path: random coordinates, the nodes themselves, their neighbouring floats, the ends, nan."""
    from breakmat.models.shen_liu_2019.path_roots import PathRoots
    from breakmat.models.shen_liu_2019.yield_roots import clip_to_path

    rng = np.random.default_rng(8)
    mat = material()
    for path in mat.paths:
        t = path.t
        x = np.concatenate(
            [
                rng.uniform(t[0], t[-1], 5000),
                t,
                np.nextafter(t, np.inf),
                np.nextafter(t, -np.inf),
                rng.uniform(-1.0, t[-1] + 1.0, 500),
                [np.nan],
            ]
        )
        tc = clip_to_path(path, x)
        assert np.array_equal(PathRoots(path).locate(tc), path.locate(tc))

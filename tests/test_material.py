"""The ShenLiu2019 material point: closed forms, consistent tangent on every branch, contract."""

import dataclasses

import numpy as np
import pytest

import breakmat as bm
from breakmat.models.shen_liu_2019.elasticity import hertz_h

P = bm.Parameters(E=100e9, nu=0.09, G_f=300.0, c_s=3.0, r_max=1e-3, e0=0.6)


def iso(ev, gamma=0.0):
    return np.array([-ev / 3, -ev / 3, -ev / 3, gamma])


def fd_tangent(mat, eps, state, h=1e-8):
    n = eps.shape[-1]
    C = np.zeros((n, n))
    for j in range(n):
        ep, em = eps.copy(), eps.copy()
        ep[j] += h
        em[j] -= h
        C[:, j] = (mat.update(ep, state)[0] - mat.update(em, state)[0]) / (2 * h)
    return C


def check_tangent(mat, eps, state, rtol=1e-6):
    _, C, _ = mat.update(eps, state)
    Cn = fd_tangent(mat, eps, state, h=1e-8 * max(1.0, np.abs(eps).max() * 10))
    err = np.abs(C - Cn).max() / np.abs(C).max()
    assert err < rtol, err
    return C


def test_elastic_isotropic_closed_form():
    """Below breakage h(eps_v) = (5/2) Theta_0 eta (p^(2/3) - p0^(2/3)), exact in one step."""
    mat = bm.ShenLiu2019(P)
    st = mat.initial_state((), 0.1, 1.5, seating="isotropic")
    ev = 2e-3
    s, _, new = mat.update(iso(ev), st)
    p = -s[:3].mean()
    th0 = mat.theta_0
    eta = bm.eta(0.1, 1.5)
    assert hertz_h(ev)[0] == pytest.approx(
        2.5 * th0 * eta * (p ** (2 / 3) - P.p0 ** (2 / 3)), rel=1e-12
    )
    assert np.allclose(s[:3], -p) and s[3] == 0
    assert new.t == 0 and new.D == 1.5


def test_k0_ratio_exact_in_oedometer():
    mat = bm.ShenLiu2019(P)
    st = mat.initial_state((), 0.1, 1.5, seating="k0")
    for ez in (1e-4, 1e-2, 4e-2, 8e-2):  # elastic and breaking
        s, _, _ = mat.update(np.array([0, -ez, 0, 0.0]), st)
        assert s[0] / s[1] == pytest.approx(P.k0, rel=1e-12)
        assert s[2] / s[1] == pytest.approx(P.k0, rel=1e-12)


@pytest.fixture(scope="module")
def loaded():
    """A state that has broken: isotropic strain steps to eps_v = 0.06."""
    mat = bm.ShenLiu2019(P)
    st = mat.initial_state((), 0.1, 1.5, seating="isotropic")
    for ev in np.linspace(0.005, 0.06, 12):
        _, _, st = mat.update(iso(ev), st)
    assert st.t > 0
    return mat, st


def test_tangent_elastic():
    mat = bm.ShenLiu2019(P)
    st = mat.initial_state((), 0.1, 1.5)
    eps = np.array([-1e-3, -3e-3, -1.2e-3, 4e-4])
    C = check_tangent(mat, eps, st)
    assert not np.allclose(C, C.T)  # the nonlinear law is not symmetric in general


def test_tangent_breaking(loaded):
    mat, st = loaded
    eps = iso(0.065, 1e-3) + np.array([1e-4, -2e-4, 0, 0])
    _, _, new = mat.update(eps, st)
    assert new.t > st.t and not new.saturated
    check_tangent(mat, eps, st)


def test_tangent_unloading(loaded):
    mat, st = loaded
    eps = iso(0.055, 5e-4)
    _, _, new = mat.update(eps, st)
    assert new.t == st.t
    check_tangent(mat, eps, st)


def test_unloading_is_stiffer_after_breakage(loaded):
    mat, st = loaded
    fresh = bm.ShenLiu2019(P).initial_state((), 0.1, 1.5, seating="isotropic")
    _, C_fresh, _ = mat.update(iso(0.0), fresh)
    # compare the bulk tangent at equal mean stress: broken (lower eta) is stiffer
    p_b = -mat.stress(st)[:3].mean()
    K_b = mat.output_fields(st)["K"]
    K_f = bm.bulk_modulus(P, p_b, 0.1, 1.5, float(mat.void_ratio(st.strain)))
    assert K_b > 1.2 * K_f


def test_tangent_jump():
    """A softening start crushes in one jump to the path end (lam_floor): saturated branch."""
    mat = bm.ShenLiu2019(P)
    st = mat.initial_state((), 0.05, 0.5, seating="isotropic")
    sf = bm.breakage_stress(P, 0.05, 0.5, P.e0)
    # find a strain just above first breakage
    ev = 1e-3
    while -mat.update(iso(ev), st)[0][:3].mean() < 1.05 * sf:
        ev *= 1.2
    _, _, new = mat.update(iso(ev), st)
    assert new.saturated and new.lam_min == pytest.approx(1e-8, rel=1e-6)
    check_tangent(mat, iso(ev, 1e-4), st)
    # afterwards: saturated, elastic
    check_tangent(mat, iso(1.2 * ev, 1e-4), new)
    assert mat.update(iso(1.5 * ev), new)[2].t == new.t


def test_tangent_partial_jump_and_hardening():
    """A start whose path first softens then hardens: the jump lands on a hardening stretch."""
    lam, D = 0.15, 0.8
    path = bm.breakage_path(lam, D)
    assert path.Q_t[0] > 0 and np.any(path.Q_t < 0)
    mat = bm.ShenLiu2019(P)
    st = mat.initial_state((), lam, D, seating="isotropic")
    sf = bm.breakage_stress(P, lam, D, P.e0)
    ev = 1e-3
    while -mat.update(iso(ev), st)[0][:3].mean() < 1.02 * sf:
        ev *= 1.1
    _, _, new = mat.update(iso(ev), st)
    pt = mat.paths[int(new.path_id)].at(new.t)
    assert new.t > 0 and not new.saturated and pt.Q_t < 0
    check_tangent(mat, iso(ev, 1e-4), st)


def test_saturation_at_D3():
    mat = bm.ShenLiu2019(P)
    st = mat.initial_state((), 0.5, 1.0, seating="isotropic")
    _, _, new = mat.update(iso(0.2), st)
    assert new.saturated and new.D == pytest.approx(3.0, abs=1e-12)
    check_tangent(mat, iso(0.2, 1e-4), st)


def test_tension_gives_zero_stress_and_regular_tangent():
    mat = bm.ShenLiu2019(P)
    st = mat.initial_state((), 0.1, 1.5, seating="isotropic")
    s, C, _ = mat.update(np.array([1e-3, 1e-3, 1e-3, 0.0]), st)
    assert np.all(s == 0)
    assert np.all(np.isfinite(C)) and np.linalg.cond(C) < 1e3


def test_3d_layout_matches_axisymmetric():
    m4 = bm.ShenLiu2019(P, layout="axisymmetric")
    m6 = bm.ShenLiu2019(P, layout="3d")
    s4, C4, _ = m4.update(np.array([-1e-3, -4e-2, -2e-3, 1e-3]), m4.initial_state((), 0.1, 1.5))
    # map axisym [rr, zz, tt, rz] to 3-D [xx=rr, yy=tt, zz=zz, yz=0, xz=rz, xy=0]
    e6 = np.array([-1e-3, -2e-3, -4e-2, 0, 1e-3, 0])
    st6 = m6.initial_state((), 0.1, 1.5)
    s6, C6, _ = m6.update(e6, st6)
    assert np.allclose(s6[[0, 2, 1, 4]], s4, rtol=1e-12, atol=1e-6)
    check_tangent(m6, e6, st6)


def test_vectorised_equals_pointwise_and_no_mutation():
    mat = bm.ShenLiu2019(P)
    lam = np.array([[0.1, 0.05], [0.3, 0.1]])
    D = np.array([[1.5, 0.5], [1.0, 2.0]])
    st = mat.initial_state((2, 2), lam, D)
    rng = np.random.default_rng(3)
    eps = np.zeros((2, 2, 4))
    eps[..., 1] = -rng.uniform(0.01, 0.08, (2, 2))
    eps[..., 3] = rng.uniform(-1e-3, 1e-3, (2, 2))
    before = {f.name: np.copy(getattr(st, f.name)) for f in dataclasses.fields(st)}
    eps_copy = eps.copy()
    s, C, new = mat.update(eps, st)
    for f in dataclasses.fields(st):
        assert np.array_equal(getattr(st, f.name), before[f.name])
    assert np.array_equal(eps, eps_copy)
    for idx in np.ndindex(2, 2):
        s1, C1, n1 = mat.update(eps[idx], st[idx])
        assert np.allclose(s1, s[idx], rtol=1e-13, atol=0)
        assert np.allclose(C1, C[idx], rtol=1e-12, atol=0)
        assert n1.D == new.D[idx]
    with pytest.raises(dataclasses.FrozenInstanceError):
        new.D = 0.0


def test_gamma_never_moves_backwards():
    mat = bm.ShenLiu2019(P)
    st = mat.initial_state((), 0.1, 1.5)
    hist = []
    for ez in np.concatenate([np.linspace(0, 0.06, 15), np.linspace(0.06, 0.01, 8), [0.07]]):
        _, _, st = mat.update(np.array([0, -ez, 0, 0.0]), st)
        hist.append((st.t, st.lam_min, st.D))
    t, lam, D = np.array(hist).T
    assert np.all(np.diff(t) >= 0) and np.all(np.diff(lam) <= 0) and np.all(np.diff(D) >= 0)


def test_breakage_error_for_impossible_strain():
    mat = bm.ShenLiu2019(P)
    st = mat.initial_state((3,), 0.1, 1.5)
    eps = np.zeros((3, 4))
    eps[1, 1] = -1.0
    with pytest.raises(bm.BreakageError) as info:
        mat.update(eps, st)
    assert info.value.indices.tolist() == [[1]]
    with pytest.raises(ValueError, match="strain"):
        mat.update(np.full((3, 4), np.nan), st)
    with pytest.raises(ValueError, match="strain"):
        mat.update(np.zeros((2, 4)), st)


def test_vectorised_onsets_of_one_gradation():
    """Points of one gradation whose onsets converge in different iteration counts."""
    mat = bm.ShenLiu2019(P)
    st = mat.initial_state((6,), 0.1, 1.5)
    eps = np.zeros((6, 4))
    eps[:, 1] = -np.linspace(0.005, 0.09, 6)  # elastic and breaking points mixed
    s, C, new = mat.update(eps, st)
    assert 0 < np.count_nonzero(new.t > 0) < 6
    for i in range(6):
        s1, C1, n1 = mat.update(eps[i], st[i])
        assert np.allclose(s1, s[i], rtol=1e-12, atol=0)
        assert np.allclose(C1, C[i], rtol=1e-10, atol=0)
        assert n1.t == pytest.approx(float(new.t[i]), rel=1e-12, abs=1e-15)

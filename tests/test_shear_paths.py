"""Driver shear paths (triaxial, constant p, undrained) against the cone's closed forms."""

import numpy as np
import pytest

import breakmat as bm
from breakmat import driver

P = bm.Parameters(E=100e9, nu=0.09, G_f=300.0, c_s=3.0, r_max=1e-3, e0=0.6)


def consolidated(mat, p):
    st = mat.initial_state((), 0.1, 1.5, seating="isotropic")
    return driver.isotropic(mat, st, p_max=p, n_steps=20)[1]


@pytest.mark.parametrize("phi", [25.0, 36.87, 45.0])
def test_drained_triaxial_fails_on_the_cone(phi):
    """q/p -> M and sigma_v -> sigma_c (3 + 2M)/(3 - M) at constant cell pressure."""
    mat = bm.ShenLiu2019(P.replace(friction_angle=phi))
    M, sc = mat.params.M, 5e6
    T, _ = driver.triaxial(mat, consolidated(mat, sc), eps_a=[0.05], n_steps=50)
    np.testing.assert_allclose(T["sigma_h"], sc, rtol=1e-9)
    assert T["q"][-1] / T["p"][-1] == pytest.approx(M, rel=1e-9)
    assert T["sigma_v"][-1] == pytest.approx(sc * (3 + 2 * M) / (3 - M), rel=1e-9)
    assert np.all(T["q"] <= M * T["p"] * (1 + 1e-9))


def test_constant_p_holds_p_and_reaches_M_in_compression_and_extension():
    mat = bm.ShenLiu2019(P)
    T, _ = driver.constant_p(mat, consolidated(mat, 5e6), eps_s=[0.03, -0.03], n_steps=40)
    np.testing.assert_allclose(T["p"], 5e6, rtol=1e-9)
    k = 40  # the end of the compression leg
    assert T["q"][k] / 5e6 == pytest.approx(mat.params.M, rel=1e-9)
    assert T["sigma_v"][k] > T["sigma_h"][k] and T["sigma_v"][-1] < T["sigma_h"][-1]
    assert T["q"][-1] / 5e6 == pytest.approx(mat.params.M, rel=1e-9)


def test_undrained_holds_the_volume():
    mat = bm.ShenLiu2019(P)
    st = consolidated(mat, 5e6)
    T, end = driver.undrained(mat, st, eps_a=[0.03, 0.0, 0.03], n_steps=20)
    ev0 = -st.strain[:3].sum()
    np.testing.assert_allclose(T["eps_v"], ev0, rtol=0, atol=1e-15)
    assert T["q"].max() / T["p"][np.argmax(T["q"])] == pytest.approx(mat.params.M, rel=1e-9)


def test_energy_driver_breaks_in_shear_where_the_p_driver_does_not():
    """At constant p = 0.8 x the isotropic onset the "p" driver never breaks; p_Psi rises
    with the stress ratio to (f(rho_M))^(3/5) p = 1.54 p, and the "energy" driver breaks."""
    mats = {d: bm.ShenLiu2019(P.replace(breakage_driver=d)) for d in ("p", "energy")}
    st = mats["p"].initial_state((), 0.1, 1.5, seating="isotropic")
    iso, _ = driver.isotropic(mats["p"], st, p_max=100e6, n_steps=400)
    p_on = iso["p"][np.flatnonzero(np.diff(iso["D"]) > 0)[0]]
    D = {}
    for d, mat in mats.items():
        T, _ = driver.constant_p(mat, consolidated(mat, 0.8 * p_on), eps_s=[0.03], n_steps=60)
        D[d] = T["D"]
    assert np.all(D["p"] == D["p"][0])
    assert D["energy"][-1] > D["energy"][0] + 0.05
    assert np.all(np.diff(D["energy"]) >= 0)


def test_bad_shear_targets_name_the_field():
    mat = bm.ShenLiu2019(P)
    st = consolidated(mat, 1e6)
    with pytest.raises(ValueError, match="eps_a"):
        driver.triaxial(mat, st, eps_a=[1.5])
    with pytest.raises(ValueError, match="sigma_c"):
        driver.triaxial(mat, st, eps_a=[0.01], sigma_c=-1.0)
    with pytest.raises(ValueError, match="eps_s"):
        driver.constant_p(mat, st, eps_s=[np.nan])
    with pytest.raises(ValueError, match="basis"):
        driver.mixed(mat, st, "eeee", np.zeros((1, 4)), basis=2 * np.eye(4))

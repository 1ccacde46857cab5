"""The energy audit of THEORY 8, measured from the work actually done.

The balance W_H = Delta U + Phi_b + Phi_s is computed from the driver's columns: the Hertz work
W_H = sum (sigma_n + sigma_{n+1})/2 . Delta H (trapezoidal in the stress, from the stresses and
strains of the converged steps), the stored energy U = eta Psi(Z) at every state, the released
energy Phi_b and the shear dissipation Phi_s of the updates. Its residual (relative to the total
|W_H| of the path) must fall with the step count at the rate of the step rule (second order).
The surface energy is compared with Phi_b against closed forms: c/2 where the yield is driven
by the stored energy (the "energy" driver, or p on the isotropic axis), and (c/2)(1 + 16b/9) on
the oedometric ray with the "p" driver (Psi there is 1 + 16b/9 times Theta_0 p^(5/3)).
"""

import numpy as np
import pytest

import breakmat as bm
from breakmat import driver

P = bm.Parameters(E=100e9, nu=0.09, G_f=300.0, c_s=3.0, r_max=1e-3, e0=0.6)
MODES = [(r, d) for r in ("paper", "energy") for d in ("p", "energy")]


def residual(T):
    """max |W_H - Delta U - Phi_b - Phi_s| over the path / total |W_H| of the path."""
    r = T["work_H"] - (T["stored"] - T["stored"][0]) - T["released"] - T["dissipated_shear"]
    return float(np.abs(r).max() / np.abs(np.diff(T["work_H"])).sum())


def run(mat, name, n):
    iso = mat.initial_state((), 0.1, 1.5, seating="isotropic")
    if name == "isotropic":
        return driver.isotropic(mat, iso, p_max=[300e6, 1e6], n_steps=n)[0]
    if name == "oedometer":
        return driver.oedometer(
            mat, mat.initial_state((), 0.1, 1.5), sigma_v=[400e6, 1e6], n_steps=n
        )[0]
    if name == "cyclic_oedometer":
        k0 = mat.initial_state((), 0.1, 1.5)
        return driver.oedometer(mat, k0, sigma_v=[100e6, 10e6, 200e6, 10e6, 400e6], n_steps=n // 4)[
            0
        ]
    _, c = driver.isotropic(mat, iso, p_max=40e6, n_steps=40)
    if name == "triaxial":
        return driver.triaxial(mat, c, eps_a=[0.03], n_steps=n)[0]
    if name == "constant_p":
        return driver.constant_p(mat, c, eps_s=[0.03], n_steps=n)[0]
    if name == "undrained":
        return driver.undrained(mat, c, eps_a=[0.03], n_steps=n)[0]
    if name == "cyclic_triaxial":
        return driver.triaxial(mat, c, eps_a=[0.02, 0.01, 0.03, 0.015, 0.04], n_steps=n // 4)[0]
    raise AssertionError(name)


MONOTONE = ("isotropic", "oedometer", "triaxial", "constant_p", "undrained")
CYCLIC = ("cyclic_oedometer", "cyclic_triaxial")


@pytest.mark.parametrize("rule, drv", MODES)
@pytest.mark.parametrize("name", MONOTONE + CYCLIC)
def test_balance_closes_at_the_rate_of_the_step_rule(rule, drv, name):
    mat = bm.ShenLiu2019(P.replace(yield_rule=rule, breakage_driver=drv))
    T40, T80 = run(mat, name, 40), run(mat, name, 80)
    r40, r80 = residual(T40), residual(T80)
    assert r80 < 5e-3, (r40, r80)
    # second order on monotone paths (4x per halving measured: 3.6-4.6); cyclic paths with
    # reversals inside a step converge more slowly at these step counts (1.5-6x measured)
    assert r80 < (0.35 if name in MONOTONE else 0.75) * r40, (r40, r80)
    # every dissipative term moves one way, step by step
    for col in ("released", "dissipated_shear", "surface"):
        d = np.diff(T80[col])
        assert np.all(d >= -1e-9 * np.abs(T80[col]).max()), col
    # the shear paths slide on the cone, the breakage paths break
    if name in ("triaxial", "constant_p", "undrained", "cyclic_triaxial"):
        assert T80["dissipated_shear"][-1] > 1e-3 * np.abs(np.diff(T80["work_H"])).sum()
    if name in ("isotropic", "oedometer", "cyclic_oedometer"):
        assert T80["released"][-1] > 0.1 * T80["work_H"].max()


@pytest.mark.parametrize("rule", ["paper", "energy"])
@pytest.mark.parametrize("name", ["isotropic", "oedometer", "triaxial"])
def test_surface_energy_equals_c_over_2_times_the_released_with_the_energy_driver(rule, name):
    """With p_Psi driving the yield, Phi_b = (c/2) x surface: equal in 'energy', half in
    'paper' (THEORY 8)."""
    mat = bm.ShenLiu2019(P.replace(yield_rule=rule, breakage_driver="energy"))
    T = run(mat, name, 80)
    ratio = T["released"][-1] / T["surface"][-1]
    assert ratio == pytest.approx(P.replace(yield_rule=rule).c / 2, rel=2e-2)


@pytest.mark.parametrize("rule", ["paper", "energy"])
def test_p_driver_on_the_oedometric_ray_releases_1_plus_16b_over_9_times_more(rule):
    mat = bm.ShenLiu2019(P.replace(yield_rule=rule))
    T = run(mat, "oedometer", 80)
    b = mat.law.b
    expect = P.replace(yield_rule=rule).c / 2 * (1 + 16 * b / 9)
    assert T["released"][-1] / T["surface"][-1] == pytest.approx(expect, rel=2e-2)
    # and on the isotropic axis the two drivers are one
    Ti = run(mat, "isotropic", 80)
    assert Ti["released"][-1] / Ti["surface"][-1] == pytest.approx(
        expect / (1 + 16 * b / 9), rel=2e-2
    )


def test_stored_energy_is_eta_psi_and_the_paper_form_on_the_isotropic_axis():
    """U = eta Psi(Z); on the isotropic axis Psi = Theta_0 p^(5/3) (independent closed form)."""
    mat = bm.ShenLiu2019(P)
    st = mat.initial_state((), 0.1, 1.5, seating="isotropic")
    T, end = driver.isotropic(mat, st, p_max=[300e6], n_steps=40)
    p = T["p"]
    np.testing.assert_allclose(T["stored"], mat.theta_0 * T["eta"] * p ** (5 / 3), rtol=1e-10)

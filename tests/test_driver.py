"""Material-point driver: paths, mixed control, step cutting, the results table."""

import csv

import numpy as np
import pytest

import breakmat as bm
from breakmat import driver

P = bm.Parameters(E=100e9, nu=0.09, G_f=300.0, c_s=3.0, r_max=1e-3, e0=0.6)


@pytest.fixture
def mat():
    return bm.ShenLiu2019(P)


def test_isotropic_reaches_targets_and_stays_isotropic(mat):
    st = mat.initial_state((), 0.1, 1.5, seating="isotropic")
    T, _ = driver.isotropic(mat, st, [200e6], n_steps=20)
    assert T["p"][-1] == pytest.approx(200e6, rel=1e-9)
    assert np.max(T["q"]) < 1e-6 * T["p"][-1]
    assert T.n_rows == 21 and T["D"][-1] > 1.5


def test_k0_path_ratio_and_oedometer_equivalence(mat):
    """Oedometric straining from K0 seating gives sigma_h = K0 sigma_v, so the K0 stress path and
    the zero-lateral-strain oedometer agree."""
    Ta, _ = driver.k0_path(mat, mat.initial_state((), 0.1, 1.5), [300e6], n_steps=25)
    Tb, _ = driver.oedometer(mat, mat.initial_state((), 0.1, 1.5), sigma_v=[300e6], n_steps=25)
    assert np.allclose(Ta["sigma_h"], P.k0 * Ta["sigma_v"], rtol=1e-9)
    assert np.allclose(Ta["eps_v"], Tb["eps_v"], rtol=1e-7, atol=1e-12)
    assert np.allclose(Ta["D"], Tb["D"], rtol=1e-9)


def test_oedometer_strain_control_matches_stress_control(mat):
    """Replaying the axial strains of a stress-controlled run in strain control gives its stresses."""
    Ts, _ = driver.oedometer(mat, mat.initial_state((), 0.1, 1.5), sigma_v=[250e6], n_steps=30)
    vals = np.zeros((Ts.n_rows - 1, 4))
    vals[:, 1] = -Ts["eps_v"][1:]
    Te, _ = driver.mixed(mat, mat.initial_state((), 0.1, 1.5), "eeee", vals)
    assert np.allclose(Te["sigma_v"], Ts["sigma_v"], rtol=1e-8)
    assert np.allclose(Te["D"], Ts["D"], rtol=1e-10)


def test_unload_reload_keeps_gradation(mat):
    T, _ = driver.oedometer(
        mat, mat.initial_state((), 0.1, 1.5), sigma_v=[300e6, 1e6, 300e6], n_steps=15
    )
    peak = 15
    assert np.all(np.diff(T["D"][peak:]) == 0)
    # unloading stiffer than the virgin loading at the same stress
    i_load = np.argmin(np.abs(T["sigma_v"][:peak] - 100e6))
    i_un = peak + np.argmin(np.abs(T["sigma_v"][peak : 2 * peak] - 100e6))
    assert T["K_tan"][i_un] > T["K_tan"][i_load]


def test_mixed_control_generic(mat):
    """Prescribe sigma_rr = sigma_tt and the shear strain; solve for the lateral strains."""
    st = mat.initial_state((), 0.1, 1.5)
    vals = np.zeros((10, 4))
    vals[:, 0] = vals[:, 2] = -np.linspace(1e5, 2e6, 10)  # lateral stresses, Pa
    vals[:, 1] = -np.linspace(1e-4, 3e-3, 10)  # axial strain
    vals[:, 3] = np.linspace(0, 1e-4, 10)  # shear strain
    T, final = driver.mixed(mat, st, "sese", vals)
    s = mat.stress(final)
    assert s[0] == pytest.approx(-2e6, rel=1e-9) and s[2] == pytest.approx(-2e6, rel=1e-9)
    assert final.strain[1] == pytest.approx(-3e-3) and final.strain[3] == pytest.approx(1e-4)


class Flaky:
    """A linear material that refuses strain increments above a limit (to test cutting)."""

    def __init__(self, limit):
        self.inner = bm.ShenLiu2019(P)
        self.layout = self.inner.layout
        self.params = P
        self.limit = limit
        self.calls = 0

    def __getattr__(self, name):  # everything else from the real material
        return getattr(self.inner, name)

    def update(self, eps, st):
        self.calls += 1
        if np.max(np.abs(eps - st.strain)) > self.limit:
            raise bm.BreakageError("increment too large")
        return self.inner.update(eps, st)


def test_unconfined_compression_carries_nothing_and_a_cell_pressure_reaches_the_cone(mat):
    """Uniaxial stress (sigma_rr = sigma_tt = 0, axial strain prescribed): q = 3p exceeds the
    cone q <= M p (M < 3 for every admissible friction angle), so the cohesionless material
    carries no axial stress (THEORY 6). With a constant cell pressure s_c the axial stress
    rises to the closed form of the cone, sigma_v = s_c (3 + 2M)/(3 - M), and stays there;
    the side stresses are met to 1e-9."""
    state = mat.initial_state((), 0.1, 1.5)
    ez = np.linspace(0.0, -0.02, 21)[1:]
    vals = np.zeros((ez.size, 4))
    vals[:, 1] = ez
    t, _ = driver.mixed(mat, state, "sese", vals)
    assert np.all(np.abs(t["sigma_v"][1:]) <= 1e-9 * mat.params.p0)
    sc = 1e5
    vals[:, 0] = vals[:, 2] = -sc
    state = mat.initial_state((), 0.1, 1.5, seating="isotropic")
    t, _ = driver.mixed(mat, state, "sese", vals)
    np.testing.assert_allclose(t["sigma_h"][1:], sc, rtol=1e-9)
    M = mat.params.M
    peak = sc * (3 + 2 * M) / (3 - M)
    assert np.all(t["sigma_v"] <= peak * (1 + 1e-9))
    np.testing.assert_allclose(t["sigma_v"][-5:], peak, rtol=1e-9)
    np.testing.assert_allclose(t["q"][-5:] / t["p"][-5:], M, rtol=1e-9)


def test_step_cutting_succeeds_and_fails_clearly():
    m = Flaky(limit=2e-3)
    st = m.initial_state((), 0.1, 1.5)
    T, final = driver.oedometer(m, st, eps_v=[6e-3], n_steps=1)
    assert final.strain[1] == pytest.approx(-6e-3)
    assert T.n_rows > 2  # the cut substeps are recorded
    m = Flaky(limit=1e-12)
    with pytest.raises(driver.DriverError, match="step 1 failed after 3 cuts"):
        driver.oedometer(m, m.initial_state((), 0.1, 1.5), eps_v=[6e-3], n_steps=1, max_cuts=3)


def test_csv_has_units_and_rows(tmp_path, mat):
    T, _ = driver.oedometer(mat, mat.initial_state((), 0.1, 1.5), sigma_v=[50e6], n_steps=5)
    path = tmp_path / "t.csv"
    T.to_csv(path)
    with open(path) as f:
        stamp = f.readline()
        rows = list(csv.reader(f))
    assert stamp.startswith("# breakmat ") and ", git " in stamp and ", command: " in stamp
    assert rows[0][:4] == ["step [-]", "eps_v [-]", "eps_s [-]", "p [Pa]"]
    assert len(rows) == T.n_rows + 1
    assert float(rows[-1][rows[0].index("sigma_v [Pa]")]) == pytest.approx(50e6, rel=1e-8)
    assert not list(tmp_path.glob("*.tmp"))


@pytest.mark.parametrize(
    "call, field",
    [
        (lambda m, s: driver.isotropic(m, s, [-1e6]), "p_max"),
        (lambda m, s: driver.oedometer(m, s, sigma_v=[np.nan]), "sigma_v"),
        (lambda m, s: driver.oedometer(m, s), "exactly one"),
        (lambda m, s: driver.oedometer(m, s, sigma_v=[1e6], n_steps=0), "n_steps"),
        (lambda m, s: driver.k0_path(m, s, [1e6], k0=1.5), "k0"),
        (lambda m, s: driver.mixed(m, s, "sesx", np.zeros((1, 4))), "control"),
        (lambda m, s: driver.mixed(m, s, "esse", np.zeros((1, 3))), "values"),
    ],
)
def test_bad_driver_input(mat, call, field):
    with pytest.raises(ValueError, match=field):
        call(mat, mat.initial_state((), 0.1, 1.5))

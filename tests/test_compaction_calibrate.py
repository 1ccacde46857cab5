"""Calibration of the coupling angle (THEORY 10): fit_compaction recovers omega (and G_f) from a
compression curve made by the strain-driven point (the driver, independent of the reference the
fit uses), and refuses curves it cannot fit."""

import re

import numpy as np
import pytest

import breakmat as bm
from breakmat import driver
from breakmat.models.shen_liu_2019.calibrate import fit_compaction, material_toml

SLAG = dict(E=94.79e9, nu=0.09, G_f=77.91, c_s=3.0, r_max=0.85e-3, e0=0.8, k0=0.4, p0=1e3)
GRAD = (0.25, 1.0)


@pytest.fixture(scope="module")
def measured():
    """A curve from the driver (100 loading steps to 690 MPa, 20 unloading) at omega = 60:
    every 5th loading point, then the unloading points (which the fit must leave out)."""
    P = bm.Parameters(**SLAG, coupling_angle=60.0)
    mat = bm.ShenLiu2019(P)
    st = mat.initial_state((), *GRAD)
    T, st = driver.oedometer(mat, st, sigma_v=[690e6], n_steps=100)
    U, _ = driver.oedometer(mat, st, sigma_v=[1e6], n_steps=20)
    s = np.r_[T["sigma_v"][5::5], U["sigma_v"][1::4]]
    e = np.r_[T["e"][5::5], U["e"][1::4]]
    return P, s, e


def test_fit_recovers_the_coupling_angle(measured):
    P, s, e = measured
    fit = fit_compaction(P.replace(coupling_angle=0.0), *GRAD, s, e)
    assert fit.coupling_angle == pytest.approx(60.0, abs=0.01)
    assert fit.G_f == P.G_f and fit.n_points == 20 and fit.rms < 1e-5
    assert fit.sigma_knee == pytest.approx(30e6, rel=1e-3)


def test_fit_recovers_the_coupling_angle_and_the_fracture_energy(measured):
    P, s, e = measured
    fit = fit_compaction(P.replace(coupling_angle=0.0, G_f=50.0), *GRAD, s, e, fit_G_f=True)
    assert fit.coupling_angle == pytest.approx(60.0, abs=0.02)
    assert fit.G_f == pytest.approx(77.91, rel=1e-3)
    assert fit.rms < 1e-5
    toml = material_toml_of(P.replace(coupling_angle=fit.coupling_angle, G_f=fit.G_f))
    assert re.search(r"coupling_angle = (59\.99|60\.00)\d*   # degrees", toml)


def material_toml_of(P):
    from breakmat.models.shen_liu_2019.calibrate import Calibration

    return material_toml(Calibration(P, *GRAD, 1.0, 0.8, 1.0, 0.8, 0, None))


def test_fit_refuses_curves_it_cannot_fit(measured):
    P, s, e = measured
    base = P.replace(coupling_angle=0.0)
    with pytest.raises(ValueError, match=r"3 point\(s\) on its loading branch; at least 5"):
        fit_compaction(base, *GRAD, s[:3], e[:3])
    below = s < 28e6  # only the elastic branch: nothing past the knee
    with pytest.raises(ValueError, match=r"0 point\(s\) past the knee at sigma_v = 30 MPa"):
        fit_compaction(base, *GRAD, s[below], e[below])
    # the paper's model (omega = 0) has no knee to fit G_f on
    mat = bm.ShenLiu2019(base)
    T, _ = driver.oedometer(mat, mat.initial_state((), *GRAD), sigma_v=[690e6], n_steps=40)
    with pytest.raises(ValueError, match="no knee"):
        fit_compaction(base, *GRAD, T["sigma_v"][1:], T["e"][1:], fit_G_f=True)
    with pytest.raises(ValueError, match="same length"):
        fit_compaction(base, *GRAD, s, e[:-1])
    with pytest.raises(ValueError, match="sigma_v must be > 0"):
        fit_compaction(base, *GRAD, -s, e)
    with pytest.raises(ValueError, match="e must be finite"):
        fit_compaction(base, *GRAD, s, np.where(s > 1e8, np.nan, e))

"""The stress-controlled reference with compaction (breakmat.models.shen_liu_2019.reference_compaction)
and the strain-driven point against it (THEORY 10).

The reference integrates section 10's ODE dh_p = -(2/5) tan^2(omega) Z_v d eta on top of the
paper's equations in stress control; the material integrates the tensor law in strain control
with its own return mapping. Shared: the breakage path table and theta_1 only.
"""

from __future__ import annotations

import numpy as np
import pytest

import breakmat as bm
from breakmat import driver
from breakmat.models.shen_liu_2019.breakage import yield_function
from breakmat.models.shen_liu_2019.reference import isotropic_reference
from breakmat.models.shen_liu_2019.reference_compaction import compaction_reference

SLAG = dict(E=94.79e9, nu=0.09, G_f=77.91, c_s=3.0, r_max=0.85e-3, e0=0.8, k0=0.4, p0=1e3)
GRAD = (0.25, 1.0)
HARD = (0.1, 1.5)

#: issue 24: e at 690 MPa, D there, e after unloading to 1 MPa, the recovered fraction and the
#: compression index at 25 / 35 / 100 MPa (default slag, oedometer, "p" driver, paper rule)
TABLE = {
    0: (0.6659, 2.616, 0.7730, 0.80, (0.041, 0.044, 0.055)),
    45: (0.6568, 2.616, 0.7629, 0.74, (0.041, 0.064, 0.062)),
    60: (0.6387, 2.615, 0.7429, 0.65, (0.041, 0.102, 0.076)),
    70: (0.5984, 2.613, 0.6982, 0.50, (0.041, 0.190, 0.109)),
    75: (0.5435, 2.610, 0.6376, 0.37, (0.041, 0.307, 0.154)),
}


@pytest.fixture(scope="module")
def slag_path():
    return bm.breakage_path(*GRAD)


@pytest.mark.parametrize("omega", sorted(TABLE))
def test_the_issue_table(omega, slag_path):
    """The table of issue 24 to its rounding: e and D to 1e-4 and 1e-3 (half a unit of the last
    digit, plus 1e-5 of convergence), the recovered fraction to 0.005; the compression index
    (here the exact -de/dlog10 sigma_v of the reference, e.g. 0.0634, 0.1026, 0.1894, 0.3060 at
    35 MPa) to 0.0015."""
    e_pk, D_pk, e_end, rec, cc = TABLE[omega]
    P = bm.Parameters(**SLAG, coupling_angle=float(omega))
    ref = compaction_reference(P, *GRAD, 690e6, 1e6, path=slag_path)
    assert ref.peak["e"] == pytest.approx(e_pk, abs=6e-5)
    assert ref.peak["D"] == pytest.approx(D_pk, abs=6e-4)
    assert ref.end["e"] == pytest.approx(e_end, abs=6e-5)
    assert ref.recovered == pytest.approx(rec, abs=5e-3)
    np.testing.assert_allclose(ref.compression_index([25e6, 35e6, 100e6]), cc, atol=1.5e-3)
    # the knee sits at the onset of crushing, the same for every omega
    assert ref.sigma_yield == pytest.approx(30e6, rel=1e-3)
    assert ref.jumps == []


def test_omega_zero_is_the_paper_reference():
    """coupling_angle = 0 on the isotropic axis gives the existing isotropic reference (two
    independent integrations of the paper's equations)."""
    P = bm.Parameters(E=100e9, nu=0.09, G_f=300.0, c_s=3.0, r_max=1e-3, e0=0.6)
    path = bm.breakage_path(*HARD)
    p = np.geomspace(1e4, 3e8, 40)
    a = isotropic_reference(P, *HARD, p_max=3e8, p_out=p, path=path)
    b = compaction_reference(P, *HARD, 3e8, kind="isotropic", path=path).loading(p)
    np.testing.assert_allclose(b["eps_v"], a.eps_v, rtol=1e-9)
    np.testing.assert_allclose(b["t"], a.t, rtol=1e-9, atol=1e-12)
    assert np.all(b["h_p"] == 0)


@pytest.mark.parametrize("omega", [45.0, 75.0])
def test_reference_is_on_yield_and_compacts_by_the_ode(omega, slag_path):
    """On the breaking branch y = 0 (41) with the current e, from the gradation (breakage.py's
    yield_function, independent of the reference's logarithms); h_p follows
    dh_p = -(2/5) tan^2(omega) Z_v d eta (trapezoidal sum over a fine sampling)."""
    P = bm.Parameters(**SLAG, coupling_angle=omega)
    ref = compaction_reference(P, *GRAD, 690e6, path=slag_path)
    s = np.geomspace(31e6, 690e6, 400)
    st = ref.loading(s)
    y = yield_function(P, st["p"], st["lam_min"], st["D"], st["e"])
    assert np.max(np.abs(y)) / P.G_f < 1e-8
    Zv = 2.5 * float(bm.ShenLiu2019(P).theta_0) * st["p"] ** (2 / 3)
    dhp = -0.4 * P.tan2_omega * 0.5 * (Zv[1:] + Zv[:-1]) * np.diff(st["eta"])
    h0 = ref.loading([30.1e6])
    np.testing.assert_allclose(np.diff(st["h_p"]), dhp, rtol=2e-4)
    assert h0["h_p"][0] < st["h_p"][0]


@pytest.mark.parametrize("omega", [45.0, 75.0])
def test_driver_oedometer_matches_the_reference_at_100_steps(omega, slag_path, record_property):
    """driver.oedometer (stress control of the strain-driven point), 100 steps to 690 MPa: the
    vertical stress at the point's strain is the reference's to 0.1% at every step (measured:
    6.7e-5 at 45 degrees, 1.6e-4 at 75), its plastic strain and gradation too."""
    P = bm.Parameters(**SLAG, coupling_angle=omega)
    ref = compaction_reference(P, *GRAD, 760e6, path=slag_path)
    mat = bm.ShenLiu2019(P)
    T, _ = driver.oedometer(mat, mat.initial_state((), *GRAD), sigma_v=[690e6], n_steps=100)
    r = ref.at_strain(T["eps_v"][1:])
    err = T["sigma_v"][1:] / r["sigma"] - 1.0
    record_property("max_rel_err", float(np.abs(err).max()))
    print(f"\n[omega = {omega}] max |sigma_v/sigma_ref - 1| = {np.abs(err).max():.2e}")
    assert np.abs(err).max() < 1e-3
    assert np.abs(T["eps_p_v"][1:] - r["eps_p_v"]).max() < 1e-3 * r["eps_p_v"].max()
    assert np.abs(T["D"][1:] - r["D"]).max() < 1e-3
    np.testing.assert_allclose(T["sigma_h"][1:], P.k0 * T["sigma_v"][1:], rtol=1e-11)


def test_isotropic_strain_steps_converge_to_the_reference_at_second_order():
    """Equal isotropic strain steps (well-graded start): the error in p falls 4x from 100 to 200
    steps and is below 0.1% at 100."""
    P = bm.Parameters(E=100e9, nu=0.09, G_f=300.0, c_s=3.0, r_max=1e-3, e0=0.6, coupling_angle=60.0)
    path = bm.breakage_path(*HARD)
    ref = compaction_reference(P, *HARD, 2e9, kind="isotropic", path=path)
    mat = bm.ShenLiu2019(P)
    ev_max = float(ref.loading([5 * ref.sigma_yield])["eps_v"][0])
    errs = []
    for n in (100, 200):
        st = mat.initial_state((), *HARD, seating="isotropic")
        evs = ev_max * np.arange(1, n + 1) / n
        p = []
        for ev in evs:
            s, _, st = mat.update(-ev / 3 * np.array([1.0, 1.0, 1.0, 0.0]), st)
            p.append(-s[:3].mean())
        errs.append(np.abs(np.array(p) / ref.at_strain(evs)["p"] - 1).max())
    assert errs[0] < 1e-3 and errs[1] < 0.35 * errs[0], errs


def test_rejects_bad_input(slag_path):
    P = bm.Parameters(**SLAG, coupling_angle=45.0)
    with pytest.raises(ValueError, match="kind"):
        compaction_reference(P, *GRAD, 1e8, kind="triaxial", path=slag_path)
    with pytest.raises(ValueError, match="sigma_max"):
        compaction_reference(P, *GRAD, 1e2, path=slag_path)
    with pytest.raises(ValueError, match="sigma_end"):
        compaction_reference(P, *GRAD, 1e8, 2e8, path=slag_path)

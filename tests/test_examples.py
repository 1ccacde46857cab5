"""The examples are tests: run each on a coarse setting and check the paper's trends.

The checks are those of THEORY.md section 5; the tolerances are stated next to each assert.
Both examples write only into pytest's ``tmp_path``.
"""

from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path

import numpy as np
import pytest

import breakmat as bm

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def load_example(name: str):
    """Import ``examples/<name>.py`` by path (the examples are not a package)."""
    spec = importlib.util.spec_from_file_location(
        f"breakmat_example_{name}", EXAMPLES / f"{name}.py"
    )
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    try:
        spec.loader.exec_module(module)
    finally:
        sys.modules.pop(spec.name, None)
    return module


def assert_png(path: Path, min_bytes: int = 10_000) -> None:
    assert path.is_file(), path
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", path
    assert path.stat().st_size > min_bytes, (path, path.stat().st_size)


# ------------------------------------------------------------------------- paper_figures


@pytest.fixture(scope="module")
def figures(tmp_path_factory):
    module = load_example("paper_figures")
    outdir = tmp_path_factory.mktemp("paper_figures")
    return module, module.main(outdir, coarse=True), outdir


def test_paper_figures_write_seven_pngs(figures):
    _, out, outdir = figures
    assert set(out["files"]) == {"fig2", "fig3a", "fig4", "fig5", "fig6", "fig7", "fig7c"}
    for path in out["files"].values():
        assert Path(path).parent == outdir
        assert_png(Path(path))


def test_fig7_compaction_knee_steepens_with_omega(figures):
    """Fig. 7' (THEORY section 10): the coupling angle leaves the onset of breakage where it is
    (the yield surface does not depend on omega) and steepens the compression index past it."""
    _, out, _ = figures
    onsets = out["compaction_onsets"]
    assert set(onsets) == {0.0, 45.0, 60.0, 70.0}
    p0 = onsets[0.0]
    assert p0 is not None and 1e6 < p0 < 1e9
    for p in onsets.values():
        assert p == pytest.approx(p0, rel=1e-12)
    knee = [out["compaction_knee"][om] for om in sorted(onsets)]
    assert all(b > a for a, b in zip(knee[:-1], knee[1:], strict=True)), knee
    # tan^2(70) = 7.5: the knee at 70 degrees is well above the paper's (omega = 0)
    assert knee[-1] > 1.5 * knee[0], knee


def test_fig2_modulus_slope_one_third(figures):
    _, out, _ = figures
    # (34) at fixed e and gradation: exactly 1/3 up to rounding (1e-6 stated, ~1e-15 seen)
    assert out["slope_K"] == pytest.approx(1 / 3, abs=1e-6)
    for s in out["slope_K_all"]:
        assert s == pytest.approx(1 / 3, abs=1e-6)
    # along the K0 run e falls, Theta(e) with it: slightly steeper, within 1 %
    assert out["slope_K_run_elastic"] == pytest.approx(1 / 3, rel=1e-2)


def test_fig3a_modulus_peak_at_D_1_65(figures):
    _, out, _ = figures
    assert abs(out["argmin_D"] - 1.65) < 0.01  # the paper's D ~ 1.65 at Lam = 0.01


def test_fig4_size_effect_slope_minus_three_fifths(figures):
    _, out, _ = figures
    assert out["slope_sigma_f"] == pytest.approx(-0.6, abs=1e-6)
    for s in out["slope_sigma_f_all"]:
        assert s == pytest.approx(-0.6, abs=1e-6)


def test_fig5_breakage_stress_rises_with_D(figures):
    _, out, _ = figures
    assert out["sigma_f_monotone_in_D"] is True
    # well-graded sections reach Q = 0 (an ultimate gradation) inside the D range
    assert out["sigma_f_D_ultimate"][0.01] is not None
    assert 2.3 < out["sigma_f_D_ultimate"][0.01] < 2.9


def test_fig6_D_rises_ever_more_slowly(figures):
    _, out, _ = figures
    levels = sorted(out["D_levels"])
    D = np.array([out["D_levels"][s] for s in levels])
    assert np.all(np.diff(D) >= 0)  # monotone in stress
    assert out["D_final"] > D[0] + 1.0  # substantial breakage by 690 MPa
    assert out["D_final"] < out["D_ultimate"] <= 3.0
    assert out["D_rises_ever_more_slowly"] is True
    # increments of D per decade of stress decrease at the high-stress end
    sv, rate = out["D_rate"]
    assert np.all(rate > 0)
    high = sv > 0.5 * sv[-1]
    assert high.sum() >= 3
    assert np.all(np.diff(rate[high]) < 0)
    assert rate[-1] < 0.25 * rate[0]


def test_fig7_three_ordered_regimes(figures):
    _, out, _ = figures
    reg = out["regimes"]
    names = ("elastic", "breakage", "pseudo-elastic")
    assert all(reg[n] is not None for n in names)
    for n in names:
        lo, hi = reg[n]
        assert 0 < lo < hi, (n, lo, hi)
    assert reg["elastic"][1] <= reg["breakage"][0]
    assert reg["breakage"][1] <= reg["pseudo-elastic"][0]
    # breakage starts at the breakage stress (47) of the initial gradation: within one step
    module = figures[0]
    lam0, D0 = module.GRADATION
    sf = float(bm.breakage_stress(module.PARAMS, lam0, D0, module.PARAMS.e0))
    assert reg["breakage"][0] == pytest.approx(sf, rel=0.15)


# ------------------------------------------------------------------------- hagerty_slag


@pytest.fixture(scope="module")
def slag(tmp_path_factory):
    module = load_example("hagerty_slag")
    outdir = tmp_path_factory.mktemp("hagerty_slag")
    return module, module.main(outdir, n_steps=5, verbose=False), outdir


def test_slag_calibration_positive_and_finite(slag):
    _, out, _ = slag
    for name in ("E", "G_f"):
        assert math.isfinite(out[name]) and out[name] > 0, (name, out[name])
    # same order of magnitude as the paper's 100 GPa and 300 J/m^2 (the assumptions differ)
    assert 10e9 < out["E"] < 1000e9
    assert 3.0 < out["G_f"] < 3000.0


def test_slag_forward_functions_reproduce_measurements(slag):
    module, out, _ = slag
    cal, a = out["calibration"], out["assumptions"]
    P = cal.params
    assert (P.E, P.G_f) == (out["E"], out["G_f"])
    K = float(bm.bulk_modulus(P, cal.p_K, a.lam_min, a.D, cal.e_K))
    sf = float(bm.breakage_stress(P, a.lam_min, a.D, cal.e_f))
    assert K == pytest.approx(module.MEASURED["K_B"], rel=1e-8)
    assert sf == pytest.approx(module.MEASURED["sigma_f"], rel=1e-8)
    # the void ratios used are those of the elastic run (closed-form (35), 1e-12)
    assert out["elastic_e_error"] < 1e-12


def test_slag_compression_breaks_the_grains(slag):
    module, out, outdir = slag
    (lam0, D0), (lam1, D1) = out["initial"], out["final"]
    assert D1 > D0
    assert lam1 < lam0
    assert out["final_e"] < out["assumptions"].e0
    assert 0 < out["B_r_hardin"] < 1 and 0 < out["B_r_einav"] < 1
    # breakage starts where the calibration put it: sigma_v = 3 sigma_f / (1 + 2 K0)
    lo, hi = out["onset_sigma_v"]
    expected = out["calibration"].sigma_f * 3 / (1 + 2 * module.K0)
    assert lo <= expected <= hi
    table = out["table"]
    assert table["sigma_v"][-1] == pytest.approx(690e6, rel=1e-9)
    csv = out["files"]["csv"]
    assert Path(csv).parent == outdir
    stamp, header = Path(csv).read_text().splitlines()[:2]
    assert stamp.startswith("# breakmat ")
    assert header.startswith("step [-],") and "D [-]" in header
    assert len(Path(csv).read_text().splitlines()) == table.n_rows + 2
    assert_png(Path(out["files"]["png"]))


# ------------------------------------------------------------------------- triaxial_drivers


@pytest.fixture(scope="module")
def triaxial(tmp_path_factory):
    module = load_example("triaxial_drivers")
    outdir = tmp_path_factory.mktemp("triaxial_drivers")
    return module, module.main(outdir, coarse=True), outdir


def test_triaxial_drivers_fail_on_the_cone(triaxial):
    module, out, outdir = triaxial
    M, sc = out["M"], module.SIGMA_C
    for t in out["tables"].values():
        np.testing.assert_allclose(t["sigma_h"], sc, rtol=1e-9)  # constant cell pressure
        assert t["q"][-1] / t["p"][-1] == pytest.approx(M, rel=1e-9)
        assert t["sigma_v"][-1] == pytest.approx(sc * (3 + 2 * M) / (3 - M), rel=1e-9)
    assert_png(Path(out["files"]["png"]))
    assert all(Path(f).parent == outdir for f in out["files"].values())


def test_triaxial_energy_driver_breaks_earlier_and_more(triaxial):
    """Both drivers break (p at failure, 2 sigma_c = 60 MPa, passes the isotropic onset); the
    "p" driver only once p passes the isotropic onset, the "energy" driver well below it, and
    more."""
    module, out, _ = triaxial
    D0 = module.GRADATION[1]
    assert out["D_final"]["energy"] > out["D_final"]["p"] + 0.1
    assert out["D_final"]["p"] > D0
    mat = bm.ShenLiu2019(module.PARAMS)
    iso, _ = bm.driver.isotropic(
        mat, mat.initial_state((), *module.GRADATION, seating="isotropic"), p_max=100e6, n_steps=400
    )
    p_on = iso["p"][np.flatnonzero(np.diff(iso["D"]) > 0)[0]]
    before, after = {}, {}  # p of the last unbroken row and of the first broken one
    for k, t in out["tables"].items():
        assert np.all(np.diff(t["D"]) >= 0)
        i = np.flatnonzero(np.diff(t["D"]) > 0)[0]
        before[k], after[k] = t["p"][i], t["p"][i + 1]
    # the "p" driver: the onset within its step, up to the effect of the void ratio (the
    # sheared specimen reaches p at another e than the isotropic one): 2 %
    assert before["p"] <= 1.02 * p_on and after["p"] >= 0.98 * p_on
    assert after["energy"] < 0.9 * p_on


# ------------------------------------------------------------------------- wall_friction


@pytest.fixture(scope="module")
def wall_friction(tmp_path_factory):
    module = load_example("wall_friction")
    outdir = tmp_path_factory.mktemp("wall_friction")
    return module, module.main(outdir, coarse=True), outdir


def test_wall_friction_takes_load_in_order_of_mu(wall_friction):
    """The ring's share of the platen load grows with mu, from 0 (smooth) to the bonded ring;
    the statics close at every step; Janssen's estimate is within 2 % of the FE's base ratio
    for the Coulomb rings; the stress the specimen feels on average is below the platen's."""
    module, out, outdir = wall_friction
    s = out["summary"]
    shares = [s[k]["share_ring"] for k in module.RINGS]
    assert shares[0] == 0.0
    assert all(a < b for a, b in zip(shares, shares[1:], strict=False))
    for k in ("mu = 0.1", "mu = 0.2", "mu = 0.4"):
        assert s[k]["statics"] < 1e-9
        assert s[k]["ratio_base"] == pytest.approx(s[k]["janssen"], rel=0.02)
        assert s[k]["sigma_mean_peak"] < module.PEAK
        # breakage concentrates under the loaded platen
        assert s[k]["D_top"] > s[k]["D_bottom"]
    assert s["smooth"]["D_top"] == pytest.approx(s["smooth"]["D_bottom"], rel=1e-10)
    assert_png(Path(out["files"]["figure"]))
    assert Path(out["files"]["figure"]).parent == outdir


# ------------------------------------------------------------------------- compaction


def test_compaction_example_states_the_issue_table(tmp_path):
    """examples/compaction.py, coarse (60 loading, 15 unloading steps per omega): the peak and
    final void ratios and the recovered fractions of issue 24's table (stress-controlled reference
    values 0.6659/0.7730/0.80 ... 0.5435/0.6376/0.37) to 3e-4, 3e-4 and 0.01; the knee: the
    compression index at 35 MPa rises with omega (coarse central differences: within 20 % of the
    table's 0.044 ... 0.307) while it is the same below the onset, at 25 MPa, to the coarse
    differences' 0.05; the figure exists."""
    out = load_example("compaction").main(tmp_path, coarse=True)
    table = {
        0.0: (0.6659, 0.7730, 0.80, 0.044),
        45.0: (0.6568, 0.7629, 0.74, 0.064),
        60.0: (0.6387, 0.7429, 0.65, 0.102),
        70.0: (0.5984, 0.6982, 0.50, 0.190),
        75.0: (0.5435, 0.6376, 0.37, 0.307),
    }
    for om, (e_pk, e_end, rec, cc35) in table.items():
        r = out[om]
        assert r["e_peak"] == pytest.approx(e_pk, abs=3e-4), om
        assert r["e_end"] == pytest.approx(e_end, abs=3e-4), om
        assert r["recovered"] == pytest.approx(rec, abs=0.01), om
        assert r["cc"][35e6] == pytest.approx(cc35, rel=0.2), om
        assert r["cc"][25e6] < 0.1
    cc35 = [out[om]["cc"][35e6] for om in table]
    assert np.all(np.diff(cc35) > 0)
    assert_png(out["png"])
    assert Path(out["png"]).parent == tmp_path

"""PNG figures of a run and the comparison with measured void ratios."""

from __future__ import annotations

import re

import numpy as np
import pytest
from fem_helpers import requires_shenliu

from breakmat import registry
from breakmat.app import oedometer_plots as plots
from breakmat.app.oedometer_cli import main as cli_main
from breakmat.io.atomic import atomic_path
from breakmat.io.csvdata import read_sieve_csv
from fem.config import load
from fem.output import read_response_csv

PNG = b"\x89PNG\r\n\x1a\n"


def _table():
    """A load-unload response with e linear in ln(sigma_v) on each branch."""
    load = np.geomspace(1e3, 1e8, 11)
    unload = np.geomspace(1e8, 1e5, 7)[1:]
    s = np.concatenate([load, unload])
    e_load = 0.9 - 0.02 * np.log(load / 1e3)
    e = np.concatenate([e_load, e_load[-1] + 0.005 * np.log(1e8 / unload)])
    n = len(s)
    return {
        "step": np.arange(n),
        "axial_strain": np.linspace(0, 0.05, n),
        "sigma_v_platen": s,
        "sigma_v_base": s,
        "sigma_h_ring": 0.4 * s,
        "mean_e": e,
        "mean_D": np.linspace(1, 2.5, n),
        "mean_lam_min": np.geomspace(0.25, 0.05, n),
    }


def test_read_measured_units_and_comments(tmp_path):
    f = tmp_path / "m.csv"
    f.write_text("# oedometer test 3\nsample,sigma_v_kPa,e\na,10,0.80\nb,1000,0.70\n")
    m = plots.read_measured(f)
    np.testing.assert_array_equal(m.sigma_v, [1e4, 1e6])
    np.testing.assert_array_equal(m.e, [0.8, 0.7])
    f.write_text("sigma_v [MPa],e [-]\n2.5,0.6\n")
    assert plots.read_measured(f).sigma_v[0] == 2.5e6
    f.write_text("sigma_v_Pa,e\n3e5,0.6\n")
    assert plots.read_measured(f).sigma_v[0] == 3e5


@pytest.mark.parametrize(
    "text, match",
    [
        ("sigma_v,e\n1,0.5\n", "named with its unit"),
        ("sigma_v_MPa,void\n1,0.5\n", "void ratio column 'e'"),
        ("sigma_v_MPa,e\n-1,0.5\n", r"data row 1: sigma_v_MPa must lie in \(0, 1e\+10\] Pa"),
        ("sigma_v_MPa,e\n1,0.5\n2,x\n", "data row 2"),
        ("sigma_v_MPa,e\n", "at least one row"),
    ],
)
def test_read_measured_rejects_bad_files(tmp_path, text, match):
    f = tmp_path / "m.csv"
    f.write_text(text)
    with pytest.raises(ValueError, match=match):
        plots.read_measured(f)
    with pytest.raises(ValueError, match="does not exist"):
        plots.read_measured(tmp_path / "nope.csv")


def test_branches():
    assert plots.branches([1, 2, 3, 2, 1, 2]).tolist() == [0, 0, 0, 1, 1, 2]
    assert plots.branches([1, 1, 2, 2, 1]).tolist() == [0, 0, 0, 0, 1]


def test_rms_interpolates_in_log_sigma_per_branch(tmp_path):
    t = _table()
    # measured: on the loading line + 0.01, and on the unloading line - 0.02
    s_load = np.array([3e3, 4.4e5, 7.7e7])
    s_unl = np.array([5e7, 2e5])
    e = np.concatenate(
        [
            0.9 - 0.02 * np.log(s_load / 1e3) + 0.01,
            0.9 - 0.02 * np.log(1e5) + 0.005 * np.log(1e8 / s_unl) - 0.02,
        ]
    )
    f = tmp_path / "m.csv"
    rows = "".join(
        f"{float(s) / 1e6!r},{float(x)!r}\n" for s, x in zip(np.r_[s_load, s_unl], e, strict=True)
    )
    f.write_text("sigma_v_MPa,e\n" + rows + "50,0.6\n")  # reloading: a third branch
    with pytest.raises(ValueError, match="3 loading/unloading branches"):
        plots.compare_measured(t, plots.read_measured(f))
    f.write_text("sigma_v_MPa,e\n" + rows)
    c = plots.compare_measured(t, plots.read_measured(f))
    assert c.branch.tolist() == [0, 0, 0, 1, 1]
    assert c.n_compared == 5 and c.n_outside == 0
    assert c.rms_e == pytest.approx(np.sqrt((3 * 0.01**2 + 2 * 0.02**2) / 5), rel=1e-9)
    out = plots.write_comparison_csv(c, tmp_path / "cmp.csv")
    assert out.read_text().splitlines()[0] == "sigma_v_Pa,branch,e_measured,e_predicted"
    # a point above the largest predicted stress is left out and counted
    f.write_text("sigma_v_MPa,e\n0.01,0.85\n500,0.5\n")
    c = plots.compare_measured(t, plots.read_measured(f))
    assert (c.n_compared, c.n_outside) == (1, 1) and np.isnan(c.e_predicted[1])
    assert "1 outside the predicted stress range" in c.summary()


def test_response_figures_are_whole_pngs(tmp_path):
    paths = plots.response_figures(_table(), tmp_path, "run")
    names = sorted(p.name for p in paths)
    assert names == [
        "run_e_log_sigma.png",
        "run_gradation.png",
        "run_lateral_ratio.png",
        "run_stress_strain.png",
    ]
    for p in paths:
        assert p.read_bytes()[:8] == PNG and p.stat().st_size > 5000
    assert sorted(x.name for x in tmp_path.iterdir()) == names  # no temporary files
    # a material without e and D (linear elastic) gets the other two figures
    t = {k: v for k, v in _table().items() if not k.startswith("mean_")}
    assert len(plots.response_figures(t, tmp_path / "lin")) == 2


def test_atomic_path_keeps_the_old_file_on_failure(tmp_path):
    f = tmp_path / "a.png"
    f.write_bytes(b"old")
    with pytest.raises(RuntimeError), atomic_path(f) as tmp:
        tmp.write_bytes(b"half")
        raise RuntimeError
    assert f.read_bytes() == b"old" and list(tmp_path.iterdir()) == [f]


def test_cli_linear_material_figures_and_measured(tmp_path, capsys):
    (tmp_path / "data").mkdir()
    (tmp_path / "data" / "meas.csv").write_text("sigma_v_kPa,e\n100,0.6\n500,0.59\n")
    cfg = tmp_path / "data" / "lin.toml"
    text = (
        '[material]\nmodel = "linear_elastic"\nE = 80e6\nnu = 0.3\np0 = 2e3\n'
        "[mesh]\nnr = 2\nnz = 2\n[loading]\ntargets = [1e6]\nsteps = 3\n[output]\nvtu = false\n"
    )
    cfg.write_text(text)
    out = tmp_path / "out"
    assert cli_main([str(cfg), "--out", str(out), "--no-progress"]) == 0
    assert "wrote 2 figures: oedometer_stress_strain.png, oedometer_lateral_ratio.png" in (
        capsys.readouterr().out
    )
    # the measured file is found next to the config; linear_elastic has no e: fails up front
    cfg.write_text(text + '[measured]\ncsv = "meas.csv"\n')
    assert cli_main([str(cfg), "--out", str(tmp_path / "o2"), "--no-progress"]) == 2
    assert "gives no void ratio" in capsys.readouterr().err
    assert not (tmp_path / "o2").exists()
    with pytest.raises(ValueError, match="measured.csv must name a .csv file"):
        load({"measured": {"csv": "meas.txt"}})
    with pytest.raises(ValueError, match="measured.csv must be a file path"):
        load({"measured": {"csv": 3}})


def test_cli_missing_measured_file_fails_before_the_run(tmp_path, capsys):
    cfg = tmp_path / "c.toml"
    cfg.write_text('[measured]\ncsv = "missing.csv"\n')
    assert cli_main([str(cfg), "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    assert "missing.csv' does not exist" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


@requires_shenliu
def test_cli_slag_with_measurements(tmp_path, capsys):
    (tmp_path / "meas.csv").write_text("sigma_v_MPa,e\n1,0.79\n100,0.70\n600,0.60\n10,0.72\n")
    cfg = tmp_path / "slag.toml"
    cfg.write_text(
        "[mesh]\nnr = 2\nnz = 2\n[loading]\nsteps = [8, 3]\n[output]\nvtu = false\n"
        '[measured]\ncsv = "meas.csv"\n'
    )
    out = tmp_path / "out"
    assert cli_main([str(cfg), "--out", str(out), "--no-progress"]) == 0
    text = capsys.readouterr().out
    assert "RMS error of e at 4 measured stresses" in text and "wrote 4 figures" in text
    rows = (out / "oedometer_vs_measured.csv").read_text().splitlines()
    assert len(rows) == 1 + 4 + 1
    assert (out / "oedometer_e_log_sigma.png").read_bytes()[:8] == PNG


@requires_shenliu
def test_cli_measured_gradation_equals_the_material_point_path(tmp_path, capsys):
    """A sieve curve 'measured' from the material-point driver's gradation at 138 MPa.

    The smooth-wall FE specimen is homogeneous; the driver goes through the FE run's platen
    stresses, one step each, so the gradations agree to the solver tolerance and the RMS error
    of passing is ~0. One FE step ends at 138 MPa, where the comparison needs no interpolation.
    """
    import breakmat as bm
    from breakmat import driver

    text = "[mesh]\nnr = 2\nnz = 2\n[loading]\ntargets = [138e6, 1e6]\nsteps = [10, 3]\n"
    cfg = load(text)
    (tmp_path / "sieve.csv").write_text("d_mm,passing_percent\n0.1,1\n0.5,20\n1.7,100\n")
    conf = tmp_path / "c.toml"
    conf.write_text(
        text
        + '[output]\nvtu = false\n[measured]\ngradation = [{sigma_v = 138e6, csv = "sieve.csv"}]\n'
    )
    out = tmp_path / "o"
    assert cli_main([str(conf), "--out", str(out), "--no-progress"]) == 0
    fe = read_response_csv(out / "oedometer.csv")
    loading = fe["sigma_v_platen"][1:11]
    assert loading[-1] == pytest.approx(138e6, rel=1e-9)

    mat = bm.ShenLiu2019(bm.Parameters(**cfg.material))
    state = mat.initial_state(
        (), cfg.layers[0].fields["lam_min"], cfg.layers[0].fields["D"], seating="k0"
    )
    t, _ = driver.oedometer(mat, state, sigma_v=list(loading), n_steps=1)
    lam, D = float(t["lam_min"][-1]), float(t["D"][-1])
    assert D > cfg.layers[0].fields["D"] + 0.5  # it broke
    g = bm.Gradation(lam, D, cfg.material["r_max"])
    d = np.geomspace(g.d_min * 1.05, g.d_max, 7)
    rows = "".join(f"{a * 1e3:.17g},{100 * b:.17g}\n" for a, b in zip(d, g.passing(d), strict=True))
    (tmp_path / "sieve.csv").write_text("d_mm,passing_percent\n" + rows)
    capsys.readouterr()
    assert cli_main([str(conf), "--out", str(tmp_path / "o2"), "--no-progress"]) == 0
    text = capsys.readouterr().out
    assert "measured gradation at sigma_v = 138 MPa (sieve.csv)" in text
    rms = float(text.split("RMS error of passing = ")[1].split(" %")[0])
    assert rms < 1e-6
    assert (tmp_path / "o2" / "oedometer_sieve_curves.png").read_bytes()[:8] == PNG
    # the same comparison through the API, and a stress beyond the first loading peak
    sieve = read_sieve_csv(tmp_path / "sieve.csv")
    curve = registry.get(cfg.model).gradation
    (c,) = plots.compare_gradations(fe, [(138e6, sieve)], curve, cfg.material)
    assert c.values["lam_min"] == pytest.approx(lam, rel=1e-8)
    assert c.values["D"] == pytest.approx(D, rel=1e-8)
    with pytest.raises(ValueError, match=r"measured.gradation\[0\].sigma_v"):
        plots.compare_gradations(fe, [(200e6, sieve)], curve, cfg.material)


@pytest.mark.parametrize(
    "entry, match",
    [
        ('{sigma_v = -1.0, csv = "s.csv"}', r"measured.gradation\[0\].sigma_v must be > 0"),
        ('{sigma_v = 1e6, csv = "s.txt"}', r"measured.gradation\[0\].csv must name a .csv"),
        ('{sigma_v = 1e6, csv = "s.csv", unit = "ppm"}', r"measured.gradation\[0\].unit"),
        ('{sigma_v = 1e6, csv = "s.csv", depth = 2}', r"depth"),
        ('{csv = "s.csv"}', r"measured.gradation\[0\].sigma_v is required"),
        ('{sigma_v = 1e6, csv = "nope.csv"}', r"nope.csv' does not exist"),
    ],
)
def test_cli_bad_measured_gradation(tmp_path, capsys, entry, match):
    (tmp_path / "s.csv").write_text("d_mm,passing_percent\n0.1,5\n0.5,40\n1.7,100\n")
    cfg = tmp_path / "c.toml"
    cfg.write_text(f"[measured]\ngradation = [{entry}]\n")
    assert cli_main([str(cfg), "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error:")
    assert re.search(match, err), err
    assert not (tmp_path / "o").exists()

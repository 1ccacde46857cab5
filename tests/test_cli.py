"""The ``breakmat`` command in-process (``breakmat.app.cli.main``), plus one real subprocess.

Every run writes into pytest's ``tmp_path``. Numbers checked: the sieve fit recovers a known
gradation to 1e-6, the default calibration reproduces K_B = 237 MPa and sigma_f = 18 MPa through
the forward laws (34) and (47) to 1e-9, the default point run equals a direct driver run, and
the measured-data comparison is ~0 on the model's own output and equals a known offset otherwise.
"""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import breakmat as bm
from breakmat import driver
from breakmat.app.cli import COMMANDS, main
from breakmat.io import pointconfig as pc
from breakmat.models.shen_liu_2019.calibrate import elastic_void_ratio

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


def read_csv(path: Path) -> dict:
    """A driver CSV as {name: array} (the header is 'name [unit]')."""
    with open(path, newline="") as f:
        rows = list(csv.reader(line for line in f if not line.startswith("#")))
    names = [h.split(" [")[0] for h in rows[0]]
    data = np.array(rows[1:], dtype=float)
    return {n: data[:, i] for i, n in enumerate(names)}


def assert_png(path: Path, min_bytes: int = 10_000) -> None:
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", path
    assert path.stat().st_size > min_bytes, (path, path.stat().st_size)


def write_sieve(path: Path, d_mm, passing, header=("d_mm", "passing_percent")) -> Path:
    lines = [",".join(header)] + [
        f"{float(d)!r},{float(p)!r}" for d, p in zip(d_mm, passing, strict=True)
    ]
    path.write_text("\n".join(lines) + "\n")
    return path


# ------------------------------------------------------------------------------------ help


def test_breakmat_help_subprocess_lists_subcommands():
    exe = Path(sys.executable).parent / "breakmat"
    out = subprocess.run([str(exe), "--help"], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    for cmd in ("fit", "calibrate", "point", "oedometer", "triaxial", "footing", "solve", "sweep", "figures"):
        assert f"  {cmd} " in out.stdout


@pytest.mark.parametrize(
    "cmd, units",
    [
        ("fit", ["[mm]", "[percent", "0-1"]),
        ("calibrate", ["[Pa]", "[J/m^2]", "K_B_stress"]),
        ("point", ["[Pa]", "n_steps", "gradation_at", "[J/m^3]"]),
        ("figures", ["[Pa]", "--coarse"]),
    ],
)
def test_subcommand_help_lists_options_with_units(cmd, units, capsys):
    assert main([cmd, "--help"]) == 0
    text = capsys.readouterr().out
    for u in units:
        assert u in text, (cmd, u)
    assert set(COMMANDS) == {
        "fit", "calibrate", "point", "oedometer", "triaxial", "footing", "solve", "sweep",
        "figures", "plot",
    }


def test_unknown_command_is_an_error(capsys):
    assert main(["nonsense"]) == 2
    assert "unknown command 'nonsense'" in capsys.readouterr().err


# ------------------------------------------------------------------------------------- fit


@pytest.mark.parametrize("fixed", [False, True])
def test_fit_recovers_a_known_gradation(tmp_path, fixed, capsys):
    g = bm.Gradation(0.12, 1.8, 0.9e-3)
    d = np.concatenate([[0.8 * g.d_min], np.geomspace(1.05 * g.d_min, 0.97 * g.d_max, 9)])
    d = np.concatenate([d, [g.d_max, 1.5 * g.d_max]])
    csv_path = write_sieve(tmp_path / "sieve.csv", list(d * 1e3), list(100 * g.passing(d)))
    out = tmp_path / "out"
    argv = ["fit", str(csv_path), "--out", str(out)] + (["--r-max", "0.9"] if fixed else [])
    assert main(argv) == 0, capsys.readouterr().err
    res = json.loads((out / "sieve_fit.json").read_text())
    assert res["r_max_mm"] == pytest.approx(0.9, rel=1e-6)
    assert res["lam_min"] == pytest.approx(0.12, rel=1e-6)
    assert res["D"] == pytest.approx(1.8, rel=1e-6)
    assert res["rms_passing_percent"] < 1e-6
    assert_png(out / "sieve_fit.png")
    assert "rms residual" in capsys.readouterr().out


def test_fit_fraction_column_and_unit_option(tmp_path, capsys):
    g = bm.Gradation(0.3, 1.2, 1e-3)
    d = np.geomspace(0.7e-3, 2e-3, 6)
    P = list(g.passing(d))
    a = write_sieve(tmp_path / "a.csv", list(d * 1e3), P, ("diameter", "fraction"))
    b = write_sieve(tmp_path / "b.csv", list(d * 1e3), P, ("d", "passing"))
    assert main(["fit", str(a), "--out", str(tmp_path / "oa")]) == 0
    assert main(["fit", str(b), "--out", str(tmp_path / "ob")]) == 2  # 'passing': unit unknown
    assert "--unit" in capsys.readouterr().err
    assert main(["fit", str(b), "--unit", "fraction", "--out", str(tmp_path / "ob")]) == 0
    ra = json.loads((tmp_path / "oa" / "a_fit.json").read_text())
    rb = json.loads((tmp_path / "ob" / "b_fit.json").read_text())
    assert ra["D"] == pytest.approx(1.2, rel=1e-6) and rb["D"] == pytest.approx(ra["D"], rel=1e-9)


# ------------------------------------------------------------------------------- calibrate


def test_calibrate_default_reproduces_the_measurements(tmp_path, capsys):
    out = tmp_path / "cal"
    assert main(["calibrate", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "[material]" in printed and "forward check" in printed
    block = tomllib.loads((out / "material.toml").read_text())
    assert block["material"].pop("model") == "shen_liu_2019"
    P = bm.Parameters(**block["material"])
    lam, D = block["gradation"]["lam_min"], block["gradation"]["D"]
    assert (lam, D, P.r_max, P.e0) == (0.25, 1.0, 0.85e-3, 0.8)
    p_K = 0.6 * 100e3  # sigma_v = 100 kPa on the K0 = 0.4 line
    e_K = elastic_void_ratio(P.E, P.nu, P.c_s, P.e0, P.p0, p_K, lam, D)
    e_f = elastic_void_ratio(P.E, P.nu, P.c_s, P.e0, P.p0, 18e6, lam, D)
    # the printed block has 10 significant digits
    assert float(bm.bulk_modulus(P, p_K, lam, D, e_K)) == pytest.approx(237e6, rel=1e-9)
    assert float(bm.breakage_stress(P, lam, D, e_f)) == pytest.approx(18e6, rel=1e-9)
    # the same numbers as the FE default (rounded there to 4 digits)
    assert P.E == pytest.approx(94.79e9, rel=1e-4) and P.G_f == pytest.approx(77.91, rel=1e-4)
    # the written block is a valid point-run config
    cfg = pc.load_point(out / "material.toml")
    assert cfg.material["E"] == P.E


def test_calibrate_from_a_sieve_file(tmp_path, capsys):
    g = bm.Gradation(0.25, 1.0, 0.85e-3)
    d = np.geomspace(0.45e-3, 1.69e-3, 8)
    write_sieve(tmp_path / "s.csv", list(d * 1e3), list(100 * g.passing(d)))
    (tmp_path / "c.toml").write_text('[gradation]\nsieve_csv = "s.csv"\nr_max = 0.85e-3\n')
    assert main(["calibrate", str(tmp_path / "c.toml")]) == 0
    text = capsys.readouterr().out
    E = float(text.split("E = ")[1].split()[0])
    assert E == pytest.approx(94.7937374e9, rel=1e-6)  # the default gradation, fitted back


# ----------------------------------------------------------------------------------- point


@pytest.fixture(scope="module")
def default_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("point_default")
    assert main(["point", "--out", str(out), "--no-progress"]) == 0
    return out


def test_point_default_writes_csv_and_pngs(default_run):
    out = default_run
    for name in ("compression", "gradation_state", "gradation", "energy"):
        assert_png(out / f"point_{name}.png")
    t = read_csv(out / "point.csv")
    assert t["step"].size == 181  # 3 targets x 60 steps + the initial row
    summary = json.loads((out / "point_summary.json").read_text())
    assert summary["kind"] == "oedometer" and summary["rows"] == 181
    # the same run directly with the driver (one call, all targets)
    material = tomllib.loads(pc.default_point_toml())["material"]
    assert material.pop("model") == "shen_liu_2019"
    P = bm.Parameters(**material)
    mat = bm.ShenLiu2019(P)
    state = mat.initial_state((), 0.25, 1.0, seating="k0")
    ref, _ = driver.oedometer(mat, state, sigma_v=[690e6, 1e6, 690e6], n_steps=60)
    assert t["D"][-1] == pytest.approx(ref["D"][-1], rel=1e-9)
    assert t["D"][-1] > 2.5  # crushed from D = 1.0
    np.testing.assert_allclose(t["e"], ref["e"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(t["work"], ref["work"], rtol=1e-8, atol=1e-3)
    assert t["sigma_v"][-1] == pytest.approx(690e6, rel=1e-9)
    assert (out / "point_config.toml").is_file()


def test_point_other_paths(tmp_path, capsys):
    """isotropic reaches its p target; k0 keeps sigma_h = K0 sigma_v; mixed 'eses' with linear
    steps equals the oedometer with linear spacing."""
    runs = {
        "iso": '[path]\nkind = "isotropic"\ntargets = [50e6]\nn_steps = 10\n',
        "k0": '[path]\nkind = "k0"\ntargets = [80e6, 5e6]\nn_steps = 8\nk0 = 0.5\n',
        "mixed": '[path]\nkind = "mixed"\ncontrol = "eses"\nvalues = [[0, -60e6, 0, 0]]\n'
        "n_steps = 12\n",
        "oed": '[path]\nkind = "oedometer"\ntargets = [60e6]\nn_steps = 12\nspacing = "linear"\n',
    }
    tabs = {}
    for name, text in runs.items():
        cfg = tmp_path / f"{name}.toml"
        cfg.write_text(text)
        out = tmp_path / name
        assert main(["point", str(cfg), "--out", str(out), "--no-progress"]) == 0, (
            capsys.readouterr().err
        )
        tabs[name] = read_csv(out / "point.csv")
    assert tabs["iso"]["p"][-1] == pytest.approx(50e6, rel=1e-9)
    assert tabs["iso"]["q"][-1] == pytest.approx(0.0, abs=1e-3)
    k = tabs["k0"]
    np.testing.assert_allclose(k["sigma_h"][1:] / k["sigma_v"][1:], 0.5, rtol=1e-8)
    assert tabs["mixed"]["D"][-1] == pytest.approx(tabs["oed"]["D"][-1], rel=1e-10)
    assert tabs["mixed"]["D"][-1] > 1.0


def test_point_failed_runs_write_nothing(tmp_path, capsys):
    """A run whose void ratio goes negative, or whose driver gives up, has status 1."""
    for name, text in {
        "soft": "[material]\nc_s = 100.0\n[path]\nn_steps = 5\n",
        "newton": "[material]\nE = 1e6\n[path]\nn_steps = 5\n",
    }.items():
        cfg = tmp_path / f"{name}.toml"
        cfg.write_text(text)
        out = tmp_path / name
        assert main(["point", str(cfg), "--out", str(out), "--no-progress"]) == 1
        assert "nothing written" in capsys.readouterr().err
        assert not out.exists()


# -------------------------------------------------------------------------------- measured


def _small_run(tmp_path, extra=""):
    text = "[path]\ntargets = [200e6]\nn_steps = 20\n" + extra
    cfg = tmp_path / "run.toml"
    cfg.write_text(text)
    return cfg


def _comparison(tmp_path, out_name, extra):
    cfg = _small_run(tmp_path, extra)
    out = tmp_path / out_name
    assert main(["point", str(cfg), "--out", str(out), "--no-progress"]) == 0
    return json.loads((out / "point_summary.json").read_text())["comparison"], out


def test_measured_comparison(tmp_path, capsys):
    # the model's own output as "measured" data
    _, out = _comparison(tmp_path, "ref", "")
    t = read_csv(out / "point.csv")
    rows = slice(1, None)
    (tmp_path / "m.csv").write_text(
        "sigma_v_MPa,e\n"
        + "".join(
            f"{float(s) / 1e6!r},{float(e)!r}\n"
            for s, e in zip(t["sigma_v"][rows], t["e"][rows], strict=True)
        )
    )
    (tmp_path / "m_off.csv").write_text(
        "sigma_v_kPa,e\n"
        + "".join(
            f"{float(s) / 1e3!r},{float(e) + 0.01!r}\n"
            for s, e in zip(t["sigma_v"][rows], t["e"][rows], strict=True)
        )
    )
    i = 15
    g = bm.Gradation(float(t["lam_min"][i]), float(t["D"][i]), 0.85e-3)
    d = np.geomspace(g.d_min * 1.1, g.d_max * 0.95, 7)
    write_sieve(tmp_path / "g.csv", list(d * 1e3), list(100 * g.passing(d)))
    write_sieve(
        tmp_path / "g_off.csv", list(d * 1e3), list(np.clip(100 * g.passing(d) + 2, 0, 100))
    )
    sv = float(t["sigma_v"][i])
    same = f'[measured]\ncsv = "m.csv"\n[[measured.gradation]]\nsigma_v = {sv!r}\ncsv = "g.csv"\n'
    off = f'[measured]\ncsv = "m_off.csv"\n[[measured.gradation]]\nsigma_v = {sv!r}\ncsv = "g_off.csv"\n'
    c0, out0 = _comparison(tmp_path, "same", same)
    assert c0["rms_e"] < 1e-9 and c0["e_points"] == 20
    assert c0["rms_passing_percent"][0] < 1e-6
    c1, _ = _comparison(tmp_path, "off", off)
    assert c1["rms_e"] == pytest.approx(0.01, rel=1e-6)
    assert 1.0 < c1["rms_passing_percent"][0] <= 2.0
    assert "RMS error of e" in capsys.readouterr().out
    assert_png(out0 / "point_compression.png")
    # the point CSV itself ('sigma_v [Pa]', 'e [-]') is accepted as measured data
    (tmp_path / "self.toml").write_text(
        (tmp_path / "run.toml").read_text().split("[measured]")[0]
        + f'[measured]\ncsv = "{out / "point.csv"}"\n'
    )
    assert main(["point", str(tmp_path / "self.toml"), "--out", str(tmp_path / "s")]) == 0
    c2 = json.loads((tmp_path / "s" / "point_summary.json").read_text())["comparison"]
    assert c2["rms_e"] < 1e-9


def test_measured_stress_above_the_prediction_names_the_line(tmp_path, capsys):
    (tmp_path / "m.csv").write_text("sigma_v_MPa,e\n10,0.79\n500,0.7\n")
    cfg = _small_run(tmp_path, '[measured]\ncsv = "m.csv"\n')
    out = tmp_path / "out"
    assert main(["point", str(cfg), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "line 3" in err and "sigma_v_MPa" in err
    assert not out.exists()


# ------------------------------------------------------------------------ figures and FE


def test_figures_coarse(tmp_path, capsys):
    out = tmp_path / "fig"
    assert main(["figures", "--coarse", "--out", str(out), "--no-progress"]) == 0
    pngs = sorted(out.glob("fig*.png"))
    assert len(pngs) == 7
    for p in pngs:
        assert_png(p)
    assert "Fig. 3a" in capsys.readouterr().out


def test_sweep_wiring(monkeypatch, capsys):
    import types

    import breakmat.app

    monkeypatch.setitem(sys.modules, "breakmat.app.sweep", None)  # import fails
    # left by an earlier import of breakmat.app.sweep
    monkeypatch.delattr(breakmat.app, "sweep", raising=False)
    assert main(["sweep", "x"]) == 2
    assert "breakmat.app.sweep" in capsys.readouterr().err
    seen = []
    fake = types.ModuleType("breakmat.app.sweep")
    fake.main = lambda argv: seen.append(argv) or 0
    monkeypatch.setitem(sys.modules, "breakmat.app.sweep", fake)
    monkeypatch.setattr(breakmat.app, "sweep", fake, raising=False)
    assert main(["sweep", "a.toml", "--out", "o"]) == 0
    assert seen == [["a.toml", "--out", "o"]]


def test_oedometer_wiring(capsys):
    assert main(["oedometer", "--print-default-config"]) == 0
    assert "[geometry]" in capsys.readouterr().out


def test_fit_example_csv_round_trip(tmp_path, capsys):
    assert main(["fit", "--print-example-csv"]) == 0
    path = tmp_path / "ex.csv"
    path.write_text(capsys.readouterr().out)
    assert main(["fit", str(path), "--r-max", "0.85", "--out", str(tmp_path / "o")]) == 0
    res = json.loads((tmp_path / "o" / "ex_fit.json").read_text())
    # perturbed data of the default grit (lam_min 0.25, D 1.0, r_max 0.85 mm)
    assert res["D"] == pytest.approx(1.0, abs=0.15)
    assert res["lam_min"] == pytest.approx(0.25, abs=0.05)
    assert res["rms_passing_percent"] < 1.0

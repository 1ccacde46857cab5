"""examples/oedometer.py and the `breakmat oedometer` command on coarse settings."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from breakmat.app.oedometer_cli import main as cli_main

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "oedometer.py"


def _load_example():
    spec = importlib.util.spec_from_file_location("example_oedometer", EXAMPLE)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_example_coarse(tmp_path, capsys):
    ex = _load_example()
    res = ex.main(tmp_path, coarse=True, progress=False)
    t = res.table
    assert (tmp_path / "oedometer_e_logp.png").stat().st_size > 0
    assert len(list(tmp_path.glob("oedometer_*.vtu"))) == len(t["step"])
    assert "peak sigma_v 690 MPa" in capsys.readouterr().out
    # K0 seating and oedometric straining keep sigma_h / sigma_v = k0 = 0.4 exactly (THEORY 3),
    # through breakage and unloading; the ring reaction measures it
    np.testing.assert_allclose(t["sigma_h_ring"] / t["sigma_v_platen"], 0.4, rtol=1e-9)
    # crushing: D rose, the void ratio fell, and unloading recovers only a little of it
    assert t["mean_D"][-1] > 1.8 and np.all(np.diff(t["mean_D"]) >= 0)
    i = int(np.argmax(t["sigma_v_platen"]))
    assert t["mean_e"][i] < t["mean_e"][-1] < t["mean_e"][0]


def test_example_with_linear_material(tmp_path):
    ex = _load_example()
    res = ex.main(
        tmp_path,
        coarse=True,
        progress=False,
        material={"model": "linear_elastic", "E": 80e6, "nu": 0.3, "p0": 1e3},
    )
    t = res.table
    nu = 0.3
    np.testing.assert_allclose(
        t["sigma_h_ring"][1:] / t["sigma_v_platen"][1:], nu / (1 - nu), rtol=1e-9
    )


def test_cli_runs_a_config(tmp_path, capsys):
    cfg = tmp_path / "lin.toml"
    cfg.write_text(
        '[material]\nmodel = "linear_elastic"\nE = 80e6\nnu = 0.3\n'
        "[mesh]\nnr = 2\nnz = 2\n"
        '[loading]\ncontrol = "displacement"\ntargets = [0.01, 0.0]\nsteps = [2, 1]\n'
        'spacing = "linear"\n'
    )
    out = tmp_path / "out"
    assert cli_main([str(cfg), "--out", str(out), "--no-progress"]) == 0
    text = capsys.readouterr().out
    assert f"wrote {out / 'oedometer.csv'}" in text and "4 VTU files" in text
    assert "3 steps" in text
    assert (out / "oedometer.pvd").exists()


def test_cli_bad_config_and_default_dump(tmp_path, capsys):
    cfg = tmp_path / "bad.toml"
    cfg.write_text("[mesh]\nnr = -2\n")
    assert cli_main([str(cfg), "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    assert "mesh.nr must be an integer >= 1" in capsys.readouterr().err
    assert cli_main(["--print-default-config"]) == 0
    assert 'model = "shen_liu_2019"' in capsys.readouterr().out


@pytest.mark.slow
def test_default_run_through_cli(tmp_path, capsys):
    assert cli_main(["--out", str(tmp_path), "--no-progress"]) == 0
    assert "peak sigma_v 690 MPa" in capsys.readouterr().out

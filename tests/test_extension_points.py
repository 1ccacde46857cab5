"""The extension points hold as docs/architecture.md says: a throwaway material whose initial
section is not ``[gradation]`` (``tests/toy_model.py``), registered from the test, runs through
``breakmat point``, ``breakmat oedometer`` and a sweep with nothing in ``fem/`` or
``breakmat/app/`` changed, and its results are those of its closed form."""

from __future__ import annotations

import numpy as np
import pytest
import toy_model

from breakmat import registry
from breakmat.app import cli, sweep
from breakmat.io.csvdata import read_columns

E, NU, N = 40e6, 0.25, 0.35
TOY = {"material": {"model": "toy_porous", "E": E, "nu": NU}, "porosity": {"n": N}}


@pytest.fixture
def toy():
    registry.register(toy_model.SPEC)
    yield toy_model.PorousElastic(E, NU)
    registry._REGISTERED.pop(toy_model.SPEC.name, None)


def _toml(path, sections: dict):
    from breakmat.io.toml import to_toml

    path.write_text(to_toml(sections, inline_tables=True))
    return path


def test_the_spec_satisfies_the_protocol(toy):
    assert isinstance(registry.get("toy_porous"), registry.MaterialSpec)
    assert "toy_porous" in registry.names()


def test_point_run_of_the_toy_model(toy, tmp_path, capsys):
    path = {"kind": "oedometer", "targets": [2e5, 5e4], "n_steps": 4, "spacing": "linear"}
    conf = _toml(tmp_path / "toy.toml", {**TOY, "path": path})
    assert cli.main(["-q", "point", str(conf), "--out", str(tmp_path / "pt"), "--no-progress"]) == 0
    t = read_columns(tmp_path / "pt" / "point.csv")
    M = toy.oedometric_modulus(N)
    # zero lateral strain: eps_v = sigma_v / M on loading and unloading alike (linear)
    np.testing.assert_allclose(t["eps_v"], t["sigma_v"] / M, rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(t["sigma_h"], toy.k0 * t["sigma_v"], rtol=1e-9, atol=1e-6)
    assert t["sigma_v"].max() == pytest.approx(2e5, rel=1e-12)
    np.testing.assert_array_equal(t["n"], N)
    assert (tmp_path / "pt" / "point_compression.png").is_file()
    assert not (tmp_path / "pt" / "point_gradation.png").exists()  # it has no gradation
    # a gradation option of the Shen-Liu model is refused by name
    bad = _toml(tmp_path / "bad.toml", {**TOY, "output": {"gradation_at": [1e5]}})
    capsys.readouterr()
    assert cli.main(["-q", "point", str(bad), "--out", str(tmp_path / "x")]) == 2
    assert "output.gradation_at does not apply to material.model = 'toy_porous'" in (
        capsys.readouterr().err
    )


def test_fe_oedometer_of_the_toy_model(toy, tmp_path):
    """A smooth ring under pressure: homogeneous, so the settlement is sigma H / M."""
    sections = {
        **TOY,
        "mesh": {"nr": 3, "nz": 3},
        "loading": {"targets": [1e5], "steps": [2], "spacing": "linear"},
        "solver": {"processes": 1},
        "output": {"vtu": False},
    }
    conf = _toml(tmp_path / "fe.toml", sections)
    assert cli.main(["-q", "oedometer", str(conf), "--out", str(tmp_path / "fe"), "--no-progress"]) == 0
    t = read_columns(tmp_path / "fe" / "oedometer.csv")
    M = toy.oedometric_modulus(N)
    np.testing.assert_allclose(t["axial_strain"], t["sigma_v_platen"] / M, rtol=1e-8)
    np.testing.assert_allclose(t["mean_n"], N, rtol=1e-14)
    np.testing.assert_allclose(t["lateral_ratio"][1:], toy.k0, rtol=1e-8)


def test_sweep_of_the_toy_model(toy, tmp_path):
    study = {
        "sweep": {"kind": "point", "mode": "grid", "parameters": {"porosity.n": [0.2, 0.5]}},
        "base": {
            **TOY,
            "path": {"kind": "oedometer", "targets": [1e5], "n_steps": 2, "spacing": "linear"},
        },
    }
    res = sweep.run_sweep(study, tmp_path, serial=True)
    assert [r["status"] for r in res.rows] == ["ok", "ok"]
    for r in res.rows:
        assert r["sigma_v_final_Pa"] == pytest.approx(1e5, rel=1e-12)
        assert r["n_final"] == pytest.approx(r["porosity.n"], rel=1e-14)  # its final_fields
    # the toy's columns, not the Shen-Liu model's
    assert res.columns == ["run", "porosity.n", "n_final", "sigma_v_final_Pa", "time_s", "status"]
    eps = [read_columns(tmp_path / "runs" / f"run_{i:04d}.csv")["eps_v"][-1] for i in (0, 1)]
    M = [toy.oedometric_modulus(n) for n in (0.2, 0.5)]
    np.testing.assert_allclose(eps, [1e5 / m for m in M], rtol=1e-9)


def test_a_study_of_two_models_has_the_columns_of_both(toy, tmp_path):
    """Each model's summary columns, once, in the models' order; NaN where a row's model has
    none (and in a failed run's row)."""
    study = {
        "sweep": {
            "kind": "point",
            "mode": "grid",
            "parameters": {"material.model": ["toy_porous", "shen_liu_2019"]},
        },
        "base": {**TOY, "path": {"kind": "oedometer", "targets": [1e5], "n_steps": 2}},
    }
    res = sweep.run_sweep(study, tmp_path, serial=True)
    assert res.columns == [
        "run", "material.model", "n_final", "sigma_f_Pa", "D_final", "e_final",
        "sigma_v_final_Pa", "time_s", "status",
    ]
    toy_row, sl_row = res.rows
    assert toy_row["status"] == "ok" and toy_row["n_final"] == pytest.approx(N, rel=1e-14)
    assert np.isnan(toy_row["sigma_f_Pa"]) and np.isnan(toy_row["D_final"])
    assert sl_row["status"] != "ok" and np.isnan(sl_row["n_final"])  # [porosity] is not its

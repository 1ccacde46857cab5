"""Parameter studies (breakmat.app.sweep): serial and Dask runs, failures recorded, summary.csv."""

from __future__ import annotations

import math

import numpy as np
import pytest

from breakmat import Parameters, breakage_stress
from breakmat.app import sweep

MATERIAL = {"E": 94.79e9, "nu": 0.09, "G_f": 77.91, "c_s": 3.0, "r_max": 0.85e-3, "e0": 0.8}


def point_study(**parameters):
    return {
        "sweep": {
            "kind": "point",
            "mode": "grid",
            "parameters": parameters or {"material.G_f": [40.0, 160.0], "gradation.D": [1.0, 2.0]},
        },
        "base": {
            "material": dict(MATERIAL),
            "gradation": {"lam_min": 0.25, "D": 1.0},
            "path": {"targets": [200e6], "n_steps": 8},
        },
    }


def _sigma_f(row):
    p = Parameters(**{**MATERIAL, "G_f": row["material.G_f"]})
    return float(breakage_stress(p, 0.25, row["gradation.D"], p.e0))


def test_serial_grid_of_point_runs(tmp_path):
    res = sweep.run_sweep(point_study(), tmp_path, serial=True)
    assert res.backend == "serial" and len(res.rows) == 4 and res.n_failed == 0
    combos = [(r["material.G_f"], r["gradation.D"]) for r in res.rows]
    assert combos == [(40.0, 1.0), (40.0, 2.0), (160.0, 1.0), (160.0, 2.0)]
    for r in res.rows:
        assert r["sigma_f_Pa"] == _sigma_f(r)  # the same function, the same inputs
        assert r["status"] == "ok"
        assert 2.0 < r["D_final"] <= 3.0 and 0.5 < r["e_final"] < 0.8
        assert r["sigma_v_final_Pa"] == pytest.approx(200e6, rel=1e-9)
    # tougher grains break later, and the breakage stress grows like G_f^(3/5)
    f = res.column("sigma_f_Pa")
    assert f[2] / f[0] == pytest.approx(4.0**0.6, rel=1e-12)
    rows = sweep.read_summary(tmp_path / "summary.csv")  # the stamp line is skipped
    assert (tmp_path / "summary.csv").read_text().startswith("# breakmat ")
    assert list(rows[0]) == [
        "run", "material.G_f", "gradation.D", "sigma_f_Pa", "D_final", "e_final",
        "sigma_v_final_Pa", "time_s", "status",
    ]
    assert [float(r["sigma_f_Pa"]) for r in rows] == list(f)
    assert sorted(p.name for p in (tmp_path / "runs").iterdir()) == [
        f"run_{i:04d}.csv" for i in range(4)
    ]
    assert not list(tmp_path.glob(".*.tmp"))


def test_a_failed_run_does_not_stop_the_study(tmp_path):
    study = point_study(**{"material.G_f": [-5.0, 80.0, 120.0]})
    res = sweep.run_sweep(study, tmp_path, serial=True)
    status = [r["status"] for r in res.rows]
    assert status[1:] == ["ok", "ok"]
    assert status[0].startswith("ValueError: material.G_f must lie in [1e-06, 1e+09]")
    assert math.isnan(res.rows[0]["sigma_f_Pa"]) and math.isnan(res.rows[0]["e_final"])
    rows = sweep.read_summary(tmp_path / "summary.csv")
    assert [r["status"] for r in rows] == status and rows[0]["e_final"] == "nan"
    assert not (tmp_path / "runs" / "run_0000.csv").exists()


def test_random_samples_are_reproducible_and_in_range():
    study = point_study()
    study["sweep"].update(
        mode="random",
        n_samples=5,
        seed=3,
        parameters={"material.G_f": [50.0, 100.0], "path.n_steps": [2, 4]},
    )
    a = sweep.load_config(study).samples()
    assert a == sweep.load_config(study).samples() and len(a) == 5
    assert all(50.0 <= s["material.G_f"] <= 100.0 for s in a)
    assert all(isinstance(s["path.n_steps"], int) and 2 <= s["path.n_steps"] <= 4 for s in a)
    study["sweep"]["seed"] = 4
    assert sweep.load_config(study).samples() != a


@pytest.mark.parametrize(
    "change, match",
    [
        ({"parameters": {"material.Gf": [1.0]}}, "'material.Gf' is not a parameter"),
        ({"parameters": {"G_f": [1.0]}}, "'G_f' is not a parameter"),
        ({"parameters": {"material.G_f": 3.0}}, "non-empty list"),
        ({"mode": "random"}, "n_samples must be an integer >= 1"),
        (
            {"mode": "random", "n_samples": 2, "parameters": {"material.G_f": [1.0, 2.0, 3.0]}},
            r"must be \[low, high\]",
        ),
        (
            {"mode": "random", "n_samples": 2, "parameters": {"material.G_f": [2.0, 1.0]}},
            "needs low < high",
        ),
        ({"n_samples": 2}, "applies to mode = 'random' only"),
        ({"kind": "fe"}, "sweep.kind must be one of"),
        ({"seeds": 1}, "unknown config key sweep.seeds"),
    ],
)
def test_bad_study_config(change, match):
    study = point_study()
    study["sweep"].update(change)
    with pytest.raises(ValueError, match=match):
        sweep.load_config(study)


def test_bad_base_and_sections():
    study = point_study()
    study["base"]["path"]["sigma_v"] = [1e6]  # the old spelling: `breakmat point` says targets
    with pytest.raises(
        ValueError, match=r"\[base\] of the point study: unknown config key path\.sigma_v"
    ):
        sweep.load_config(study)
    partial = point_study()
    del partial["base"]["material"]  # like `breakmat point`, only the keys that differ
    assert sweep.load_config(partial).kind == "point"
    with pytest.raises(ValueError, match=r"unknown sweep config section \[runs\]"):
        sweep.load_config({**point_study(), "runs": {}})
    bad = {"sweep": {"kind": "oedometer", "parameters": {"mesh.nr": [1]}}, "base": {"mesh": {}}}
    bad["base"]["mesh"]["nr"] = 0
    with pytest.raises(ValueError, match="mesh.nr must be an integer >= 1"):
        sweep.load_config(bad)


def test_tiny_oedometer_sweep_serial(tmp_path):
    from fem.run import run

    base = {
        "mesh": {"nr": 2, "nz": 2},
        "loading": {"targets": [300e6], "steps": 6},
        "output": {"vtu": False},
    }
    study = {
        "sweep": {"kind": "oedometer", "parameters": {"material.G_f": [60.0, 120.0]}},
        "base": base,
    }
    res = sweep.run_sweep(study, tmp_path, serial=True)
    assert [r["status"] for r in res.rows] == ["ok", "ok"]
    direct = run({**base, "material": {"G_f": 120.0}}, None, progress=False).table
    assert res.rows[1]["e_final"] == direct["mean_e"][-1]
    assert res.rows[1]["D_final"] == direct["mean_D"][-1]
    assert res.rows[0]["D_final"] > res.rows[1]["D_final"]  # weaker grains crush more
    table = (tmp_path / "runs" / "run_0001.csv").read_text().splitlines()
    # the stamp, the header with the units of an FE run's CSV, the rows
    assert table[0].startswith("# breakmat ") and "command: " in table[0]
    assert len(table) == 2 + 7 and table[1].startswith("step [-],control [Pa],settlement [m],")
    assert "mean_e [-]" in table[1] and "energy_work [J]" in table[1]


def test_cli(tmp_path, capsys, monkeypatch):
    with pytest.raises(SystemExit):
        sweep.main(["--help"])
    text = capsys.readouterr().out
    for opt in ("--out", "--scheduler", "--workers", "--serial", "--no-progress"):
        assert opt in text
    assert "[Pa]" in text and "[-]" in text
    assert sweep.main(["--print-example-config", "point"]) == 0
    example = capsys.readouterr().out
    assert sweep.load_config(example).kind == "point"
    study = tmp_path / "study.toml"
    study.write_text(
        example.replace("[40.0, 80.0, 160.0]", "[-1.0, 80.0]")
        .replace("[1.0, 2.0]", "[1.0]")
        .replace("n_steps = 40", "n_steps = 4")
    )
    monkeypatch.setattr(sweep, "have_dask", lambda: False)  # no Dask: serial by itself
    assert sweep.main([str(study), "--out", str(tmp_path / "o"), "--no-progress"]) == 0
    text = capsys.readouterr().out
    assert (
        "2 runs on serial: 1 ok, 1 failed" in text
        and "run 0: ValueError: material.G_f must lie in" in text
    )
    study.write_text(study.read_text().replace("[-1.0, 80.0]", "[-1.0]"))
    assert sweep.main([str(study), "--out", str(tmp_path / "o2"), "--no-progress"]) == 1
    assert sweep.main([str(tmp_path / "nope.toml"), "--out", str(tmp_path)]) == 2
    assert "does not exist" in capsys.readouterr().err
    with pytest.raises(ValueError, match="pip install 'breakmat\\[distributed\\]'"):
        sweep.run_sweep(study, tmp_path / "o3", scheduler="tcp://127.0.0.1:1")


def test_local_dask_cluster_equals_serial(tmp_path):
    pytest.importorskip("distributed")
    study = point_study(**{"material.G_f": [-1.0, 40.0, 160.0]})
    serial = sweep.run_sweep(study, tmp_path / "s", serial=True)
    dask = sweep.run_sweep(study, tmp_path / "d", n_workers=2)
    assert dask.backend == "dask LocalCluster (2 workers)"
    for a, b in zip(serial.rows, dask.rows, strict=True):
        for key in serial.columns:
            if key != "time_s":
                np.testing.assert_equal(a[key], b[key], err_msg=key)


def test_cli_without_a_study_runs_the_embedded_example(tmp_path, capsys):
    """No config: the example point study (G_f x D grid). sigma_f scales as G_f^(3/5), eq. (47)."""
    assert sweep.main(["--out", str(tmp_path / "o"), "--serial", "--no-progress"]) == 0
    assert "embedded example" in capsys.readouterr().out
    rows = sweep.read_summary(tmp_path / "o" / "summary.csv")
    assert len(rows) == 6 and all(r["status"] == "ok" for r in rows)
    by = {(float(r["material.G_f"]), float(r["gradation.D"])): r for r in rows}
    for D in (1.0, 2.0):
        ratio = float(by[(80.0, D)]["sigma_f_Pa"]) / float(by[(40.0, D)]["sigma_f_Pa"])
        assert ratio == pytest.approx(2.0**0.6, rel=1e-9)
        # breakage moves D up towards the ultimate gradation
        assert float(by[(80.0, D)]["D_final"]) > D


def test_run_one_threads_sets_the_default_of_the_run(monkeypatch):
    """The Dask workers call run_one(..., threads=1): the run's FE assembly then uses one
    thread (processes, one per core, already fill the cores)."""
    from fem.assembly import THREADS_ENV, default_threads

    monkeypatch.delenv(THREADS_ENV, raising=False)
    monkeypatch.setattr(sweep, "_point_run", lambda b, o: ({"D_final": default_threads(5)}, {}))
    assert sweep.run_one("point", {}, {}, threads=1)[0]["D_final"] == 1
    assert sweep.run_one("point", {}, {})[0]["D_final"] == 5
    assert default_threads(5) == 5  # the override ends with the run

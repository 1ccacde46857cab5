"""Issue 28, the edges a new user hit in the FE host: unloading to zero (the floor of the
Newton tolerance), displacement control's spacing, one range check of every length and load,
bounds of rtol and of the friction, the failing step's attempts in the Newton log, the files
of [measured] and --out. (The other edges are in ``tests/test_edges.py``.)"""

from __future__ import annotations

import codecs
import json

import numpy as np
import pytest
from fem_helpers import fe_config

from breakmat.app import cli
from breakmat.io import toml
from fem import config
from fem.run import run
from fem.solver import NewtonOptions, NewtonSolver

SMALL = fe_config(mesh=(3, 3))
LINEAR_SEATED = {"model": "linear_elastic", "E": 1e8, "nu": 0.3, "p0": 1e5}


def _cfg(**sections):
    return {**SMALL, **sections}


def _floor_binds(monkeypatch) -> list:
    """Record the force scales below the floor that the tolerance is asked for."""
    binds = []
    tolerance = NewtonSolver.tolerance

    def spy(self, scale):
        if scale < self.force_floor:
            binds.append(scale)
        return tolerance(self, scale)

    monkeypatch.setattr(NewtonSolver, "tolerance", spy)
    return binds


# ---------------------------------------------------------------------- unloading to zero


@pytest.mark.parametrize(
    "material",
    [pytest.param({}, id="shen_liu_2019"), LINEAR_SEATED],
    ids=lambda m: m.get("model", "shen_liu_2019"),
)
def test_unloading_to_zero_converges(material, monkeypatch):
    """Issue 28 item 1: the last step ended in 'residual 4.7e-17 N > rtol*scale + atol =
    7.2e-27 N'; with the floor (the seated force scale) it converges, and the floor binds
    only at the end, below the seating load."""
    binds = _floor_binds(monkeypatch)
    loading = {"targets": [20e6, 0.0], "steps": [5, 5], "spacing": "linear"}
    res = run(_cfg(loading=loading, **({"material": material} if material else {})), None)
    t = res.table
    assert t["control"][-1] == 0.0 and t["sigma_v_platen"][-1] == 0.0
    assert np.all(t["cuts"] == 0)
    solver = res.oedometer.solver
    assert solver.force_floor > 0 and binds  # the last steps need it
    assert all(s < solver.force_floor for s in binds)


def test_the_floor_is_the_seated_force_scale_and_leaves_the_default_run_alone(monkeypatch):
    """The mechanism: force_floor is |f_int| of the initial solution, the tolerance is rtol
    times max(scale, floor) plus atol, and in the default run (and a Coulomb ring under force
    control, a bonded ring) every scale lies above the floor: the results are those without
    it, bit for bit."""
    binds = _floor_binds(monkeypatch)
    res = run(None, None, progress=False)
    solver = res.oedometer.solver
    c0 = solver.initial(res.oedometer.state0)
    assert solver.force_floor == float(np.linalg.norm(c0.f_int)) > 0
    programme = {"targets": [100e6, 5e6], "steps": [6, 3]}
    for other in (
        {
            "boundary": {"wall": "coulomb", "wall_friction": 0.2},
            "loading": {"control": "force", **programme},
        },
        {"boundary": {"wall": "rough", "platen": "bonded"}, "loading": programme},
    ):
        run(other, None, progress=False)
    assert binds == []
    opt = solver.options
    assert solver.tolerance(0.0) == opt.rtol * solver.force_floor + opt.atol
    assert solver.tolerance(2 * solver.force_floor) == opt.rtol * 2 * solver.force_floor + opt.atol


def test_the_failing_steps_attempts_reach_the_newton_log(tmp_path):
    """Issue 28 item 19: the log's header promises 'error if failed'."""
    cfg = _cfg(loading={"targets": [20e6], "steps": [1]}, solver={"max_iter": 1, "max_cuts": 1})
    with pytest.raises(Exception, match="failed after 1 cuts"):
        run(cfg, tmp_path / "o", progress=False)
    lines = (tmp_path / "o" / "oedometer_newton.txt").read_text().splitlines()[1:]
    assert len(lines) == 2 and all(" False " in ln and "# NewtonFailure" in ln for ln in lines)


# ------------------------------------------------------------------- the loading programme


def test_displacement_control_defaults_to_linear_spacing(tmp_path):
    """Issue 28 item 2: not 'geometric spacing needs positive segment ends' after the size
    estimate."""
    loading = {"control": "displacement", "targets": [0.02, 0.01], "steps": [3, 2]}
    cfg = config.load(_cfg(loading=loading))
    assert cfg.spacing == "linear" and cfg.raw["loading"]["spacing"] == "linear"
    assert config.load(_cfg(loading={**loading, "spacing": "linear"})).raw == cfg.raw
    assert config.load({"loading": {"targets": [1e6], "steps": 3}}).spacing == "geometric"
    res = run(cfg, None, progress=False)
    assert res.table["axial_strain"][-1] == pytest.approx(0.01, rel=1e-12)


@pytest.mark.parametrize(
    "loading, match",
    [
        (
            {"control": "displacement", "targets": [0.02], "steps": 2, "spacing": "geometric"},
            r"loading.spacing = \"geometric\" .* loading.control = 'displacement' starts at 0",
        ),
        ({"targets": [20e6, 0.0], "steps": [2, 2]}, r"loading.spacing = .*loading.targets\[1\]"),
    ],
)
def test_geometric_spacing_is_checked_up_front(loading, match):
    with pytest.raises(ValueError, match=match):
        config.load(_cfg(loading=loading))


# ------------------------------------------------------------- ranges of lengths and loads


def test_one_range_check_of_lengths_and_loads():
    """The mechanism (breakmat.io.toml): every length in LENGTH_RANGE, every stress up to
    MAX_STRESS, the same limit as the point config's."""
    lo, hi = toml.LENGTH_RANGE
    assert toml.check_length(lo, "x") == lo and toml.check_length(hi, "x") == hi
    for bad in (0.0, -1.0, lo / 2, 2 * hi, 1e308, 1e-300):
        with pytest.raises(ValueError, match=r"x must lie in \[1e-06, 1000\] \(m"):
            toml.check_length(bad, "x")
    assert toml.check_stress(0.0, "s", zero=True) == 0.0
    assert toml.check_stress(toml.MAX_STRESS, "s") == toml.MAX_STRESS
    for bad, zero in ((0.0, False), (-1.0, True), (2 * toml.MAX_STRESS, True), (1e300, False)):
        with pytest.raises(ValueError, match=r"^s must be"):
            toml.check_stress(bad, "s", zero=zero)
    from breakmat.io.pointconfig import load_point

    with pytest.raises(ValueError, match=r"path.targets\[0\] must be <= 1e\+10"):
        load_point({"path": {"targets": [2e10]}})
    with pytest.raises(ValueError, match=r"loading.targets\[0\] must be <= 1e\+10"):
        config.load({"loading": {"targets": [2e10]}})


@pytest.mark.parametrize(
    "user, match",
    [
        ({"geometry": {"radius": 1e308}}, r"geometry.radius must lie in \[1e-06, 1000\]"),
        ({"geometry": {"radius": 1e-300}}, r"geometry.radius must lie in"),
        ({"geometry": {"height": 5e3}}, r"geometry.height must lie in"),
        (
            {"gradation": {"layers": [{"z_top": 1e308, "lam_min": 0.25, "D": 1.0}]}},
            r"gradation.layers\[0\].z_top must lie in",
        ),
        ({"loading": {"targets": [1e300]}}, r"loading.targets\[0\] must be <= 1e\+10"),
        (
            {"loading": {"control": "force", "targets": [1e11], "steps": [2]}},
            r"loading.targets\[0\] must be <= 1e\+10",
        ),
        (
            {"measured": {"gradation": [{"sigma_v": 1e300, "csv": "s.csv"}]}},
            r"measured.gradation\[0\].sigma_v must be <= 1e\+10",
        ),
        ({"solver": {"rtol": 1e10}}, r"solver.rtol must be <= 0.001"),
        (
            {"boundary": {"wall": "coulomb", "wall_friction": 1e308}},
            r"boundary.wall_friction must be <= 1000",
        ),
        (
            {"boundary": {"base": "coulomb", "base_friction": 1001.0}},
            r"boundary.base_friction must be <= 1000",
        ),
    ],
)
def test_lengths_loads_rtol_and_friction_are_bounded(tmp_path, capsys, user, match):
    """Issue 28 items 5, 6, 10 and 11: a message naming the key, before anything runs (no
    'a bug: please report it', no overflow warning, no partial folder)."""
    with pytest.raises(ValueError, match=match):
        config.load(user)
    path = tmp_path / "c.toml"
    path.write_text(config.to_toml(user))
    assert cli.main(["oedometer", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "report it" not in err and "Warning" not in err
    assert not (tmp_path / "o").exists()


def test_rtol_is_bounded_in_the_api_too():
    with pytest.raises(ValueError, match="rtol must be <= 0.001"):
        NewtonOptions(rtol=1.0)
    assert NewtonOptions(rtol=1e-3).rtol == 1e-3


# ---------------------------------------------------------------------- files and folders


@pytest.mark.parametrize(
    "data, what",
    [
        (codecs.BOM_UTF16_LE + "sigma_v_MPa,e\n1,0.7\n".encode("utf-16-le"), "is UTF-16 text"),
        (b"\x00\x01\x02binary", "is a binary file"),
        (None, "is a folder, not a CSV file"),
    ],
)
def test_measured_csv_is_named_with_what_it_is(tmp_path, capsys, data, what):
    """Issue 28 items 12 and 13 for breakmat oedometer."""
    if data is None:
        (tmp_path / "m.csv").mkdir()
    else:
        (tmp_path / "m.csv").write_bytes(data)
    (tmp_path / "c.toml").write_text('[measured]\ncsv = "m.csv"\n')
    assert cli.main(["oedometer", str(tmp_path / "c.toml"), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "m.csv" in err and what in err and "codec" not in err
    assert not (tmp_path / "o").exists()


def test_a_config_with_a_bom_is_read(tmp_path):
    """Issue 28 item 15."""
    path = tmp_path / "c.toml"
    path.write_bytes(codecs.BOM_UTF8 + b"[mesh]\nnr = 3\n")
    assert config.load(path).nr == 3


@pytest.mark.parametrize("out, what", [("", "--out is empty"), ("c.toml/sub", "lies under")])
def test_out_empty_or_under_a_file(tmp_path, capsys, monkeypatch, out, what):
    """Issue 28 items 17 and 18: refused before the size estimate, no word of kept steps."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "c.toml").write_text(config.to_toml(SMALL))
    assert cli.main(["oedometer", "c.toml", "--out", out]) == 2
    captured = capsys.readouterr()
    assert what in captured.err and "steps already finished" not in captured.err
    assert "run:" not in captured.out
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.toml"]


def test_plot_pngs_join_the_run_folders_manifest(tmp_path, capsys):
    """Issue 28, also: --overwrite of the next run removes the PNGs breakmat plot drew."""
    cfg = tmp_path / "c.toml"
    cfg.write_text(config.to_toml(_cfg(loading={"targets": [5e6], "steps": [3]})))
    out = tmp_path / "o"
    assert cli.main(["oedometer", str(cfg), "--out", str(out), "--no-plots"]) == 0
    assert cli.main(["plot", str(out / "oedometer.csv")]) == 0
    pngs = sorted(p.name for p in out.glob("*.png"))
    assert pngs
    manifest = json.loads((out / ".breakmat-manifest.json").read_text())
    assert set(pngs) <= set(manifest["files"]) and manifest["command"] == "breakmat oedometer"
    assert cli.main(["oedometer", str(cfg), "--out", str(out), "--no-plots", "--overwrite"]) == 0
    assert list(out.glob("*.png")) == []


def test_the_fe_measured_csv_shares_the_stress_limit(tmp_path):
    """Issue 28 item 11: one limit for the point and the FE measurements too."""
    from breakmat.app.oedometer_plots import read_measured

    path = tmp_path / "m.csv"
    path.write_text("sigma_v_GPa,e\n20,0.5\n")
    with pytest.raises(ValueError, match=r"stress must lie in \(0, 1e\+10\] Pa"):
        read_measured(path)

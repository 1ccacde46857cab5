"""Issue 28, the edges a new user hit outside the FE host: the one text-file reader, the output
folder's check, the plot of a shear run, constant_p's eps_s, the driver's checks of its
targets and its state, the breakage path near lam_min = 1, numbers in messages and sweeps that
own their folder. (The FE edges are in ``tests/fem/test_fem_edges.py``.)"""

from __future__ import annotations

import codecs
import re
import warnings

import numpy as np
import pytest

import breakmat as bm
from breakmat import driver
from breakmat.app import cli, sweep, sweep_config
from breakmat.io import runfolder, textfile, toml
from breakmat.io.pointconfig import load_point

MATERIAL = {"E": 94.79e9, "nu": 0.09, "G_f": 77.91, "c_s": 3.0, "r_max": 0.85e-3, "e0": 0.8}
SIEVE = "d_mm,passing_percent\n0.3,0\n0.6,10\n1.2,100\n"
MEASURED = "sigma_v_MPa,e\n1,0.79\n10,0.75\n"


def _err(capsys) -> str:
    return capsys.readouterr().err


def _material(shape=()):
    mat = bm.ShenLiu2019(bm.Parameters(**MATERIAL))
    return mat, mat.initial_state(shape, lam_min=0.25, D=1.0)


# ------------------------------------------------------------------ the one text-file reader

BAD_TEXT = [
    (codecs.BOM_UTF16_LE + "a,b\n".encode("utf-16-le"), "is UTF-16 text"),
    (codecs.BOM_UTF16_BE + "a,b\n".encode("utf-16-be"), "is UTF-16 text"),
    (codecs.BOM_UTF32_LE + "a,b\n".encode("utf-32-le"), "is UTF-32 text"),
    (b"\x7fELF\x02\x01\x01\x00\xff\xfe\x00", "is a binary file"),
    (bytes(range(1, 32)) * 3 + b"\xff\xfe", "is a binary file"),  # control bytes, not UTF-8
    (
        "d_mm,passing\n0.6,r\xe9sum\xe9\n".encode("latin-1"),
        r"is not UTF-8 text \(byte 18 is 0xe9\)",
    ),
]


@pytest.mark.parametrize("data, what", BAD_TEXT)
def test_the_reader_says_what_a_file_is_and_names_it(tmp_path, data, what):
    path = tmp_path / "data.csv"
    path.write_bytes(data)
    with pytest.raises(ValueError, match=what) as info:
        textfile.read_text(path, "sieve file", "CSV file")
    assert str(info.value).startswith(f"sieve file {str(path)!r} ")


def test_the_reader_names_a_folder_and_a_missing_file(tmp_path):
    (tmp_path / "sub").mkdir()
    with pytest.raises(ValueError, match=r"'.*sub' is a folder, not a CSV file"):
        textfile.read_text(tmp_path / "sub", "f", "CSV file")
    with pytest.raises(ValueError, match=r"'.*nope.csv' does not exist"):
        textfile.read_text(tmp_path / "nope.csv", "f", "CSV file")


def test_the_reader_drops_a_utf8_bom_and_translates_line_ends(tmp_path):
    path = tmp_path / "a.csv"
    path.write_bytes(codecs.BOM_UTF8 + b"a,b\r\n1,2\r3,4\n")
    assert textfile.read_text(path) == "a,b\n1,2\n3,4\n"
    assert textfile.read_text(path, newline="") == "a,b\r\n1,2\r3,4\n"
    assert textfile.describe("é,ü\n".encode()) is None  # UTF-8 text


@pytest.mark.parametrize("data, what", BAD_TEXT[:1] + BAD_TEXT[3:4])
def test_measured_and_sieve_csv_of_a_point_config_name_the_file(tmp_path, data, what):
    """Issue 28 item 12: a UTF-16 or binary [measured] csv named, with what it is."""
    (tmp_path / "m.csv").write_bytes(data)
    (tmp_path / "s.csv").write_bytes(data)
    for table in ('csv = "m.csv"', '[[measured.gradation]]\nsigma_v = 1e6\ncsv = "s.csv"'):
        cfg = tmp_path / "c.toml"
        cfg.write_text(f"[measured]\n{table}\n")
        with pytest.raises(ValueError, match=what) as info:
            load_point(cfg)
        assert str(tmp_path) in str(info.value)


def test_a_folder_where_a_file_belongs_is_called_a_folder(tmp_path, capsys):
    """Issue 28 item 13: fit, plot and [measured] csv."""
    (tmp_path / "d.csv").mkdir()
    assert cli.main(["fit", str(tmp_path / "d.csv"), "--out", str(tmp_path / "o")]) == 2
    assert "d.csv' is a folder, not a CSV file" in _err(capsys)
    assert cli.main(["plot", str(tmp_path / "d.csv")]) == 2
    assert "d.csv' is a folder, not a CSV file" in _err(capsys)
    (tmp_path / "c.toml").write_text('[measured]\ncsv = "d.csv"\n')
    with pytest.raises(ValueError, match="measured.csv: file .*d.csv' is a folder"):
        load_point(tmp_path / "c.toml")
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(
    "data, what",
    [
        (b"", "is empty"),
        (b"# a comment\n\n", "holds only comment lines"),
        *BAD_TEXT[:1],
        BAD_TEXT[3],
    ],
)
def test_plot_of_a_file_that_is_no_table_says_what_it_is(tmp_path, capsys, data, what):
    """Issue 28 item 14."""
    path = tmp_path / "r.csv"
    path.write_bytes(data)
    assert cli.main(["plot", str(path)]) == 2
    err = _err(capsys)
    assert err.startswith(f"error: results file {str(path)!r} ") and what in err
    assert "neither a point run" not in err


def test_toml_with_a_utf8_bom_is_read(tmp_path, capsys):
    """Issue 28 item 15: the BOM handled in the one TOML reader (files and text)."""
    assert toml.loads("\ufeff[path]\nn_steps = 3\n", "<t>") == {"path": {"n_steps": 3}}
    cfg = tmp_path / "c.toml"
    cfg.write_bytes(codecs.BOM_UTF8 + b'[path]\nkind = "isotropic"\ntargets = [1e6]\nn_steps = 3\n')
    assert load_point(cfg).kind == "isotropic"
    study = tmp_path / "s.toml"
    study.write_bytes(codecs.BOM_UTF8 + sweep.EXAMPLE_POINT_TOML.encode())
    assert sweep.load_config(study).kind == "point"
    assert cli.main(["point", str(cfg), "--out", str(tmp_path / "p"), "--no-progress"]) == 0


# ------------------------------------------------------------------------ the output folder


def test_output_folder_refuses_empty_a_file_and_under_a_file(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text("")
    assert runfolder.output_folder(tmp_path / "new" / "deep") == tmp_path / "new" / "deep"
    for bad, what in (("", "is empty"), ("  ", "is empty"), (f, "exists and is not a folder")):
        with pytest.raises(ValueError, match=what):
            runfolder.output_folder(bad, "--out")
    with pytest.raises(
        ValueError, match=r"--out '.*s.toml/sub/x' lies under '.*s.toml', which is a"
    ):
        runfolder.output_folder(f / "sub" / "x", "--out")
    with pytest.raises(ValueError, match="is empty"), runfolder.RunFolder("", "test"):
        pass


@pytest.mark.parametrize(
    "command",
    [
        ["point", "--no-progress"],
        ["fit", "SIEVE"],
        ["figures", "--coarse", "--no-progress"],
        ["calibrate"],
        ["plot", "PLOT"],
        ["sweep", "--serial", "--no-progress"],
    ],
)
def test_out_empty_or_under_a_file_is_refused(tmp_path, capsys, monkeypatch, command):
    """Issue 28 items 17 and 18 (the FE command: tests/fem/test_fem_edges.py)."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "sieve.csv").write_text(SIEVE)
    (tmp_path / "point.csv").write_text("# x\nstep [-],sigma_v [Pa],e [-]\n0,1e6,0.7\n1,2e6,0.6\n")
    (tmp_path / "s.toml").write_text("")
    before = sorted(p.name for p in tmp_path.iterdir())
    argv = [{"SIEVE": "sieve.csv", "PLOT": "point.csv"}.get(a, a) for a in command]
    for out, what in (
        ("", "--out is empty"),
        ("s.toml/sub", "lies under 's.toml', which is a file"),
    ):
        assert cli.main([*argv, "--out", out]) == 2
        err = _err(capsys)
        assert err.startswith("error: ") and what in err, err
        assert "[Errno" not in err and "steps already finished" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == before


# --------------------------------------------------------------------- breakmat plot, shear


SHEAR = '[path]\nkind = "{kind}"\ntargets = [0.02]\n{p} = 5e6\nn_steps = 6\n'


@pytest.mark.parametrize("kind", ["triaxial", "undrained", "constant_p"])
def test_plot_of_a_shear_run_draws_the_shear_figure(tmp_path, capsys, kind):
    """Issue 28 item 3: not the oedometer figures (compression to 1e-16 MPa)."""
    cfg = tmp_path / "c.toml"
    cfg.write_text(SHEAR.format(kind=kind, p="p" if kind == "constant_p" else "sigma_c"))
    out = tmp_path / "run"
    assert cli.main(["point", str(cfg), "--out", str(out), "--no-progress"]) == 0
    drawn = sorted(p.name for p in out.glob("*.png"))
    assert drawn == ["point_energy.png", "point_shear.png"]
    capsys.readouterr()
    again = tmp_path / "again"
    assert cli.main(["plot", str(out / "point.csv"), "--out", str(again)]) == 0
    assert sorted(p.name for p in again.glob("*.png")) == drawn
    assert "note:" not in capsys.readouterr().out  # the cone from the run's config
    (out / "point_config.toml").unlink()
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no legend warning without the cone
        assert cli.main(["plot", str(out / "point.csv"), "--out", str(again)]) == 0
    assert "the cone q = M p is not drawn" in capsys.readouterr().out


# ------------------------------------------------------------------------- constant_p's eps_s


def test_constant_p_targets_eps_s_the_tables_column():
    """Issue 28 item 4: one definition, eps_s = (2/3)(eps_a - eps_r) = sqrt(2/3)|dev eps|."""
    mat, st = _material()
    _, st = driver.isotropic(mat, st, p_max=[5e6], n_steps=5)
    table, end = driver.constant_p(mat, st, eps_s=[0.01], n_steps=5)
    assert table["eps_s"][-1] == pytest.approx(0.01, rel=1e-9)
    strain = -np.asarray(end.strain)
    eps_a, eps_r = strain[mat.layout.axial], strain[[i for i in range(3) if i != mat.layout.axial]]
    assert eps_r[0] == pytest.approx(eps_r[1], rel=1e-9)
    assert 2.0 / 3.0 * (eps_a - eps_r[0]) == pytest.approx(0.01, rel=1e-9)
    with pytest.warns(DeprecationWarning, match="eps_s"):
        old, _ = driver.constant_p(mat, st, eps_q=[0.01], n_steps=5)
    assert all(np.array_equal(old[k], table[k]) for k in table)  # the same quantity
    with pytest.raises(TypeError, match="not both"):
        driver.constant_p(mat, st, eps_s=[0.01], eps_q=[0.01])


def test_point_help_defines_eps_s_as_the_code_does(capsys):
    assert cli.main(["point", "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "eps_s = (2/3)(eps_a - eps_r)" in text and "eps_q" not in text


# ------------------------------------------------------------------------------ the driver


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda m, s: driver.oedometer(m, s, sigma_v=[]), "sigma_v must hold at least one"),
        (lambda m, s: driver.oedometer(m, s, sigma_v=[[1e6, 2e6]]), "1-D list"),
        (lambda m, s: driver.oedometer(m, s, eps_v=[]), "eps_v must hold at least one"),
        (lambda m, s: driver.isotropic(m, s, []), "p_max must hold at least one"),
        (lambda m, s: driver.k0_path(m, s, np.ones((2, 2)) * 1e6), "1-D list"),
        (lambda m, s: driver.triaxial(m, s, [], sigma_c=1e6), "eps_a must hold at least one"),
        (lambda m, s: driver.triaxial(m, s, [0.01], sigma_c=[1e6, 2e6]), "sigma_c must be one"),
        (lambda m, s: driver.undrained(m, s, [[0.01]]), "1-D list"),
        (lambda m, s: driver.constant_p(m, s, []), "eps_s must hold at least one"),
        (lambda m, s: driver.mixed(m, s, "eeee", np.zeros((0, 4))), "n_steps >= 1"),
    ],
)
def test_driver_targets_are_checked(call, match):
    """Issue 28 item 20: no 'need at least one array to concatenate' or 'ambiguous'."""
    mat, st = _material()
    with pytest.raises(ValueError, match=match):
        call(mat, st)


@pytest.mark.parametrize("path", [driver.oedometer, driver.isotropic, driver.k0_path])
def test_driver_needs_one_point(path):
    mat, st = _material((5,))
    with pytest.raises(ValueError, match=r"one material point: .*shape \(4,\); got a state of"):
        path(mat, st, [1e6], n_steps=2)


def test_breakage_path_near_a_uniform_gradation():
    """Issue 28 item 20: lam_min = 0.99 is accepted, and its table is as exact as the direct
    evaluation it is checked against; closer to 1 a ValueError names the start."""
    from breakmat.models.shen_liu_2019.breakage import NOISE_CEILING, _node_values

    path = bm.breakage_path(0.99, 1.5)
    assert path.end == "D=3" and path.t.size < 1000
    mids = 0.5 * (path.t[1:] + path.t[:-1])
    pt = path.at(mids)
    exact = _node_values(pt.L, pt.D)
    assert np.max(np.abs(pt.Q / exact["Q"] - 1)) < 10 * NOISE_CEILING
    with pytest.raises(ValueError, match=r"lam_min = 0.9999, D = 1.0 cannot be tabulated"):
        bm.breakage_path(0.9999, 1.0)


# ----------------------------------------------------------------------- numbers in messages


def test_messages_show_numbers_not_numpy_reprs(tmp_path):
    """Issue 28 item 16."""
    sieve = tmp_path / "s.csv"
    sieve.write_text("d_mm,passing_percent\n0.3,0\n0.6,10\n0.6,20\n1.2,100\n")
    from breakmat.io.csvdata import read_sieve_csv

    with pytest.raises(ValueError, match="the diameter 0.6 mm appears twice"):
        read_sieve_csv(sieve)
    params = bm.Parameters(**MATERIAL)
    calls = [
        lambda: bm.bulk_modulus(params, 1e6, 0.25, 1.0, np.array([0.5, -1.0])),
        lambda: bm.bulk_modulus(params, np.array([-1.0]), 0.25, 1.0, 0.5),
        lambda: bm.breakage_stress(params, 0.25, 1.0, np.array([-1.0, -2.0])),
        lambda: bm.yield_function(params, np.array([-1.0]), 0.25, 1.0, 0.5),
        lambda: bm.fit_sieve([0.6, 0.6, 1.2], [10.0, 20.0, 100.0], unit="percent"),
        lambda: driver.oedometer(*_material(), sigma_v=np.array([1e6, -1.0])),
        lambda: driver.triaxial(*_material(), eps_a=np.array([0.1, 1.5]), sigma_c=1e6),
    ]
    for call in calls:
        with pytest.raises(ValueError) as info:
            call()
        assert "np." not in str(info.value) and "array(" not in str(info.value), info.value
        assert re.search(r"-?\d", str(info.value))


# --------------------------------------------------------------------------------- sweeps


def _study(values):
    return (
        '[sweep]\nkind = "point"\n[sweep.parameters]\n'
        f'"material.G_f" = {values}\n'
        "[base.path]\ntargets = [50e6]\nn_steps = 3\n"
    )


def test_a_sweep_owns_its_folder(tmp_path, capsys):
    """Issue 28 item 7: a second study into the folder is refused; --overwrite removes exactly
    the first one's files (its run_0002, run_0003 too)."""
    first, second = tmp_path / "a.toml", tmp_path / "b.toml"
    first.write_text(_study([40.0, 60.0, 80.0, 100.0]))
    second.write_text(_study([50.0, 70.0]))
    out = tmp_path / "o"
    assert sweep.main([str(first), "--out", str(out), "--serial", "--no-progress"]) == 0
    assert sorted(p.name for p in (out / "runs").iterdir()) == [
        f"run_{i:04d}.csv" for i in range(4)
    ]
    (out / "mine.txt").write_text("not the study's")
    summary = (out / "summary.csv").read_text()
    assert sweep.main([str(second), "--out", str(out), "--serial", "--no-progress"]) == 2
    assert "--overwrite" in _err(capsys) and (out / "summary.csv").read_text() == summary
    argv = [str(second), "--out", str(out), "--serial", "--no-progress", "--overwrite"]
    assert sweep.main(argv) == 0
    assert sorted(p.name for p in (out / "runs").iterdir()) == ["run_0000.csv", "run_0001.csv"]
    assert len(sweep.read_summary(out / "summary.csv")) == 2 and (out / "mine.txt").is_file()


def test_a_study_without_a_manifest_is_not_written_over(tmp_path, capsys):
    out = tmp_path / "old"
    (out / "runs").mkdir(parents=True)
    (out / "runs" / "run_0003.csv").write_text("x")
    study = tmp_path / "a.toml"
    study.write_text(_study([40.0]))
    assert sweep.main([str(study), "--out", str(out), "--serial", "--no-progress"]) == 2
    assert "without a manifest" in _err(capsys)
    assert sorted(p.name for p in out.rglob("*")) == ["run_0003.csv", "runs"]


def test_a_sweep_prints_its_size_and_estimated_time_and_has_a_limit(tmp_path, capsys, monkeypatch):
    """Issue 28 item 8 (the limit lowered from MAX_RUNS = 10,000 to 3 here)."""
    monkeypatch.setattr(sweep_config, "MAX_RUNS", 3)
    study = tmp_path / "a.toml"
    study.write_text(_study([40.0, 60.0, 80.0, 100.0]))
    assert sweep.main([str(study), "--out", str(tmp_path / "o"), "--serial"]) == 2
    err = _err(capsys)
    assert "the study has 4 runs, more than 3" in err and "--force" in err
    assert not (tmp_path / "o").exists()
    assert sweep.main([str(study), "--out", str(tmp_path / "o"), "--serial", "--force"]) == 0
    out = capsys.readouterr().out
    assert "sweep: 4 point runs; on serial" in out
    assert re.search(r"the first run took .*: about .* for the 4 runs", out)


def test_a_bad_scheduler_or_workers_count_leaves_no_folder(tmp_path, capsys):
    """Issue 28 item 9."""
    pytest.importorskip("distributed")
    out = tmp_path / "o"
    assert sweep.main(["--scheduler", "foo", "--out", str(out)]) == 2
    assert "--scheduler 'foo' is not a scheduler address" in _err(capsys)
    assert sweep.main(["--workers", "0", "--out", str(out)]) == 2
    assert "--workers must be an integer >= 1; got 0" in _err(capsys)
    assert not out.exists()
    with pytest.raises(ValueError, match="scheduler 'foo'"):
        sweep.run_sweep(sweep.EXAMPLE_POINT_TOML, out, scheduler="foo")
    assert not out.exists()


def test_run_folder_files_in_a_subfolder(tmp_path):
    """The manifest names files in subfolders; --overwrite and the clean-up after bad input
    remove them with the subfolders they leave empty, and nothing outside the folder."""
    out = tmp_path / "o"
    with runfolder.RunFolder(out, "test") as folder:
        (out / "runs").mkdir()
        folder.add_all([out / "summary.csv", out / "runs" / "run_0000.csv"])
        (out / "runs" / "run_0000.csv").write_text("x")
        with pytest.raises(ValueError, match="is not in the run's folder"):
            folder.add(tmp_path / "elsewhere.csv")
    assert not out.exists()  # nothing kept: bad input leaves no folder
    with runfolder.RunFolder(out, "test") as folder:
        (out / "runs").mkdir()
        folder.add(out / "runs" / "run_0000.csv").write_text("x")
        folder.keep()
    assert folder.files == ["runs/run_0000.csv"]
    with runfolder.RunFolder(out, "again", overwrite=True):
        assert not (out / "runs").exists()


def test_plot_of_a_partial_table_names_the_missing_column(tmp_path, capsys):
    path = tmp_path / "p.csv"
    path.write_text("sigma_v [Pa],e [-]\n1e6,0.7\n2e6,0.6\n")
    assert cli.main(["plot", str(path)]) == 2
    err = _err(capsys)
    assert "is not the whole of a point run's table: it has no column 'step'" in err

"""Output you can trust (issue 14): units in every CSV header, the load and the units in every
VTU, a provenance stamp at the head of every results CSV that every reader skips."""

from __future__ import annotations

import meshio
import numpy as np
import pytest
from fem_helpers import interrupt_after

import breakmat
from breakmat.app import cli
from breakmat.io.csvdata import read_columns
from breakmat.io.stamp import comment_line, leading_comments
from fem import oedometer as oedo
from fem.output import INFO_ARRAY, read_pvd, read_response_csv, read_vtu_info
from fem.run import run
from fem.walls import PLATENS

LINEAR = {
    "material": {"model": "linear_elastic", "E": 80e6, "nu": 0.3, "p0": 2e3},
    "mesh": {"nr": 2, "nz": 2},
    # loads, unloads and reloads: the load is not monotone
    "loading": {"control": "pressure", "targets": [1e6, 2e5, 1.5e6], "steps": [3, 2, 2]},
}
STRAIN = {
    **LINEAR,
    "loading": {
        "control": "displacement",
        "targets": [0.01, 0.002],
        "steps": 2,
        "spacing": "linear",
    },
}


def _lines(path):
    return path.read_text(encoding="utf-8").splitlines()


def _header(path):
    lines = _lines(path)
    return lines[leading_comments(lines)].split(",")


# ------------------------------------------------------------------ units in the CSV header


def test_every_column_of_the_fe_csv_is_named_with_its_unit(tmp_path):
    res = run(LINEAR, tmp_path, progress=False)
    header = _header(res.files["csv"])
    assert all(h.endswith("]") and " [" in h for h in header), header
    assert header[:13] == [
        "step [-]",
        "control [Pa]",
        "settlement [m]",
        "axial_strain [-]",
        "F_platen [N]",
        "F_base [N]",
        "F_ring [N]",
        "sigma_v_platen [Pa]",
        "sigma_v_base [Pa]",
        "sigma_h_ring [Pa]",
        "tau_ring [Pa]",
        "sigma_v_mean [Pa]",
        "lateral_ratio [-]",
    ]
    # the material's fields with the units of its output_units, the fraction that has lost
    # ellipticity, the energies in J
    assert header[-6:] == [
        "mean_p [Pa]",
        "mean_q [Pa]",
        "mean_K [Pa]",
        "non_elliptic [-]",
        "energy_work [J]",
        "energy_stored [J]",
    ]
    # the table has the same names as the CSV read back, and its units
    assert list(res.table) == [h.split(" [")[0] for h in header]
    assert [f"{k} [{res.units[k]}]" for k in res.table] == header
    for reader in (read_columns, read_response_csv):
        back = reader(res.files["csv"])
        assert list(back) == list(res.table)
        for k, col in res.table.items():
            np.testing.assert_array_equal(back[k], col, err_msg=k)


def test_the_control_column_says_its_unit_in_each_mode(tmp_path):
    strain = run(STRAIN, tmp_path / "d", progress=False)
    assert _header(strain.files["csv"])[1] == "control [-]"  # the axial strain
    np.testing.assert_array_equal(strain.table["control"], strain.table["axial_strain"])
    stress = run(LINEAR, tmp_path / "p", progress=False)
    assert _header(stress.files["csv"])[1] == "control [Pa]"  # the platen stress
    np.testing.assert_array_equal(stress.table["control"], stress.table["sigma_v_platen"])


@pytest.mark.parametrize("wall", ["smooth", "rough", "coulomb"])
@pytest.mark.parametrize("control", sorted(PLATENS))
def test_one_declaration_names_the_unit_of_every_response_column(control, wall):
    """A column of Oedometer.response() without a unit in response_units() fails here, and so
    does a platen without the unit of its control value, in every control mode and wall."""
    target = 0.01 if control == "displacement" else 1e5
    loading = {"control": control, "targets": [target], "steps": 1, "spacing": "linear"}
    oed = oedo.build({**LINEAR, "boundary": {"wall": wall}, "loading": loading})
    units = oed.response_units()
    assert list(units)[:2] == ["step", "control"]
    assert list(oed.response(oed.initial())) + ["newton_iterations", "cuts"] == list(units)[1:]
    assert all(isinstance(u, str) and u for u in units.values()), units
    assert units["control"] == ("-" if control == "displacement" else "Pa")
    assert list(units)[1:13] == list(oedo.RESPONSE_ORDER)[1:]  # every oedometer column


# ------------------------------------------------------------------ the VTU: load, step, units


def test_each_vtu_carries_its_step_its_load_and_the_units(tmp_path):
    res = run(LINEAR, tmp_path, progress=False)
    entries = read_pvd(res.files["pvd"])
    times = [t for t, _ in entries]
    # the PVD time is the step index: strictly increasing although the load goes down and up
    assert times == list(range(len(res.table["step"])))
    load = res.table["control"]
    assert np.any(np.diff(load) < 0) and np.any(np.diff(load) > 0)
    for t, path in entries:
        m = meshio.read(path)  # the field data read back with meshio itself
        assert set(m.field_data) >= {"step", "load", "sigma_v_platen", INFO_ARRAY}
        info = read_vtu_info(path)
        step = int(t)
        assert info["step"] == step
        assert info["load"] == load[step]  # exact: written with repr
        for k in ("sigma_v_platen", "axial_strain", "mean_p", "energy_work"):
            assert info[k] == res.table[k][step], k
        units = info["units"]
        arrays = [*m.point_data, *m.cell_data, *(k for k in m.field_data if k != INFO_ARRAY)]
        assert set(units) == set(arrays)  # a unit for every point, cell and field array
        assert units["displacement"] == "m" and units["sigma_zz"] == "Pa"
        assert units["p"] == "Pa" and units["K"] == "Pa" and units["load"] == "Pa"
        assert units["axial_strain"] == "-" and units["energy_work"] == "J"
        conv = info["conventions"]
        assert "tension positive" in conv["stress"]
        assert (
            "compression positive" in conv["invariants"]
            and "p = -tr(sigma)/3" in conv["invariants"]
        )
        assert conv["units"].startswith("SI")
    strain = run(STRAIN, tmp_path / "d", progress=False)
    info = read_vtu_info(strain.files["vtu"][-1])
    assert info["units"]["load"] == "-" and info["load"] == pytest.approx(0.002)


# ------------------------------------------------------------------ the provenance stamp


def test_the_fe_csv_starts_with_the_stamp_and_readers_skip_it(tmp_path, capsys):
    res = run(LINEAR, tmp_path / "run", progress=False, command_line=["breakmat", "x", "y z"])
    first = _lines(res.files["csv"])[0]
    assert first.startswith(f"# breakmat {breakmat.__version__}, git ")
    assert first.endswith(", command: breakmat x 'y z'")
    assert len(read_response_csv(res.files["csv"])["step"]) == len(res.table["step"])
    assert cli.main(["plot", str(res.files["csv"]), "--out", str(tmp_path / "png")]) == 0
    assert len(list((tmp_path / "png").glob("*.png"))) >= 2


def test_the_cli_stamps_its_command_line(tmp_path):
    out = tmp_path / "fe"
    cfg = tmp_path / "lin.toml"
    cfg.write_text(
        '[material]\nmodel = "linear_elastic"\nE = 80e6\nnu = 0.3\np0 = 2e3\n[mesh]\nnr = 2\n'
        'nz = 2\n[loading]\ncontrol = "pressure"\ntargets = [1e6]\nsteps = [2]\n'
    )
    assert cli.main(["-q", "oedometer", str(cfg), "--out", str(out), "--no-plots"]) == 0
    stamp = _lines(out / "oedometer.csv")[0]
    assert stamp.startswith("# breakmat ") and f"command: breakmat oedometer {cfg} --out" in stamp
    assert cli.main(["-q", "point", "--out", str(tmp_path / "p"), "--no-progress"]) == 0
    point = _lines(tmp_path / "p" / "point.csv")
    assert point[0].startswith("# breakmat ") and point[0].endswith(
        "command: breakmat point --out " + str(tmp_path / "p") + " --no-progress"
    )
    assert point[1].startswith("step [-],")
    assert read_columns(tmp_path / "p" / "point.csv")["sigma_v"].size == len(point) - 2
    assert cli.main(["-q", "plot", str(tmp_path / "p" / "point.csv")]) == 0


def test_a_comment_stays_one_line():
    assert comment_line("a\nb\r\nc") == "# a b c\n"


def test_resume_keeps_the_stamp_and_the_data_lines_equal_an_uninterrupted_run(tmp_path):
    ref = run(LINEAR, tmp_path / "ref", progress=False)
    out = tmp_path / "run"

    stop = interrupt_after(3)

    with pytest.raises(KeyboardInterrupt):
        run(LINEAR, out, progress=False, checkpoint=True, on_step=stop)
    stamp = _lines(out / "oedometer.csv")[0]
    res = run(LINEAR, out, progress=False, resume=True, command_line=["again"])
    lines = _lines(res.files["csv"])
    assert lines[0] == stamp  # the interrupted run's stamp stays first
    assert lines[1].startswith("# resumed: breakmat ") and lines[1].endswith("command: again")
    ref_lines = _lines(ref.files["csv"])
    # byte for byte, but for the stamps
    assert lines[leading_comments(lines) :] == ref_lines[leading_comments(ref_lines) :]
    # the VTU files too: the field data (load, response, units) is the same
    assert [p.name for p in res.files["vtu"]] == [p.name for p in ref.files["vtu"]]
    for a, b in zip(res.files["vtu"], ref.files["vtu"], strict=True):
        assert a.read_bytes() == b.read_bytes(), a.name


# ------------------------------------------------------------------ files of an older breakmat


def _old_format(path):
    """Rewrite a CSV as breakmat wrote it before the units: no stamp, names with suffixes."""
    lines = _lines(path)
    lines = lines[leading_comments(lines) :]
    old = {"settlement": "settlement_m", "sigma_v_platen": "sigma_v_platen_Pa"}
    names = [h.split(" [")[0] for h in lines[0].split(",")]
    lines[0] = ",".join(old.get(n, n) for n in names)
    path.write_text("\n".join(lines) + "\n")


def test_resume_of_an_old_format_csv_is_refused_by_name(tmp_path, capsys):
    stop = interrupt_after(2)

    with pytest.raises(KeyboardInterrupt):
        run(LINEAR, tmp_path, progress=False, checkpoint=True, on_step=stop)
    _old_format(tmp_path / "oedometer.csv")
    with pytest.raises(ValueError, match=r"oedometer\.csv.*older breakmat.*rerun.*--overwrite"):
        run(LINEAR, tmp_path, progress=False, resume=True)
    capsys.readouterr()
    assert cli.main(["oedometer", "--out", str(tmp_path), "--resume", "--no-plots"]) == 2
    err = capsys.readouterr().err
    assert "oedometer.csv" in err and "older breakmat" in err and "Traceback" not in err


def test_plot_of_an_old_format_csv_says_rerun(tmp_path, capsys):
    res = run(LINEAR, tmp_path, progress=False)
    _old_format(res.files["csv"])
    assert cli.main(["plot", str(res.files["csv"])]) == 2
    err = capsys.readouterr().err
    assert "older breakmat" in err and "rerun" in err


def test_a_resumed_run_interrupted_before_its_checkpoint_resumes_again(tmp_path):
    """The resumed run's stamp changes the CSV's comments, not what the checkpoint's digest
    covers: killed between its first CSV row and its checkpoint, it resumes again."""
    ref = run(LINEAR, None, progress=False)
    out = tmp_path / "run"

    stop = interrupt_after(2)

    with pytest.raises(KeyboardInterrupt):
        run(LINEAR, out, progress=False, checkpoint=True, on_step=stop)
    saved = (out / "oedometer_checkpoint.npz").read_bytes()

    def kill(step, committed, oed):  # the step-2 checkpoint back: the CSV one row ahead
        (out / "oedometer_checkpoint.npz").write_bytes(saved)
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run(LINEAR, out, progress=False, resume=True, on_step=kill)
    res = run(LINEAR, out, progress=False, resume=True)
    assert res.resumed_from == 2
    lines = _lines(out / "oedometer.csv")
    assert [line.startswith("# resumed: ") for line in lines[:3]] == [False, True, True]
    for k, col in ref.table.items():
        np.testing.assert_array_equal(read_response_csv(out / "oedometer.csv")[k], col, err_msg=k)


def test_a_refused_resume_leaves_the_csv_as_it_was(tmp_path):
    stop = interrupt_after(3)

    with pytest.raises(KeyboardInterrupt):
        run(LINEAR, tmp_path, progress=False, checkpoint=True, on_step=stop)
    before = (tmp_path / "oedometer.csv").read_bytes()
    vtu = tmp_path / "oedometer_0001.vtu"
    vtu.write_bytes(vtu.read_bytes()[:100])
    with pytest.raises(ValueError, match=r"oedometer_0001\.vtu.*differs"):
        run(LINEAR, tmp_path, progress=False, resume=True)
    assert (tmp_path / "oedometer.csv").read_bytes() == before  # no "# resumed" line

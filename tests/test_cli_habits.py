"""CLI habits a user expects (issue 14): --version, -q, a usage error for a bare command, one
error line with status 1 for errors of the machine, one run per output folder, and no progress
bar in a log file."""

from __future__ import annotations

import errno
import subprocess
import sys

import pytest

import breakmat
from breakmat.app import cli

TINY_FE = "[mesh]\nnr = 2\nnz = 2\n[loading]\ntargets = [1e6]\nsteps = [3]\n[output]\nvtu = false\n"


def test_version(capsys):
    assert cli.main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"breakmat {breakmat.__version__}"


def test_bare_command_is_a_usage_error(capsys):
    assert cli.main([]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: no command given") and "usage: breakmat" in err


def test_quiet_keeps_stdout_empty(tmp_path, capsys):
    assert cli.main(["-q", "point", "--out", str(tmp_path / "p"), "--no-progress"]) == 0
    out = capsys.readouterr()
    assert out.out == "" and (tmp_path / "p" / "point.csv").is_file()


@pytest.mark.parametrize(
    "exc, words",
    [
        (OSError(errno.ENOSPC, "No space left on device", "/data/x.vtu"), "no space left"),
        (PermissionError(errno.EACCES, "Permission denied", "/data"), "permission denied"),
    ],
)
def test_environment_errors_are_one_line_with_status_1(monkeypatch, capsys, exc, words):
    def handler(argv):
        raise exc

    monkeypatch.setitem(cli.HANDLERS, "oedometer", handler)
    assert cli.main(["oedometer"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"error: {words}") and "--resume" in err[0]
    assert "bug" not in err[0]


def test_closed_pipe_is_not_a_bug():
    p = subprocess.Popen(
        [sys.executable, "-m", "breakmat.app.cli", "oedometer", "--print-default-config"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    p.stdout.close()  # the reader goes away at once, like `| head -0`
    err = p.stderr.read().decode()
    assert p.wait() == 1
    assert "bug" not in err and "Traceback" not in err


def test_oedometer_rerun_needs_overwrite(tmp_path, capsys):
    cfg = tmp_path / "fe.toml"
    cfg.write_text(TINY_FE)
    out = tmp_path / "o"
    args = [str(cfg), "--out", str(out), "--no-plots"]
    assert cli.main(["oedometer", *args]) == 0
    capsys.readouterr()
    assert cli.main(["oedometer", *args]) == 2
    assert "--overwrite" in capsys.readouterr().err
    assert cli.main(["oedometer", *args, "--overwrite"]) == 0


def test_no_progress_bar_when_stderr_is_a_file(tmp_path):
    cfg = tmp_path / "fe.toml"
    cfg.write_text(TINY_FE)
    log = tmp_path / "log.txt"
    with open(log, "w") as fh:
        rc = subprocess.call(
            [
                sys.executable,
                "-m",
                "breakmat.app.cli",
                "oedometer",
                str(cfg),
                "--out",
                str(tmp_path / "o"),
                "--no-plots",
            ],
            stdout=fh,
            stderr=fh,
        )
    assert rc == 0
    text = log.read_text()
    assert "it/s" not in text and "step/s" not in text and "\r" not in text


@pytest.mark.parametrize("command", list(cli.COMMANDS))
def test_help_has_no_docstring_markup(command, capsys):
    assert cli.main([command, "--help"]) == 0
    text = capsys.readouterr().out
    for markup in (":func:", ":class:", ":mod:", ":data:", ":meth:", "``"):
        assert markup not in text, (command, markup)


@pytest.mark.parametrize("command", ["point", "oedometer"])
def test_a_folder_or_a_binary_file_as_config_is_named(tmp_path, capsys, command):
    (tmp_path / "cfg").mkdir()
    binary = tmp_path / "bin.toml"
    binary.write_bytes(b"\x7fELF\x02\x01\x01\x00\xff\xfe\x00")
    assert cli.main([command, str(tmp_path / "cfg"), "--out", str(tmp_path / "o")]) == 2
    assert "is a folder, not a TOML file" in capsys.readouterr().err
    assert cli.main([command, str(binary), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "bin.toml" in err and "not UTF-8 text" in err
    assert not (tmp_path / "o").exists()


def test_every_run_records_its_provenance(tmp_path, capsys):
    import json

    from breakmat.app.provenance import git_revision

    cfg = tmp_path / "fe.toml"
    cfg.write_text(TINY_FE)
    out = tmp_path / "o"

    def stop(step, committed, oed):
        if step == 2:
            raise KeyboardInterrupt

    import sys

    import fem.run  # noqa: F401 (the module; the package's attribute `fem.run` is the function)

    module = sys.modules["fem.run"]
    real = module.run
    module.run = lambda *a, **k: real(*a, **{**k, "on_step": stop})
    try:
        assert cli.main(["oedometer", str(cfg), "--out", str(out), "--no-plots"]) == 130
    finally:
        module.run = real
    assert cli.main(["oedometer", str(cfg), "--out", str(out), "--no-plots", "--resume"]) == 0
    runs = json.loads((out / "oedometer_provenance.json").read_text())["runs"]
    assert len(runs) == 2  # the interrupted run and the resume
    first = runs[0]
    assert first["versions"]["breakmat"] == breakmat.__version__
    assert first["command"] == "breakmat oedometer" and "--out" in first["command_line"]
    assert "[mesh]\nnr = 2\nnz = 2" in first["config_toml"]
    assert first["date"].endswith("+00:00") and first["git_revision"] == git_revision()
    from fem.linalg import auto_linear_solver

    assert first["linear_solver"] == auto_linear_solver()  # the default "auto", resolved
    assert cli.main(["point", "--out", str(tmp_path / "p"), "--no-progress"]) == 0
    point = json.loads((tmp_path / "p" / "point_provenance.json").read_text())["runs"]
    assert point[0]["command"] == "breakmat point" and "[material]" in point[0]["config_toml"]


def test_plot_redraws_an_fe_run_from_its_csv_exactly(tmp_path, capsys):
    cfg = tmp_path / "fe.toml"
    cfg.write_text(TINY_FE)
    run_dir, again = tmp_path / "run", tmp_path / "again"
    assert cli.main(["oedometer", str(cfg), "--out", str(run_dir)]) == 0
    assert cli.main(["plot", str(run_dir / "oedometer.csv"), "--out", str(again)]) == 0
    pngs = sorted(again.glob("*.png"))
    assert len(pngs) >= 3
    for png in pngs:  # the same figures, byte for byte (the CSV keeps every float exactly)
        assert png.read_bytes() == (run_dir / png.name).read_bytes(), png.name


def test_plot_redraws_a_point_run_and_rejects_other_csvs(tmp_path, capsys):
    import matplotlib.image

    assert cli.main(["point", "--out", str(tmp_path / "p"), "--no-progress"]) == 0
    assert cli.main(["plot", str(tmp_path / "p" / "point.csv"), "--out", str(tmp_path / "q")]) == 0
    for name in ("compression", "gradation_state", "energy"):
        img = matplotlib.image.imread(tmp_path / "q" / f"point_{name}.png")
        ref = matplotlib.image.imread(tmp_path / "p" / f"point_{name}.png")
        assert img.shape == ref.shape
    other = tmp_path / "other.csv"
    other.write_text("a,b\n1,2\n")
    capsys.readouterr()
    assert cli.main(["plot", str(other)]) == 2
    assert "neither a point run" in capsys.readouterr().err


def test_the_calibrated_material_file_is_an_fe_config_as_it_is(tmp_path, capsys):
    """README tour step 4: no numbers copied by hand from step 2."""
    assert cli.main(["calibrate", "--out", str(tmp_path / "cal")]) == 0
    material = tmp_path / "cal" / "material.toml"
    out = tmp_path / "fe"
    assert cli.main(["oedometer", str(material), "--out", str(out), "--no-plots"]) == 0
    from fem import config

    cfg = config.load(out / "oedometer.toml")
    from breakmat.io.toml import read_toml

    calibrated = read_toml(material)[0]["material"]
    assert calibrated.pop("model") == cfg.model
    for key, value in calibrated.items():
        assert cfg.material[key] == value, key

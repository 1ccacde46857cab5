"""Interrupted FE runs leave readable files and continue with ``resume`` to the same result."""

from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
import time

import meshio
import numpy as np
import pytest
from fem_helpers import fe_config, installed, interrupt_after

from breakmat.app.oedometer_cli import main as cli_main
from breakmat.io.stamp import leading_comments
from fem.output import read_checkpoint, read_pvd, read_response_csv
from fem.run import run

# the calibrated slag (the embedded default) on a coarse mesh: it crushes, so the state's
# gradation arrays (t, lam_min, D, saturated, ...) carry history across the interruption
SLAG = {"mesh": {"nr": 2, "nz": 2}, "loading": {"steps": [6, 3]}}
LINEAR = {
    "material": {"model": "linear_elastic", "E": 80e6, "nu": 0.3, "p0": 2e3},
    "mesh": {"nr": 2, "nz": 2},
    "loading": {"control": "pressure", "targets": [1e6, 2e5], "steps": [3, 2]},
}


def _rows(path):
    """The CSV's rows as dicts by column name (its comment lines skipped)."""
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(line for line in fh if not line.startswith("#")))
    return [{k.split(" [")[0]: v for k, v in r.items()} for r in rows]


def _data_lines(path):
    """The lines of a CSV after its leading comment lines (the header and the rows)."""
    lines = path.read_text(encoding="utf-8").splitlines()
    return lines[leading_comments(lines) :]


def _assert_readable(out, basename, n_rows):
    rows = _rows(out / f"{basename}.csv")
    assert [int(r["step"]) for r in rows] == list(range(n_rows))
    entries = read_pvd(out / f"{basename}.pvd")
    assert [int(t) for t, _ in entries] == list(range(n_rows))
    for _, path in entries:
        assert meshio.read(path).point_data["displacement"].shape[1] == 3
    assert not list(out.glob(".*.tmp"))  # no temporary files left behind


@pytest.mark.parametrize("k", [0, 4])
def test_interrupt_then_resume_equals_uninterrupted(tmp_path, k):
    ref = run(SLAG, tmp_path / "ref", progress=False)
    out = tmp_path / "run"
    with pytest.raises(KeyboardInterrupt):
        run(SLAG, out, progress=False, checkpoint=True, on_step=interrupt_after(k))
    _assert_readable(out, "oedometer", k + 1)
    assert int(read_checkpoint(out / "oedometer_checkpoint.npz")["step"]) == k

    res = run(SLAG, out, progress=False, resume=True)
    assert len(res.reports) == len(ref.reports) - k
    n = len(ref.table["step"])
    _assert_readable(out, "oedometer", n)
    for key, col in ref.table.items():
        np.testing.assert_allclose(res.table[key], col, rtol=1e-12, atol=0, err_msg=key)
        # the CSV on disk too (the resumed rows and the earlier ones)
        np.testing.assert_allclose(
            read_response_csv(out / "oedometer.csv")[key], col, rtol=1e-12, err_msg=key
        )
    # byte for byte but for the provenance stamps (the resumed file keeps the interrupted run's
    # stamp and adds a "# resumed: ..." line)
    assert _data_lines(out / "oedometer.csv") == _data_lines(ref.files["csv"])
    np.testing.assert_allclose(res.final.u, ref.final.u, rtol=1e-12, atol=1e-25)
    np.testing.assert_allclose(res.final.state.D, ref.final.state.D, rtol=1e-12)
    assert res.table["mean_D"][-1] > 1.5  # crushed: the resumed part carried breakage on
    last_ref = meshio.read(read_pvd(ref.files["pvd"])[-1][1])
    last = meshio.read(read_pvd(res.files["pvd"])[-1][1])
    np.testing.assert_allclose(
        last.point_data["displacement"], last_ref.point_data["displacement"], rtol=1e-12
    )

    def logged_steps(path):
        return [int(line.split()[0]) for line in path.read_text().splitlines()[1:]]

    assert logged_steps(res.files["newton_log"]) == logged_steps(ref.files["newton_log"])


def test_resume_drops_a_step_that_was_not_checkpointed(tmp_path):
    """A kill between the CSV and the checkpoint leaves the CSV one step ahead: resume cuts it."""
    ref = run(LINEAR, None, progress=False)
    out = tmp_path / "run"
    saved = {}

    def on_step(step, committed, oed):
        if step == 2:
            saved["ck"] = (out / "oedometer_checkpoint.npz").read_bytes()
        if step == 3:  # put the step-2 checkpoint back: CSV/PVD hold step 3, the checkpoint 2
            (out / "oedometer_checkpoint.npz").write_bytes(saved["ck"])
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run(LINEAR, out, progress=False, checkpoint=True, on_step=on_step)
    res = run(LINEAR, out, progress=False, resume=True)
    _assert_readable(out, "oedometer", len(ref.table["step"]))
    for key, col in ref.table.items():
        np.testing.assert_allclose(res.table[key], col, rtol=1e-12, err_msg=key)
    ref_csv = run(LINEAR, tmp_path / "ref", progress=False).files["csv"]
    assert _data_lines(out / "oedometer.csv") == _data_lines(ref_csv)  # the cut row is gone


def test_resume_checks_the_config(tmp_path):
    out = tmp_path / "run"
    with pytest.raises(KeyboardInterrupt):
        run(LINEAR, out, progress=False, checkpoint=True, on_step=interrupt_after(1))
    other = {**LINEAR, "loading": {**LINEAR["loading"], "targets": [2e6, 2e5]}}
    with pytest.raises(ValueError, match=r"loading.targets = \[1000000.0, 200000.0\] there"):
        run(other, out, progress=False, resume=True)
    with pytest.raises(ValueError, match="config of the interrupted run"):
        run(LINEAR, tmp_path / "empty", progress=False, resume=True)
    assert not (tmp_path / "empty").exists()
    with pytest.raises(ValueError, match="needs the output folder"):
        run(LINEAR, None, resume=True)


def test_resume_may_change_the_linear_solver(tmp_path):
    """solver.linear is answer-neutral: a run interrupted under SuperLU resumes under AMG and
    ends where an uninterrupted run ends, to the Newton tolerance; a change of solver.rtol
    is still refused."""
    out = tmp_path / "run"
    with pytest.raises(KeyboardInterrupt):
        run(LINEAR, out, progress=False, checkpoint=True, on_step=interrupt_after(1))
    strict = {**LINEAR, "solver": {**LINEAR.get("solver", {}), "rtol": 1e-6}}
    with pytest.raises(ValueError, match=r"solver.rtol"):
        run(strict, out, progress=False, resume=True)
    amg = {**LINEAR, "solver": {**LINEAR.get("solver", {}), "linear": "amg"}}
    res = run(amg, out, progress=False, resume=True)
    ref = run(LINEAR, tmp_path / "ref", progress=False)
    _assert_readable(out, "oedometer", len(ref.table["step"]))
    for key, col in ref.table.items():
        if key in ("newton_iterations", "cuts"):  # how the steps were solved, not the answer
            continue
        np.testing.assert_allclose(res.table[key], col, rtol=1e-7, atol=1e-9, err_msg=key)
    assert np.any(np.asarray(res.table["newton_iterations"]) != ref.table["newton_iterations"])


def test_cli_resume_without_config_file(tmp_path, capsys):
    cfg = tmp_path / "lin.toml"
    cfg.write_text(
        '[material]\nmodel = "linear_elastic"\nE = 80e6\nnu = 0.3\np0 = 2e3\n[mesh]\nnr = 2\nnz = 2\n'
        '[loading]\ncontrol = "pressure"\ntargets = [1e6, 2e5]\nsteps = [3, 2]\n'
    )
    out = tmp_path / "out"
    with pytest.raises(KeyboardInterrupt):
        run(cfg, out, progress=False, checkpoint=True, on_step=interrupt_after(2))
    assert cli_main(["--out", str(out), "--resume", "--no-progress"]) == 0
    assert "resumed after step 2" in capsys.readouterr().out
    assert len(_rows(out / "oedometer.csv")) == 6
    assert cli_main([str(cfg), "--out", str(out), "--resume", "--no-progress"]) == 0
    assert "nothing left to run" in capsys.readouterr().out
    every = tmp_path / "every"  # --checkpoint-every: the last step's checkpoint is written
    argv = [str(cfg), "--out", str(every), "--checkpoint-every", "4", "--no-plots"]
    assert cli_main([*argv, "--no-progress"]) == 0
    assert int(read_checkpoint(every / "oedometer_checkpoint.npz")["step"]) == 5


def test_killed_subprocess_resumes(tmp_path):
    """SIGKILL a real `breakmat oedometer` run mid-way; the files stay readable and it
    resumes."""
    cfg = tmp_path / "slag.toml"
    cfg.write_text("[mesh]\nnr = 2\nnz = 2\n[loading]\nsteps = [16, 4]\n")
    out = tmp_path / "out"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "breakmat.app.cli",
            "oedometer",
            str(cfg),
            "--out",
            str(out),
            "--no-progress",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    ck = out / "oedometer_checkpoint.npz"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and proc.poll() is None:
        if ck.exists() and int(read_checkpoint(ck)["step"]) >= 3:
            break
        time.sleep(0.05)
    if proc.poll() is not None:
        pytest.skip("the run finished before it could be killed")
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    step = int(read_checkpoint(ck)["step"])
    assert 3 <= step < 20
    rows = _rows(out / "oedometer.csv")
    assert len(rows) >= step + 1
    for _, path in read_pvd(out / "oedometer.pvd"):
        meshio.read(path)
    assert cli_main([str(cfg), "--out", str(out), "--resume", "--no-progress"]) == 0
    ref = run(cfg, None, progress=False)
    got = read_response_csv(out / "oedometer.csv")
    for key, col in ref.table.items():
        np.testing.assert_allclose(got[key], col, rtol=1e-12, err_msg=key)


@pytest.mark.parametrize(
    "linear",
    [
        "superlu-reuse-run",
        installed("pardiso-reuse-run"),
        installed("pardiso-recycle-run"),
        "auto",
    ],
)
def test_resume_with_the_factorisation_kept_across_steps_is_bitwise(tmp_path, monkeypatch, linear):
    """A ``*-reuse-run`` back end keeps a factorisation from step to step; the checkpoint holds
    the matrix it factorised, so the resumed run preconditions GMRES as the uninterrupted one
    did and gives its answer bit for bit. Without that matrix (the restore made a no-op) the
    resumed run's preconditioner is another one and its answer differs in the last bits.
    ``"auto"`` is recorded as the back end it stands for."""
    from fem.linalg import ReusedFactorisation, auto_linear_solver

    cfg = fe_config(
        mesh=(6, 6),
        loading={"steps": [6, 3]},
        boundary={"wall": "coulomb", "wall_friction": 0.2},
        solver={"linear": linear},
    )
    ref = run(cfg, tmp_path / "ref", progress=False)
    out = tmp_path / "run"
    with pytest.raises(KeyboardInterrupt):
        run(cfg, out, progress=False, checkpoint=True, on_step=interrupt_after(4))
    ck = read_checkpoint(out / "oedometer_checkpoint.npz")
    assert str(ck["linear.name"]) == (auto_linear_solver() if linear == "auto" else linear)
    assert ck["linear.tangent"].ndim == 1 and ck["linear.tangent"].size > 0
    for sub in ("a", "b"):  # two resumes of copies of the interrupted folder
        import shutil

        shutil.copytree(out, tmp_path / sub)
    res = run(cfg, tmp_path / "a", progress=False, resume=True)
    np.testing.assert_array_equal(res.final.u, ref.final.u)
    assert _data_lines(tmp_path / "a" / "oedometer.csv") == _data_lines(ref.files["csv"])

    monkeypatch.setattr(ReusedFactorisation, "restore", lambda self, kept: self.reset())
    other = run(cfg, tmp_path / "b", progress=False, resume=True)
    assert not np.array_equal(other.final.u, ref.final.u)  # the check above can fail
    np.testing.assert_allclose(
        other.final.u, ref.final.u, rtol=0, atol=1e-9 * abs(ref.final.u).max()
    )


def test_checkpoint_every_k_steps_resumes_bitwise(tmp_path, monkeypatch):
    """``checkpoint_every = 3``: the checkpoint is written after steps 0, 3, 6, ... and the last
    only; a run interrupted after step 5 resumes from step 3's, computes steps 4 and 5 again and
    ends bit for bit as the uninterrupted run (the CSV's rows too), with the kept factorisation
    of a ``*-reuse-run`` back end across the interruption."""
    fem_run = sys.modules["fem.run"]  # the module (fem.run is also fem's function run)
    cfg = fe_config(
        mesh=(4, 4),
        loading={"steps": [6, 3]},
        boundary={"wall": "coulomb", "wall_friction": 0.2},
        solver={"linear": "superlu-reuse-run"},
    )
    ref = run(cfg, tmp_path / "ref", progress=False, checkpoint=True)
    written = []
    write = fem_run.write_checkpoint

    def counting(path, step, *args, **kwargs):
        written.append(step)
        return write(path, step, *args, **kwargs)

    monkeypatch.setattr(fem_run, "write_checkpoint", counting)
    out = tmp_path / "run"
    with pytest.raises(KeyboardInterrupt):
        run(
            cfg,
            out,
            progress=False,
            checkpoint_every=3,
            on_step=interrupt_after(5),
            checkpoint=True,
        )
    assert written == [0, 3]
    assert int(read_checkpoint(out / "oedometer_checkpoint.npz")["step"]) == 3
    written.clear()
    res = run(cfg, out, progress=False, resume=True, checkpoint_every=3)
    assert res.resumed_from == 3 and written == [6, 9]  # 9: the programme's last step
    np.testing.assert_array_equal(res.final.u, ref.final.u)
    assert _data_lines(out / "oedometer.csv") == _data_lines(ref.files["csv"])
    assert [int(r["step"]) for r in _rows(out / "oedometer.csv")] == list(range(10))
    for bad in (0, -1, 1.5, True):
        with pytest.raises(ValueError, match="checkpoint_every"):
            run(cfg, None, progress=False, checkpoint_every=bad)

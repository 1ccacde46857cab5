"""Size checks before a run (issue 14, defect 5): the estimate is printed, and a run too large
for the machine or with too many steps is refused naming the keys, unless --force."""

from __future__ import annotations

import pytest
from fem_helpers import fe_config

from breakmat.app import cli
from fem import budget, config
from fem.run import run


def test_disk_estimate_matches_what_a_run_writes(tmp_path):
    cfg = config.load({"mesh": {"nr": 6, "nz": 4}, "loading": {"steps": [6, 3]}})
    est = budget.estimate(cfg)
    run(cfg, tmp_path, progress=False)
    written = sum(p.stat().st_size for p in tmp_path.glob("oedometer*"))
    assert est.dofs == 2 * 13 * 9 and est.points == 24 * 9 and est.steps == 9
    assert 0.5 < est.disk / written < 2.0, (est.disk, written)


def test_disk_estimate_with_the_checkpoint_matches_what_a_run_writes(tmp_path):
    """The checkpoint (the command line's runs always keep one) is counted once; on a mesh
    where it dominates the output the estimate still holds."""
    cfg = config.load(fe_config(mesh=(20, 20), loading={"steps": [2, 1]}))
    est = budget.estimate(cfg, checkpoint=True)
    res = run(cfg, tmp_path, progress=False, checkpoint=True)
    written = sum(p.stat().st_size for p in tmp_path.glob("oedometer*"))
    assert res.files["checkpoint"].stat().st_size > 0.8 * written  # the checkpoint dominates
    assert 0.7 < est.disk / written < 1.4, (est.disk, written)
    assert budget.estimate(cfg).disk < 0.1 * est.disk


def test_too_many_steps_is_refused_unless_forced():
    cfg = config.load({"loading": {"steps": [20000, 20]}})
    with pytest.raises(ValueError, match=r"loading\.steps: 20,020 steps"):
        budget.check(budget.estimate(cfg))
    budget.check(budget.estimate(cfg), force=True)


def test_a_mesh_beyond_the_machine_is_refused_by_the_cli(tmp_path, capsys):
    cfg = tmp_path / "big.toml"
    cfg.write_text("[mesh]\nnr = 1000\nnz = 600\n")
    out = tmp_path / "o"
    assert cli.main(["oedometer", str(cfg), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "mesh.nr x mesh.nz" in err and "--force" in err
    assert not out.exists()


def test_the_estimate_is_printed(tmp_path, capsys):
    cfg = tmp_path / "fe.toml"
    cfg.write_text("[mesh]\nnr = 2\nnz = 2\n[loading]\ntargets = [1e6]\nsteps = [2]\n")
    assert cli.main(["oedometer", str(cfg), "--out", str(tmp_path / "o"), "--no-plots"]) == 0
    assert "run: 50 DOFs, 36 Gauss points, 2 steps; about" in capsys.readouterr().out

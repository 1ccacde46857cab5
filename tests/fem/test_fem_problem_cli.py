"""The FE problem commands: ``breakmat triaxial``, ``breakmat footing`` and ``breakmat solve``
on their embedded defaults (coarsened), each writing its CSV, VTU series and figures; a config
of another problem is refused by name."""

from __future__ import annotations

import meshio
import numpy as np
import pytest

from breakmat.app import cli
from breakmat.io.csvdata import read_columns

PNG = b"\x89PNG\r\n\x1a\n"


def test_print_default_configs(capsys):
    for kind in ("triaxial", "footing"):
        assert cli.main([kind, "--print-default-config"]) == 0
        assert f'kind = "{kind}"' in capsys.readouterr().out


def test_triaxial_command(tmp_path, capsys):
    conf = tmp_path / "tx.toml"
    conf.write_text("[mesh]\nnr = 2\nnz = 4\n[loading]\nconsolidation_steps = 3\nsteps = [6]\n")
    assert cli.main(["triaxial", str(conf), "--out", str(tmp_path / "tx"), "--no-progress"]) == 0
    assert "peak q" in capsys.readouterr().out
    t = read_columns(tmp_path / "tx" / "triaxial.csv")
    assert t["q"][-1] > 0 and t["stage"][-1] == 1.0
    for name in ("triaxial_shear.png", "triaxial_barrel.png"):
        assert (tmp_path / "tx" / name).read_bytes()[:8] == PNG
    m = meshio.read(sorted((tmp_path / "tx").glob("triaxial_*.vtu"))[-1])
    assert np.all(np.isfinite(m.cell_data["D"][0]))


def test_footing_command_and_solve(tmp_path, capsys):
    conf = tmp_path / "ft.toml"
    conf.write_text(
        '[problem]\nkind = "footing"\n[mesh]\nnr_footing = 4\nnr = 6\nnz = 8\n'
        "[loading]\ntargets = [0.005]\nsteps = [4]\n[output]\nvtu = false\n"
    )
    assert cli.main(["solve", str(conf), "--out", str(tmp_path / "ft"), "--no-progress"]) == 0
    assert "peak bearing stress" in capsys.readouterr().out
    t = read_columns(tmp_path / "ft" / "footing.csv")
    np.testing.assert_allclose(t["F_footing"] + t["F_surcharge"], t["F_base"], rtol=1e-8)
    assert (tmp_path / "ft" / "footing_load_settlement.png").read_bytes()[:8] == PNG
    assert (tmp_path / "ft" / "footing_field_D.png").read_bytes()[:8] == PNG
    # a footing config given to the triaxial command, and solve without a problem
    assert cli.main(["triaxial", str(conf), "--out", str(tmp_path / "x")]) == 2
    assert "is a config of problem.kind = 'footing'" in capsys.readouterr().err
    bare = tmp_path / "bare.toml"
    bare.write_text("[mesh]\nnr = 2\n")
    assert cli.main(["solve", str(bare), "--out", str(tmp_path / "y")]) == 2
    assert "names no problem" in capsys.readouterr().err


@pytest.mark.parametrize("kind", ["triaxial", "footing"])
def test_bad_keys_are_named(kind, tmp_path, capsys):
    conf = tmp_path / "bad.toml"
    conf.write_text("[loading]\nsteps = [0]\n")
    assert cli.main([kind, str(conf), "--out", str(tmp_path / "o")]) == 2
    assert "loading.steps" in capsys.readouterr().err

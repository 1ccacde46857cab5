"""An oedometer on a gmsh mesh (``[mesh] file``): the quad9 mesh of the ring gives the
built-in mesh's result to the solver's tolerance, the triangle6 mesh converges to it; a mesh
without the ring's groups or of another size is refused by name."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from fem_helpers import fe_config

from breakmat.app import cli
from breakmat.io.csvdata import read_columns
from fem.oedometer import build
from fem.run import run

MESHES = Path(__file__).resolve().parents[2] / "examples" / "meshes"
RUN = fe_config(
    boundary={"wall": "coulomb", "wall_friction": 0.2},
    loading={"control": "force", "targets": [60e6], "steps": [4]},
    solver={"processes": 1},
)


def _table(mesh: dict):
    return run({**RUN, "mesh": mesh}, None, progress=False).table


def test_the_quad9_ring_is_the_built_in_mesh():
    built_in = _table({})
    gmsh = _table({"file": str(MESHES / "ring_quad9.msh")})
    for key in ("settlement", "F_base", "F_ring", "sigma_h_ring", "mean_D", "mean_e"):
        np.testing.assert_allclose(gmsh[key], built_in[key], rtol=1e-9, atol=1e-12, err_msg=key)


def test_the_triangle_ring_is_close_to_it():
    built_in = _table({"nr": 16, "nz": 12})
    tri = _table({"file": str(MESHES / "ring_tri6.msh")})
    for key in ("settlement", "F_base", "mean_D"):
        np.testing.assert_allclose(tri[key][1:], built_in[key][1:], rtol=2e-2, err_msg=key)


def test_a_mesh_of_another_size_or_without_the_groups_is_refused():
    with pytest.raises(ValueError, match=r"has radius .* geometry.radius = 0.05"):
        build({"geometry": {"radius": 0.05}, "mesh": {"file": str(MESHES / "ring_quad9.msh")}})
    with pytest.raises(ValueError, match=r"ring"):
        build({"mesh": {"file": str(MESHES / "triaxial.msh")}, "geometry": {"height": 0.1}})


def test_the_cli_takes_the_mesh_file_relative_to_the_config(tmp_path):
    (tmp_path / "ring.msh").write_bytes((MESHES / "ring_quad9.msh").read_bytes())
    conf = tmp_path / "c.toml"
    conf.write_text(
        '[mesh]\nfile = "ring.msh"\n[loading]\ntargets = [1e6]\nsteps = [2]\n[output]\nvtu = false\n'
    )
    assert (
        cli.main(
            [
                "-q",
                "oedometer",
                str(conf),
                "--out",
                str(tmp_path / "o"),
                "--no-progress",
                "--no-plots",
            ]
        )
        == 0
    )
    assert read_columns(tmp_path / "o" / "oedometer.csv")["sigma_v_platen"][-1] == pytest.approx(
        1e6
    )

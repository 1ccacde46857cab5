"""``[problem] kind = "mesh"``: a gmsh mesh and [[boundary]] tables by physical group.

- the ring of ``ring_quad9.msh`` with its conditions given by group is the oedometer problem
  on the same mesh file, to the solver's tolerance, under force control with a Coulomb ring,
  displacement control with a bonded ring, and a flexible platen under pressure control;
- statics on the footing of ``footing.msh`` (a linear layer, a seated overburden on the free
  surface, a Coulomb far wall): the vertical forces on the soil sum to zero at every step, and
  the settlement is that of the footing problem on its own structured mesh of the same layer
  (L = 10 a) within 2 %;
- bad conditions are refused by name.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from fem_helpers import fe_config

from breakmat.app import cli
from breakmat.io.csvdata import read_columns
from fem import mesh_config, problems
from fem.run import run

MESHES = Path(__file__).resolve().parents[2] / "examples" / "meshes"
RING = str(MESHES / "ring_quad9.msh")
FOOTING = str(MESHES / "footing.msh")
LINEAR = {"model": "linear_elastic", "E": 50e6, "nu": 0.3, "p0": 1e5}


def _ring(wall: dict, top: dict):
    return [
        {"group": "axis", "kind": "fixed", "components": ["r"]},
        {"group": "base", "kind": "fixed", "components": ["z"]},
        {"group": "ring", "kind": "wall", **wall},
        {"group": "top", **top},
    ]


def _table(cfg):
    return run(cfg, None, progress=False).table


@pytest.mark.parametrize(
    "wall, top, oedometer, loading",
    [
        (
            {"contact": "coulomb", "friction": 0.2},
            {"kind": "platen"},
            {"wall": "coulomb", "wall_friction": 0.2},
            {"control": "force", "targets": [60e6, 5e6], "steps": [4, 2]},
        ),
        (
            {"contact": "bonded"},
            {"kind": "platen"},
            {"wall": "rough"},
            {"control": "displacement", "targets": [0.0006], "steps": [4]},
        ),
        (
            {"contact": "smooth"},
            {"kind": "pressure", "pressure": "seat", "load": True},
            {"wall": "smooth"},
            {"control": "pressure", "targets": [60e6], "steps": [4]},
        ),
    ],
    ids=["coulomb-force", "bonded-displacement", "smooth-pressure"],
)
def test_the_ring_by_groups_is_the_oedometer_on_the_same_mesh(wall, top, oedometer, loading):
    strains = loading["targets"]  # the oedometer's displacement control is the axial strain
    if loading["control"] == "displacement":
        strains = [s / 0.02 for s in strains]
    a = _table(fe_config("mesh", mesh={"file": RING}, boundary=_ring(wall, top), loading=loading))
    b = _table(
        fe_config(
            mesh={"file": RING},
            boundary=oedometer,
            loading={**loading, "targets": strains, "spacing": "linear"},
            material={"p0": 1e3},
        )
    )
    for k in ("mean_D", "mean_e", "mean_p", "energy_work"):
        np.testing.assert_allclose(a[k], b[k], rtol=1e-8, err_msg=k)
    if "settlement" in a:
        np.testing.assert_allclose(a["settlement"], b["settlement"], rtol=1e-8, atol=1e-15)
        np.testing.assert_allclose(a["bearing"], b["sigma_v_platen"], rtol=1e-8)
    np.testing.assert_allclose(-np.asarray(a["F_base_z"]), -np.asarray(b["F_base"]), rtol=1e-8)
    assert a["mean_D"][-1] > 1.5


def _footing(**loading):
    return fe_config(
        "mesh",
        mesh={"file": FOOTING},
        material=LINEAR,
        boundary=[
            {"group": "axis", "kind": "fixed", "components": ["r"]},
            {"group": "bottom", "kind": "fixed", "components": ["r", "z"]},
            {"group": "far", "kind": "wall", "contact": "coulomb", "friction": 0.3},
            {"group": "free", "kind": "pressure", "pressure": "seat"},
            {"group": "footing", "kind": "platen"},
        ],
        loading={"control": "force", "targets": [4e5], "steps": [2], **loading},
    )


def test_statics_of_a_footing_on_a_gmsh_mesh_and_its_settlement():
    t = _table(_footing())
    vertical = (
        np.asarray(t["F_bottom_z"])
        + np.asarray(t["F_free_z"])
        + np.asarray(t["F_far_z"])
        - np.asarray(t["F_footing"])
    )
    np.testing.assert_allclose(vertical / np.asarray(t["F_footing"]), 0.0, atol=1e-9)
    # the footing problem, its structured mesh, the same layer: the settlement within 2 %
    ref = run(
        fe_config(
            "footing",
            geometry={"footing_radius": 0.5, "layer_radius": 5.0, "layer_depth": 5.0},
            mesh={"nr_footing": 8, "nr": 16, "nz": 20},
            material=LINEAR,
            boundary={"base": "bonded"},
            loading={"control": "force", "targets": [4e5], "steps": [2]},
        ),
        None,
        progress=False,
    ).table
    s, s_ref = t["settlement"][-1], ref["settlement"][-1]
    print(f"\nsettlement: gmsh triangles {s:.6g} m, structured quads {s_ref:.6g} m")
    assert s == pytest.approx(s_ref, rel=0.02)


def test_the_cli_solves_a_mesh_problem_with_the_mesh_beside_its_config(tmp_path):
    (tmp_path / "ring.msh").write_bytes(Path(RING).read_bytes())
    conf = tmp_path / "c.toml"
    text = (
        '[problem]\nkind = "mesh"\n[mesh]\nfile = "ring.msh"\n'
        '[loading]\ncontrol = "force"\ntargets = [1e6]\nsteps = [2]\n[output]\nvtu = false\n'
    )
    for b in _ring({"contact": "smooth"}, {"kind": "platen"}):
        text += "[[boundary]]\n" + "".join(f"{k} = {v!r}\n".replace("'", '"') for k, v in b.items())
    conf.write_text(text)
    out = tmp_path / "o"
    assert (
        cli.main(["-q", "solve", str(conf), "--out", str(out), "--no-progress", "--no-plots"]) == 0
    )
    assert read_columns(out / "mesh.csv")["bearing"][-1] == pytest.approx(1e6)


def _bad(boundary=None, **tables):
    conditions = _ring({"contact": "smooth"}, {"kind": "platen"}) if boundary is None else boundary
    return fe_config("mesh", mesh={"file": RING}, boundary=conditions, **tables)


@pytest.mark.parametrize(
    "cfg, match",
    [
        (fe_config("mesh", boundary=[]), r"mesh\.file must name the gmsh mesh"),
        (_bad(boundary=[]), r"needs \[\[boundary\]\] tables"),
        (_bad(boundary=[{"group": "top", "kind": "glue"}]), r"boundary\[0\]\.kind must be one of"),
        (
            _bad(boundary=[{"group": "axis", "kind": "fixed", "components": ["x"]}]),
            r"boundary\[0\]\.components must be",
        ),
        (
            _bad(boundary=[{"group": "ring", "kind": "wall", "friction": 0.2}]),
            r"boundary\[0\]\.friction = 0\.2 needs contact = \"coulomb\"",
        ),
        (
            _bad(boundary=[{"group": "top", "kind": "pressure", "pressure": "lots"}]),
            r"boundary\[0\]\.pressure must be a number \(Pa\) or \"seat\"",
        ),
        (
            _bad(
                boundary=[{"group": "top", "kind": "platen"}, {"group": "base", "kind": "platen"}]
            ),
            r"one platen at most",
        ),
        (
            _bad(boundary=[{"group": "top", "kind": "fixed", "components": ["z"]}]),
            r"loading\.control = 'displacement' drives a platen",
        ),
        (
            _bad(loading={"control": "pressure", "targets": [1e6], "steps": [1]}),
            r"drives the pressures of load = true",
        ),
        (_bad(region=[{"z_top": 0.02}]), r"not by layers or z_top"),
    ],
)
def test_bad_conditions_are_refused_by_name(cfg, match):
    with pytest.raises(ValueError, match=match):
        mesh_config.load(cfg)


@pytest.mark.parametrize(
    "boundary, match",
    [
        ([{"group": "lid", "kind": "platen"}], r"has no boundary 'lid'; its boundary names"),
        ([{"group": "ring", "kind": "platen"}], r"group 'ring' do not all face \+z or -z"),
        ([{"group": "base", "kind": "platen"}], r"a platen needs a face of outward normal \+z"),
        (
            [{"group": "top", "kind": "wall"}, {"group": "base", "kind": "pressure", "load": True}],
            r"group 'top' do not all face \+r or -r",
        ),
        (
            [
                {"group": "ring", "kind": "fixed", "components": ["z"]},
                {"group": "top", "kind": "platen"},
            ],
            r"boundary\[0\]: group 'ring' fixes u_z at 1 DOFs of the platen",
        ),
    ],
)
def test_conditions_the_mesh_cannot_carry_are_refused_by_name(boundary, match):
    control = "pressure" if any(b.get("load") for b in boundary) else "displacement"
    loading = {"control": control, "targets": [1e6 if control == "pressure" else 1e-4]}
    with pytest.raises(ValueError, match=match):
        problems.build(_bad(boundary=boundary, loading={**loading, "steps": [1]}))

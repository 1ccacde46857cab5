"""The FE triaxial test (fem.triaxial): with smooth ends the specimen is homogeneous, so every
step equals the point driver's drained triaxial path (breakmat.driver.isotropic, then
breakmat.driver.triaxial) to 1e-9 of the stress level, with and without breakage; with bonded
ends the specimen barrels; statics hold at every step."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from fem_helpers import fe_config

from breakmat import driver, registry
from fem import problems
from fem.run import run

MESHES = Path(__file__).resolve().parents[2] / "examples" / "meshes"

N_C, N_S, EPS = 5, 10, 0.05
BASE = fe_config(
    "triaxial",
    mesh=(2, 4),
    loading={"consolidation_steps": N_C, "targets": [EPS], "steps": [N_S]},
    solver={"processes": 1},
)


def _driver_path(cfg):
    """The point driver's path of the same programme: isotropic seating, an isotropic
    compression to the cell pressure in N_C log steps, then N_S linear steps of axial
    strain."""
    spec = registry.get(cfg.model)
    mat = spec.build(cfg.material, "axisymmetric")
    fields = {k: np.asarray(v) for k, v in cfg.layers[0].fields.items()}
    st = spec.initial_state(mat, cfg.material, (), fields, seating="isotropic")
    t1, st = driver.isotropic(mat, st, p_max=[cfg.cell_pressure], n_steps=N_C, spacing="log")
    start = -float(st.strain[mat.layout.axial])
    t2, _ = driver.triaxial(mat, st, eps_a=[start + EPS], sigma_c=cfg.cell_pressure, n_steps=N_S)
    return {k: np.r_[t1[k], t2[k][1:]] for k in t1 if k in t2}


@pytest.mark.parametrize(
    "cell_pressure, breaks", [(20e6, True), (2e6, False)], ids=["breaking", "below-breakage"]
)
def test_smooth_ends_follow_the_point_driver(cell_pressure, breaks):
    cfg = problems.load({**BASE, "loading": {**BASE["loading"], "cell_pressure": cell_pressure}})
    t = run(cfg, None, progress=False).table
    ref = _driver_path(cfg)
    assert len(t["step"]) == len(ref["p"]) == N_C + N_S + 1
    level = np.maximum(ref["p"], 1.0)  # the stress level of the step
    np.testing.assert_array_less(np.abs(t["p_mean"] - ref["p"]) / level, 1e-9)
    np.testing.assert_array_less(np.abs(np.abs(t["q_mean"]) - ref["q"]) / level, 1e-9)
    np.testing.assert_array_less(np.abs(t["q"] - t["q_mean"]) / level, 1e-9)  # the boundary's
    np.testing.assert_allclose(t["eps_v"], ref["eps_v"], rtol=0, atol=1e-10)
    np.testing.assert_allclose(t["mean_D"], ref["D"], rtol=0, atol=1e-9)
    assert (t["mean_D"][-1] > 1.5) == breaks  # breakage at 20 MPa, none at 2 MPa
    # the cell pressure and the stage
    assert t["sigma_c"][N_C:] == pytest.approx(cell_pressure, rel=1e-14)
    np.testing.assert_array_equal(t["stage"], [0.0] * (N_C + 1) + [1.0] * N_S)
    np.testing.assert_allclose(
        t["eps_a"][N_C:] - t["eps_a"][N_C], np.linspace(0, EPS, N_S + 1), atol=1e-14
    )
    # homogeneous: the lateral face moves by eps_rr R, eps_rr = (eps_a - eps_v) / 2
    np.testing.assert_allclose(t["bulge"], (t["eps_a"] - t["eps_v"]) / 2, rtol=0, atol=1e-12)
    # statics: the platen's force is the base's
    np.testing.assert_allclose(t["F_platen"], t["F_base"], rtol=1e-9)


def test_bonded_ends_barrel_and_stay_in_equilibrium():
    cfg = problems.load({**BASE, "boundary": {"ends": "bonded"}, "mesh": {"nr": 3, "nz": 6}})
    res = run(cfg, None, progress=False)
    t = res.table
    np.testing.assert_allclose(t["F_platen"], t["F_base"], rtol=1e-8)
    prof = res.oedometer.depth_profile(res.final)
    u = prof["u_r_face"]
    assert u[len(u) // 2] > 1.05 * max(u[0], u[-1])  # wider at mid-height than at the ends
    assert t["bulge"][-1] > 0
    # the ends' friction: the specimen is stiffer than with smooth ends at the same strain
    smooth = run(problems.load({**BASE, "mesh": {"nr": 3, "nz": 6}}), None, progress=False).table
    assert t["q"][N_C + 2] > smooth["q"][N_C + 2]


def test_force_control_of_the_deviator():
    loading = {**BASE["loading"], "control": "force", "targets": [10e6], "steps": [4]}
    t = run(problems.load({**BASE, "loading": loading}), None, progress=False).table
    np.testing.assert_allclose(t["q"][-4:], np.linspace(2.5e6, 10e6, 4), rtol=1e-9)
    assert t["F_piston"][-1] == pytest.approx(10e6 * np.pi * 0.025**2, rel=1e-9)


def test_a_gmsh_specimen_of_quad9_is_the_builtin_mesh():
    """examples/meshes/triaxial.msh has the nodes of the built-in 5 x 20 mesh: with bonded
    ends (a barrelling, inhomogeneous specimen) every step's response is the built-in mesh's
    to rounding (the two number their nodes differently)."""
    kw = {
        "boundary": {"ends": "bonded"},
        "loading": {"consolidation_steps": 3, "targets": [EPS], "steps": [4]},
        "solver": {"processes": 1},
    }
    a = run(problems.load(fe_config("triaxial", mesh=(5, 20), **kw)), None, progress=False)
    cfg = problems.load(fe_config("triaxial", mesh={"file": str(MESHES / "triaxial.msh")}, **kw))
    assert (cfg.elements, cfg.dofs) == (100, 2 * 451)
    b = run(cfg, None, progress=False)
    assert b.table["bulge"][-1] > 1.5 * (b.table["eps_a"][-1] - b.table["eps_v"][-1]) / 2
    for k in ("q", "p", "eps_v", "bulge", "F_platen", "F_base", "mean_D"):
        scale = np.max(np.abs(a.table[k]))
        np.testing.assert_allclose(b.table[k], a.table[k], rtol=0, atol=1e-12 * scale, err_msg=k)


def test_a_gmsh_specimen_of_triangles_follows_the_point_driver():
    """Smooth ends on the unstructured P2 triangles of triaxial_tri6.msh: still homogeneous,
    so every step is the point driver's (as on the built-in mesh), breakage included."""
    cfg = problems.load(
        {**BASE, "mesh": {"file": str(MESHES / "triaxial_tri6.msh")}}
    )
    t = run(cfg, None, progress=False).table
    ref = _driver_path(cfg)
    level = np.maximum(ref["p"], 1.0)
    np.testing.assert_array_less(np.abs(t["p_mean"] - ref["p"]) / level, 1e-9)
    np.testing.assert_array_less(np.abs(np.abs(t["q_mean"]) - ref["q"]) / level, 1e-9)
    np.testing.assert_allclose(t["mean_D"], ref["D"], rtol=0, atol=1e-9)
    assert t["mean_D"][-1] > 1.5
    np.testing.assert_allclose(t["F_platen"], t["F_base"], rtol=1e-9)


def test_a_gmsh_specimen_must_be_the_geometry_and_name_its_faces(tmp_path):
    ring = str(MESHES / "ring_quad9.msh")  # the oedometer ring: its lateral face is "ring"
    with pytest.raises(ValueError, match=r"ring_quad9.msh' has no boundary 'side'"):
        problems.build(fe_config("triaxial", mesh={"file": ring}))
    tri = str(MESHES / "triaxial.msh")
    with pytest.raises(ValueError, match=r"triaxial.msh' has height 0.1 m; geometry.height = 0.2 m"):
        problems.build(fe_config("triaxial", mesh={"file": tri}, geometry={"height": 0.2}))
    with pytest.raises(ValueError, match=r"mesh.file must name a gmsh .msh file; got 'a.vtu'"):
        problems.load(fe_config("triaxial", mesh={"file": "a.vtu"}))

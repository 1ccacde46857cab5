"""The Coulomb ring, the force-controlled rigid platen and the frictional contacts (THEORY
section 9): the smooth limit, the statics of the specimen, the Coulomb law at every wall node,
the first-order effect of mu against the closed form, Janssen, mesh convergence, the bonded
limit and resume."""

from __future__ import annotations

import numpy as np
import pytest
from fem_helpers import interrupt_after

from fem.oedometer import build, programme
from fem.run import run

K0, H, R = 0.4, 0.020, 0.025  # the default slag's K0 and the default cell


def _run(boundary, control="force", targets=(690e6, 1e6), steps=(8, 4), mesh=None, spacing=None):
    """Committed solutions and responses of every step (entry 0: the seated state)."""
    cfg = {
        "boundary": boundary,
        "loading": {"control": control, "targets": list(targets), "steps": list(steps)},
    }
    if spacing or control == "displacement":
        cfg["loading"]["spacing"] = spacing or "linear"
    if mesh:
        cfg["mesh"] = mesh
    oed = build(cfg)
    c = oed.initial()
    states, reports = [c], []
    for t in programme(c.t, oed.config.targets, oed.config.steps, oed.config.spacing):
        c, rep = oed.advance(c, t)
        states.append(c)
        reports.append(rep)
    return oed, states, [oed.response(s) for s in states], reports


def _ratio(rows):
    return np.array([r["F_base"] / r["F_platen"] for r in rows])


@pytest.mark.parametrize("control", ["force", "pressure", "displacement"])
def test_mu_zero_is_the_smooth_ring(control):
    targets = (0.05, 0.01) if control == "displacement" else (690e6, 1e6)
    _, s_states, s_rows, _ = _run({"wall": "smooth"}, control, targets)
    _, c_states, c_rows, _ = _run({"wall": "coulomb", "wall_friction": 0.0}, control, targets)
    for a, b in zip(s_rows, c_rows, strict=True):
        for key, v in a.items():
            assert b[key] == pytest.approx(v, rel=1e-10, abs=1e-10 * abs(a["F_platen"]) + 1e-30)
    for a, b in zip(s_states, c_states, strict=True):
        np.testing.assert_allclose(b.u, a.u, rtol=0, atol=1e-10 * np.abs(a.u).max() + 1e-30)
        np.testing.assert_allclose(b.stress, a.stress, rtol=1e-10, atol=1e-10 * 690e6)


@pytest.mark.parametrize("control", ["force", "pressure", "displacement"])
def test_platen_force_is_base_force_plus_ring_friction(control):
    targets = (0.05, 0.04) if control == "displacement" else (690e6, 1e6)
    _, _, rows, _ = _run({"wall": "coulomb", "wall_friction": 0.3}, control, targets)
    for r in rows[1:]:
        gap = r["F_platen"] - r["F_base"] - r["F_ring"]
        assert abs(gap) <= 1e-8 * r["F_platen"]
        assert r["F_ring"] != 0
    peak = max(rows, key=lambda r: r["F_platen"])
    assert 0.05 < peak["F_ring"] / peak["F_platen"] < 0.5  # the ring carries a part


def test_coulomb_law_holds_at_every_wall_node():
    mu = 0.25
    # a small first unloading increment: part of the ring sticks, the rest slides back up
    oed, states, _, _ = _run(
        {"wall": "coulomb", "wall_friction": mu}, "force", (690e6, 685e6, 1e6), (8, 2, 4)
    )
    seen = {"stick": 0, "slip": 0}
    for prev, c in zip(states[:-1], states[1:], strict=True):
        (w,) = oed.wall_nodes(c)
        N, T, slip = w["N"], w["T"], w["slip"].astype(bool)
        du = c.u[w["tangential"]] - prev.u[w["tangential"]]
        tol = 1e-9 * np.abs(c.f_int).max()
        assert np.all(N > 0)  # the ring confines the soil
        assert np.all(np.abs(T) <= mu * N + tol)
        np.testing.assert_allclose(np.abs(T[slip]), mu * N[slip], rtol=1e-8, atol=tol)
        assert np.all(T[slip] * du[slip] < 0)  # the friction opposes the slip
        assert np.all(np.abs(du[~slip]) <= 1e-12 * H)  # stick: the node does not move
        seen["stick"] += int((~slip).sum())
        seen["slip"] += int(slip.sum())
    assert seen["stick"] > 0 and seen["slip"] > 0  # unloading sticks, loading slips


@pytest.mark.parametrize("mesh", [None, {"nr": 2, "nz": 40}], ids=["default", "fine"])
def test_first_order_in_mu_is_minus_2_K0_H_over_R(mesh):
    """THEORY section 9: at mu -> 0 the stress is uniform, so F_ring = mu K0 sigma_v 2 pi R H
    and d(F_base/F_platen)/d mu = -2 K0 H / R. Every ring node carries its share, the corners
    too (the base's and the platen's, :meth:`fem.boundary.CoulombFriction._corners`), so the
    slope is the closed form's on any mesh: within 1e-5 (it was short by h/(3H), 5.6 % on the
    default mesh, while the corners were left out)."""
    mu1, mu2 = 1e-3, 2e-3
    slopes = []
    for mu in (mu1, mu2):
        oed, _, rows, _ = _run(
            {"wall": "coulomb", "wall_friction": mu}, "force", (1e6,), (1,), mesh
        )
        slopes.append((_ratio(rows)[1] - 1) / mu)
    slope = 2 * slopes[0] - slopes[1]  # Richardson: removes the O(mu) term
    assert slope == pytest.approx(-2 * K0 * H / R, rel=1e-5)
    # the corners' shares: the friction term's force at the base's and the platen's corner
    ring = oed.problem.terms[3]
    assert len(ring.corners) == 2


def test_janssen_at_mu_02():
    """Janssen's exp(-2 mu K H/R), with K the FE's lateral ratio, is within 1.5 % of the FE's
    F_base/F_platen at the peak: the FE's vertical stress is not uniform across a slice and the
    lateral ratio varies along the ring (the comparison is reported in docs/wall_friction.md)."""
    mu = 0.2
    _, _, rows, _ = _run({"wall": "coulomb", "wall_friction": mu}, "force", (690e6,), (8,))
    r = rows[-1]
    janssen = np.exp(-2 * mu * r["lateral_ratio"] * H / R)
    ratio = r["F_base"] / r["F_platen"]
    assert ratio == pytest.approx(janssen, rel=0.015)
    assert ratio < 1 - 0.5 * 2 * mu * K0 * H / R  # friction does take a part of the load


@pytest.mark.slow
def test_base_to_platen_ratio_converges_under_refinement():
    ratios = []
    for n in (1, 2, 4):
        _, _, rows, _ = _run(
            {"wall": "coulomb", "wall_friction": 0.2},
            "force",
            (100e6,),
            (4,),
            {"nr": 4 * n, "nz": 3 * n},
        )
        ratios.append(_ratio(rows)[-1])
    d1, d2 = abs(ratios[1] - ratios[0]), abs(ratios[2] - ratios[1])
    assert d2 < 0.6 * d1  # converging (about first order: the corner nodes' share is O(h))
    assert d2 < 0.01


def test_large_mu_is_the_bonded_ring():
    targets, steps = (50e6,), (4,)
    _, b_states, b_rows, _ = _run({"wall": "rough"}, "force", targets, steps)
    oed, c_states, c_rows, _ = _run(
        {"wall": "coulomb", "wall_friction": 50.0}, "force", targets, steps
    )
    for c in c_states[1:]:
        assert not oed.wall_nodes(c)[0]["slip"].any()  # every node sticks
    for a, b in zip(b_rows[1:], c_rows[1:], strict=True):
        assert b["F_base"] == pytest.approx(a["F_base"], rel=1e-8)
        assert b["F_ring"] == pytest.approx(a["F_ring"], rel=1e-7)
    np.testing.assert_allclose(
        c_states[-1].u, b_states[-1].u, atol=1e-9 * np.abs(b_states[-1].u).max()
    )
    # and the ratio decreases monotonically from smooth to bonded
    ratios = [
        _ratio(_run({"wall": "coulomb", "wall_friction": mu}, "force", targets, steps)[2])[-1]
        for mu in (0.0, 0.1, 0.4)
    ]
    assert ratios[0] > ratios[1] > ratios[2] > _ratio(b_rows)[-1]


def test_force_platen_settles_uniformly_and_carries_the_target():
    oed, states, rows, _ = _run({"wall": "coulomb", "wall_friction": 0.3}, "force", (100e6,), (4,))
    c = states[-1]
    uz = c.u[oed.top_z]
    np.testing.assert_allclose(uz, uz[0], rtol=1e-12)
    assert rows[-1]["F_platen"] == pytest.approx(100e6 * np.pi * R**2, rel=1e-9)
    assert rows[-1]["sigma_v_platen"] == 100e6


@pytest.mark.parametrize("side", ["platen", "base"])
def test_frictional_platen_and_base_contacts(side):
    targets, steps = (100e6,), (4,)
    smooth = _run({"wall": "coulomb", "wall_friction": 0.2}, "force", targets, steps)[2][-1]
    bonded = _run(
        {"wall": "coulomb", "wall_friction": 0.2, side: "bonded"}, "force", targets, steps
    )[2][-1]
    oed, states, rows, _ = _run(
        {"wall": "coulomb", "wall_friction": 0.2, side: "coulomb", f"{side}_friction": 0.3},
        "force",
        targets,
        steps,
    )
    names = {w["name"]: w for w in oed.wall_nodes(states[-1])}
    contact = names[f"{'top' if side == 'platen' else 'base'} friction"]
    assert set(names) == {"ring friction", contact["name"]}
    assert np.all(np.abs(contact["T"]) <= 0.3 * contact["N"] * (1 + 1e-9) + 1e-9)
    for r in (smooth, bonded, rows[-1]):
        assert r["F_platen"] - r["F_base"] - r["F_ring"] == pytest.approx(
            0, abs=1e-8 * r["F_platen"]
        )
    # a rough end restrains the lateral strain there: it changes the ring's share
    assert bonded["F_ring"] != pytest.approx(smooth["F_ring"], rel=1e-4)


@pytest.mark.parametrize(
    "boundary, match",
    [
        ({"wall": "smooth", "wall_friction": 0.2}, r"boundary\.wall_friction = 0\.2 needs"),
        ({"wall": "coulomb", "wall_friction": -0.1}, r"boundary\.wall_friction must be"),
        ({"platen": "glued"}, r"boundary\.platen must be one of"),
        ({"base": "bonded", "base_friction": 0.1}, r"boundary\.base_friction = 0\.1 needs"),
        ({"solver": {"line_search": -1}}, r"solver\.line_search must be an integer >= 0"),
    ],
)
def test_bad_friction_input_names_the_key(boundary, match):
    user = boundary if "solver" in boundary else {"boundary": boundary}
    with pytest.raises(ValueError, match=match):
        build(user)


def test_resume_of_a_coulomb_ring_equals_the_uninterrupted_run(tmp_path):
    cfg = {
        "boundary": {"wall": "coulomb", "wall_friction": 0.2},
        "mesh": {"nr": 3, "nz": 3},
        "loading": {"control": "force", "targets": [100e6, 1e6], "steps": [3, 3]},
    }
    ref = run(cfg, tmp_path / "ref", progress=False)

    stop = interrupt_after(4)  # in unloading: nodes stick and slip

    out = tmp_path / "run"
    with pytest.raises(KeyboardInterrupt):
        run(cfg, out, progress=False, checkpoint=True, on_step=stop)
    res = run(cfg, out, progress=False, resume=True)
    np.testing.assert_array_equal(res.final.u, ref.final.u)
    for a, b in zip(res.final.boundary, ref.final.boundary, strict=True):
        if a is not None:
            np.testing.assert_array_equal(a.anchor, b.anchor)
            np.testing.assert_array_equal(a.slip, b.slip)

    def data(path):  # the CSV without its provenance stamp
        return [line for line in path.read_text().splitlines() if not line.startswith("#")]

    assert data(out / "oedometer.csv") == data(tmp_path / "ref" / "oedometer.csv")


def test_outputs_of_a_coulomb_run(tmp_path):
    """VTU: stick/slip and the wall tractions per wall point; one depth-profile CSV per step
    whose slab means add up to the specimen means; the friction PNGs from the run's CSV."""
    import meshio

    from breakmat.app import oedometer_plots
    from breakmat.io.csvdata import read_columns
    from fem.output import read_vtu_info

    cfg = {
        "boundary": {"wall": "coulomb", "wall_friction": 0.2},
        "loading": {"control": "force", "targets": [100e6, 10e6], "steps": [3, 2]},
    }
    res = run(cfg, tmp_path, progress=False)
    oed = res.oedometer
    for step in range(len(res.table["step"])):
        vtu = tmp_path / f"oedometer_{step:04d}.vtu"
        m = meshio.read(vtu)
        slip = m.point_data["wall_slip"]
        on = slip >= 0
        assert on.sum() == len(oed.ring_z)  # every friction node of the ring, nothing else
        assert set(np.unique(slip[on])) <= {0.0, 1.0}
        tau, sn = m.point_data["wall_shear"][on], m.point_data["wall_normal"][on]
        assert np.all(np.abs(tau) <= 0.2 * sn * (1 + 1e-8) + 1e-3)
        units = read_vtu_info(vtu)["units"]
        assert units["wall_shear"] == "Pa" and units["wall_slip"] == "-"
        prof = read_columns(tmp_path / f"oedometer_depth_{step:04d}.csv")
        assert len(prof["z"]) == oed.config.nz
        # equal slabs: their plain mean is the volume mean of the specimen
        assert np.mean(prof["D"]) == pytest.approx(res.table["mean_D"][step], rel=1e-12)
        assert np.mean(prof["sigma_v"]) == pytest.approx(res.table["sigma_v_mean"][step], rel=1e-9)
    # at the peak the vertical stress falls with depth (the ring carries a part)
    peak = read_columns(tmp_path / "oedometer_depth_0003.csv")
    assert np.all(np.diff(peak["sigma_v"]) > 0)
    pngs = oedometer_plots.response_figures(tmp_path / "oedometer.csv", tmp_path / "png")
    names = {p.name for p in pngs}
    assert {"oedometer_forces.png", "oedometer_apparent.png", "oedometer_depth_D.png"} <= names


def test_reused_factorisation_gives_the_fresh_factorisations_answer():
    """Issue 13's check on the Coulomb ring: GMRES preconditioned by a kept factorisation
    converges to the solution of fresh SuperLU factorisations (to 1e-9), through the reversal."""
    out = {}
    for linear in ("superlu", "superlu-reuse", "superlu-reuse-run"):
        cfg = {
            "boundary": {"wall": "coulomb", "wall_friction": 0.2},
            "loading": {"control": "force", "targets": [690e6, 1e6], "steps": [8, 4]},
            "solver": {"linear": linear},
        }
        oed = build(cfg)
        c = oed.initial()
        for t in programme(c.t, oed.config.targets, oed.config.steps, oed.config.spacing):
            c, _ = oed.advance(c, t)
        out[linear] = c.u
    for linear in ("superlu-reuse", "superlu-reuse-run"):
        np.testing.assert_allclose(
            out[linear], out["superlu"], rtol=0, atol=1e-9 * np.abs(out["superlu"]).max()
        )

"""Rough (no-slip) ring: a non-homogeneous problem; mesh refinement converges the response.

Under pressure control the settlement of the platen at a given pressure converges. Under a
rigid (displacement-controlled) platen the no-slip ring makes the displacement jump from -t H
to 0 at the top corner (R, H): the stress there is singular like 1/rho, and the platen force
grows like log(1/h) with refinement (a property of the boundary-value problem, not of the
discretisation). What reaches the base, and the mean lateral stress, converge.
"""

from __future__ import annotations

import numpy as np
import pytest
from fem_helpers import linear

from fem.mesh import cylinder_mesh
from fem.oedometer import Oedometer

NS = [2, 4, 8, 16]


def _response(n, control, t):
    mat = linear()
    oed = Oedometer(cylinder_mesh(0.025, 0.02, n, n), mat, wall="rough", control=control)
    oed.state0 = mat.initial_state(oed.points_shape)
    c, _ = oed.advance(oed.initial(), t)
    return oed.response(c)


def test_rough_wall_pressure_control_settlement_converges():
    s = np.array([_response(n, "pressure", 1e6)["settlement"] for n in NS])
    d = np.abs(np.diff(s))
    print("\nrough ring, p = 1 MPa: settlement (m) for n =", NS, ":", s, "\ndifferences", d)
    assert np.all(d[1:] < 0.6 * d[:-1])  # Cauchy sequence, rate >= ~0.7 (corner-limited)
    assert d[-1] < 5e-3 * s[-1]
    # wall friction carries part of the load: less settlement than the smooth oedometer
    M = 80e6 * 0.7 / (1.3 * 0.4)
    assert s[-1] < 1e6 / M * 0.02


def test_rough_wall_displacement_control():
    r = [_response(n, "displacement", 1e-2) for n in NS]
    base = np.array([x["sigma_v_base"] for x in r])
    ring = np.array([x["sigma_h_ring"] for x in r])
    platen = np.array([x["sigma_v_platen"] for x in r])
    print("\nrough ring, axial strain 1e-2, n =", NS)
    print("  sigma_v base  ", base)
    print("  sigma_h ring  ", ring)
    print("  sigma_v platen", platen)
    db = np.abs(np.diff(base)) / base[-1]
    print("  relative changes of the base stress", db)
    # the corners' shares of the wall's force (fem.boundary.CornerShares) move O(h^2) of the
    # base's reaction to the ring: it converges at second order
    assert np.all(db[1:] < 0.3 * db[:-1]) and db[-1] < 2e-3
    # exact on every mesh: the virtual field v = (r, 0) gives R F_ring = int (s_rr + s_tt) dV
    # = lambda int tr(eps) dV * 2 + ..., where int (eps_rr + eps_tt) dV = 0 and int eps_zz dV
    # = -t pi R^2 H, so sigma_h = lambda t for the linear material
    assert np.ptp(ring) < 1e-9 * ring[-1]
    # the singular corner: the platen stress grows by a constant per halving of h (log h)
    dp = np.diff(platen)
    assert np.all(dp > 0)
    # (from 4 elements on: the top corner's share of the ring's force, which the platen's
    # reaction no longer counts, is not yet asymptotic on 2)
    assert np.ptp(dp[1:]) < 0.05 * dp[1:].mean()
    # force balance: platen = base + wall friction (2 pi R H tau / pi R^2)
    for x in r:
        assert x["sigma_v_platen"] == pytest.approx(
            x["sigma_v_base"] + x["tau_ring"] * 2 * 0.02 / 0.025, rel=1e-9
        )


def test_rough_ring_breakage_material_converges():
    """Rough ring, ShenLiu2019, 16 x 12 mesh, to 80 kPa. Under the old secant law (no
    potential, no shear strength) many Gauss points at the top corner of the ring separated and
    a step failed at a few kPa unless the tension tangent was tiny; with the hyperelastic law
    (THEORY 3) and the cone q <= M p (THEORY 6) at most one corner point separates and Newton
    converges in a few iterations per step."""
    from fem import config
    from fem.oedometer import build, programme

    cfg = config.load({"boundary": {"wall": "rough"}, "mesh": {"nr": 16, "nz": 12}})
    oed = build(cfg)
    c = oed.initial()
    its, separated = [], 0
    for t in programme(c.t, cfg.targets, cfg.steps, cfg.spacing)[:12]:
        c, rep = oed.advance(c, t)
        its.append(rep.iterations)
        separated = max(separated, int((-c.state.Z[..., :3].sum(-1) <= 0).sum()))
    print("\nrough ring 16 x 12 to 80 kPa: Newton iterations per step", its)
    assert max(its) <= 8 and separated <= 1, its


def test_tension_tangent_is_validated():
    from breakmat import Parameters, ShenLiu2019

    p = Parameters(E=94.79e9, nu=0.09, G_f=77.91, c_s=3.0, r_max=0.85e-3, e0=0.8)
    for bad in (-1.0, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="tension_tangent"):
            ShenLiu2019(p, tension_tangent=bad)


def _rough_default_run(**solver):
    """The default programme (8 x 6 mesh, 40 steps to 690 MPa, 20 back to 1 MPa) with a rough
    ring: the (iterations, cuts, halvings) of every step and the last solution."""
    from fem import config
    from fem.oedometer import build, programme

    cfg = config.load({"boundary": {"wall": "rough"}, "solver": solver})
    oed = build(cfg)
    c = oed.initial()
    steps = []
    for t in programme(c.t, cfg.targets, cfg.steps, cfg.spacing):
        c, rep = oed.advance(c, t)
        steps.append((rep.iterations, rep.cuts, getattr(rep, "backtracks", 0)))
    return np.array(steps), c, oed


def test_rough_ring_default_programme_line_search():
    """Issue 11: on the default mesh the rough ring's unloading from 97 to 70 MPa (step 47) took
    67 Newton iterations and 3 cuts: full Newton steps cycled with period 2 (residuals 1.60e4,
    3.85e3, 1.65e4, 3.72e3, ... N) as Gauss points on the shear cone switched between sliding
    and elastic unloading at every iteration. The line search of fem.solver (halving a
    correction that does not decrease the residual) ends the cycle: every step converges
    without a cut in at most 8 iterations (6 at step 47, 271 in all against 344)."""
    steps, c, oed = _rough_default_run()
    its, cuts, halvings = steps.T
    print("\nrough ring, default mesh: iterations per step", its.tolist())
    print("line-search halvings per step", halvings.tolist())
    assert len(steps) == 60 and not cuts.any()
    assert its.max() <= 8 and its.sum() <= 290
    assert halvings.sum() > 0  # the line search did act (steps 47, 55, 56, 59)
    assert c.t == 1e6

"""Global Newton converges quadratically with a consistent tangent."""

from __future__ import annotations

import logging

import numpy as np
import pytest
from fem_helpers import CubicVolumetric, quadratic_order

from fem.mesh import cylinder_mesh
from fem.oedometer import Oedometer, programme


@pytest.mark.parametrize(
    ("wall", "control", "t"), [("rough", "displacement", 0.02), ("rough", "pressure", 5e6)]
)
def test_quadratic_convergence_nonlinear_elastic(wall, control, t, caplog):
    mat = CubicVolumetric(80e6, 0.3, 3e11)
    oed = Oedometer(
        cylinder_mesh(0.025, 0.02, 4, 4, distortion=0.2), mat, wall=wall, control=control
    )
    oed.state0 = mat.initial_state(oed.points_shape)
    with caplog.at_level(logging.INFO, logger="fem.solver"):
        c, report = oed.advance(oed.initial(), t)
    assert report.cuts == 0
    a = report.attempts[-1]
    print(f"\n{wall}/{control}: residual/scale", [f"{r / a.scale:.2e}" for r in a.residuals])
    assert len(a.residuals) >= 5  # a genuinely nonlinear, non-homogeneous solve
    assert "residuals [" in caplog.text  # the history is logged
    q = quadratic_order(a.residuals, a.scale)
    print("observed orders", np.round(q, 3))
    assert q[-1] > 1.8 and q[-2] > 1.7
    # r_{k+1} <= C r_k^2 over the last iterates with one C
    rho = np.asarray(a.residuals) / a.scale
    C = rho[1:] / rho[:-1] ** 2
    assert np.all(C[-3:] < 5 * C[-3])


def test_quadratic_convergence_shenliu_breaking_step():
    from breakmat.models.shen_liu_2019.material import ShenLiu2019
    from breakmat.models.shen_liu_2019.params import Parameters

    mat = ShenLiu2019(Parameters(E=100e9, nu=0.09, G_f=300.0, c_s=3.0, r_max=1.0e-3, e0=0.6))
    oed = Oedometer(
        cylinder_mesh(0.025, 0.02, 2, 2, distortion=0.2), mat, wall="smooth", control="pressure"
    )
    oed.state0 = mat.initial_state(oed.points_shape, 0.05, 1.5, seating="k0")
    c = oed.initial()
    orders = []
    for t in programme(c.t, [80e6, 300e6], [8, 6], "geometric"):
        D_before = c.state.D.copy()
        c, report = oed.advance(c, t)
        a = report.attempts[-1]
        if np.all(c.state.D > D_before) and len(a.residuals) >= 4:
            orders.append(quadratic_order(a.residuals, a.scale)[-1])
            print(
                f"\nt={t:.3g} Pa breaking: residual/scale",
                [f"{r / a.scale:.2e}" for r in a.residuals],
            )
    assert len(orders) >= 3
    print("observed orders on breaking steps", np.round(orders, 3))
    assert min(orders) > 1.7

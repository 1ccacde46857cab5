"""Patch test: uniform confined compression gives the oedometric stresses exactly."""

from __future__ import annotations

import numpy as np
import pytest
from fem_helpers import E_LIN, NU_LIN, linear

from fem.mesh import cylinder_mesh
from fem.oedometer import Oedometer

LAM = E_LIN * NU_LIN / ((1 + NU_LIN) * (1 - 2 * NU_LIN))
MU = E_LIN / (2 * (1 + NU_LIN))
MESHES = {
    "regular": dict(nr=3, nz=2, distortion=0.0),
    "distorted": dict(nr=4, nz=3, distortion=0.25),
}


def _oedometer(mesh_kw, control, stress0=None):
    mat = linear()
    mesh = cylinder_mesh(
        0.025, 0.020, mesh_kw["nr"], mesh_kw["nz"], distortion=mesh_kw["distortion"], seed=3
    )
    oed = Oedometer(mesh, mat, wall="smooth", control=control)
    oed.state0 = mat.initial_state(oed.points_shape, stress=stress0)
    return oed


@pytest.mark.parametrize("mesh", sorted(MESHES))
def test_displacement_controlled_oedometer_is_exact(mesh):
    oed = _oedometer(MESHES[mesh], "displacement")
    if MESHES[mesh]["distortion"]:
        p = oed.mesh.p
        assert np.ptp(p[0][(p[1] > 0) & (p[1] < 0.02) & (p[0] > 0) & (p[0] < 0.025)]) > 0
    c = oed.initial()
    eps = 2e-3  # compression positive axial strain
    c, report = oed.advance(c, eps)
    assert report.cuts == 0 and report.iterations == 1
    s = c.stress
    ref = (LAM + 2 * MU) * eps
    np.testing.assert_allclose(s[..., 1], -(LAM + 2 * MU) * eps, rtol=1e-10)
    np.testing.assert_allclose(s[..., 0], -LAM * eps, rtol=1e-10)
    np.testing.assert_allclose(s[..., 2], -LAM * eps, rtol=1e-10)
    assert np.max(np.abs(s[..., 3])) < 1e-10 * ref
    r = oed.response(c)
    assert r["sigma_v_platen"] == pytest.approx((LAM + 2 * MU) * eps, rel=1e-10)
    assert r["sigma_v_base"] == pytest.approx((LAM + 2 * MU) * eps, rel=1e-10)
    assert r["sigma_h_ring"] == pytest.approx(LAM * eps, rel=1e-10)
    assert abs(r["tau_ring"]) == 0.0


@pytest.mark.parametrize("mesh", sorted(MESHES))
def test_pressure_controlled_oedometer_with_seating_stress_is_exact(mesh):
    k0 = NU_LIN / (1 - NU_LIN)
    s0 = np.array([k0, 1.0, k0, 0.0]) * -5e3
    oed = _oedometer(MESHES[mesh], "pressure", stress0=s0)
    c = oed.initial()
    assert c.t == pytest.approx(5e3, rel=1e-12)
    p = 3e5
    c, _ = oed.advance(c, p)
    deps = (p - 5e3) / (LAM + 2 * MU)
    np.testing.assert_allclose(c.stress[..., 1], -p, rtol=1e-10)
    np.testing.assert_allclose(c.stress[..., 0], s0[0] - LAM * deps, rtol=1e-10)
    r = oed.response(c)
    assert r["settlement"] == pytest.approx(deps * 0.020, rel=1e-10)
    assert r["sigma_v_base"] == pytest.approx(p, rel=1e-10)

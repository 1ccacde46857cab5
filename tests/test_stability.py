"""Material stability of the stress-from-Z law (breakmat.elasticity, Material stability).

The closed form says: dsigma:dZ > 0 for every dZ if and only if rho = |dev Z|/Z_v < sqrt(12/g_s).
It is checked against the eigenvalues of the symmetric part of the law's own tangent, in random
deviatoric directions and for several K0. The FE part ties the rough-ring Newton failures to it:
the points past the limit sit at the top corner of the ring, and a smooth ring has none.
"""

import numpy as np
import pytest

from breakmat.contract import get_layout
from breakmat.elasticity import (
    shear_factor,
    shear_ratio,
    stable_shear_ratio,
    stress_from_Z,
)

LAYOUT = get_layout("axisymmetric")


def min_second_order_work(Z, g_s):
    """Smallest eigenvalue of sym(dsigma/dZ) over its largest |eigenvalue| (Voigt dot = tensor
    double contraction: stress has tensor shear, Z engineering shear)."""
    _, C, _, _ = stress_from_Z(Z[None], 1.0, g_s, LAYOUT)
    w = np.linalg.eigvalsh(0.5 * (C[0] + C[0].T))
    return w.min() / np.abs(w).max()


@pytest.mark.parametrize("k0", [0.2, 0.4, 0.6])
def test_second_order_work_changes_sign_at_rho_c(k0):
    g_s = shear_factor(k0)
    rho_c = stable_shear_ratio(g_s)
    rng = np.random.default_rng(7)
    for _ in range(20):
        d = rng.normal(size=4)
        d[:3] -= d[:3].mean()  # deviatoric direction, engineering shear in d[3]
        d /= np.sqrt((d[:3] ** 2).sum() + 0.5 * d[3] ** 2)
        zv = rng.uniform(1e-4, 1e-1)
        iso = -zv / 3.0 * np.array([1.0, 1.0, 1.0, 0.0])
        below, above = iso + 0.98 * rho_c * zv * d, iso + 1.02 * rho_c * zv * d
        assert shear_ratio(below) == pytest.approx(0.98 * rho_c, rel=1e-12)
        assert min_second_order_work(below, g_s) > 0
        assert min_second_order_work(above, g_s) < 0


def test_limit_in_stress_terms_and_reference_states():
    g_s = shear_factor(0.4)
    rho_c = stable_shear_ratio(g_s)
    assert rho_c == pytest.approx(np.sqrt(24.0), rel=1e-14)
    # |dev sigma| = 2 G_s |dev Z| = 2 g_s rho p, q = sqrt(3/2)|dev sigma|: q/p = 6 at the limit
    assert np.sqrt(1.5) * 2 * g_s * rho_c == pytest.approx(6.0, rel=1e-14)
    # oedometric Z (axial only): rho = sqrt(2/3); isotropic: 0; separated with shear: inf
    assert shear_ratio(np.array([0.0, -1e-3, 0.0, 0.0])) == pytest.approx(np.sqrt(2 / 3))
    assert shear_ratio(-1e-3 * np.array([1.0, 1.0, 1.0, 0.0])) == pytest.approx(0.0, abs=1e-12)
    assert shear_ratio(np.array([1e-3, 0.0, 0.0, 1e-3])) == np.inf
    assert shear_ratio(np.zeros(4)) == 0.0


def _run(wall, n_steps, nr=16, nz=12):
    from fem import config
    from fem.oedometer import build, programme

    cfg = config.load({"boundary": {"wall": wall}, "mesh": {"nr": nr, "nz": nz}})
    oed = build(cfg)
    c = oed.initial()
    for t in programme(c.t, cfg.targets, cfg.steps, cfg.spacing)[:n_steps]:
        c, _ = oed.advance(c, t)
    return oed, c


def test_rough_ring_corner_points_pass_the_stability_limit():
    """Default specimen, 16 x 12, loaded to 80 kPa: on a rough ring the points past rho_c are at
    the top corner (within two elements of r = R, z = H); on a smooth ring no point is near it."""
    oed, c = _run("rough", 12)
    stab = oed.material.output_fields(c.state, c.stress)["stability"]
    x = oed.basis.mapping.F(oed.basis.quadrature[0])  # (2, nelems, nqp): r, z of the points
    R, H = x[0].max(), x[1].max()
    hr, hz = R / 16, H / 12
    corner = (x[0] > R - 2 * hr) & (x[1] > H - 2 * hz)
    assert np.all(np.isfinite(stab))
    assert np.sum(stab >= 1) >= 3
    assert np.all(corner[stab >= 1])
    assert np.max(stab) > 3  # far past the limit
    assert np.max(stab[~corner]) < 1
    Zv = -c.state.Z[..., :3].sum(-1)
    assert np.any(Zv <= 0) and np.all(stab[Zv <= 0] == 0)  # separated points: 0

    oed, c = _run("smooth", 12)
    stab = oed.material.output_fields(c.state, c.stress)["stability"]
    assert np.max(stab) < 0.2  # oedometric: rho / rho_c = sqrt(2/3) / sqrt(24) = 0.167

"""Homogeneous limit: the smooth-ring oedometer equals one material point, at every Gauss point.

With a smooth ring and a rigid smooth platen the exact solution is u_r = 0, u_z = -t z, so each
Gauss point sees the strain [0, -t, 0, 0]. Driving a single ShenLiu2019 point with the same
axial strain history must give the same stress and gradation to rounding error (1e-9 relative),
on a regular and on a distorted mesh, through loading, unloading and reloading.
"""

from __future__ import annotations

import numpy as np
import pytest

from breakmat.localisation import ellipticity
from fem.mesh import cylinder_mesh
from fem.oedometer import Oedometer, programme

LAM0, D0 = 0.05, 1.5
# load into breakage, unload, reload past the previous maximum
STRAINS = programme(0.0, [0.016, 0.011, 0.019], [10, 4, 6])
N_LOAD, N_UNLOAD = 10, 4


@pytest.fixture(scope="module")
def material():
    from breakmat.models.shen_liu_2019.material import ShenLiu2019
    from breakmat.models.shen_liu_2019.params import Parameters

    return ShenLiu2019(Parameters(E=100e9, nu=0.09, G_f=300.0, c_s=3.0, r_max=1.0e-3, e0=0.6))


@pytest.fixture(scope="module", params=["regular", "distorted"])
def paths(request, material):
    n, dist = (2, 0.0) if request.param == "regular" else (3, 0.25)
    oed = Oedometer(
        cylinder_mesh(0.025, 0.020, n, n, distortion=dist, seed=7),
        material,
        wall="smooth",
        control="displacement",
    )
    oed.state0 = material.initial_state(oed.points_shape, LAM0, D0, seating="k0")
    point = material.initial_state((), LAM0, D0, seating="k0")
    c = oed.initial()
    fe, mp, chi = [], [], []
    for t in STRAINS:
        c, report = oed.advance(c, float(t))
        assert report.cuts == 0  # same increments as the material point
        s, _, point = material.update(np.array([0.0, -t, 0.0, 0.0]), point)
        fe.append((c.stress, c.state, oed.response(c)))
        chi.append(float(ellipticity(c.tangent).min()))
        mp.append((s, point))
    return request.param, fe, mp, chi


def test_every_gauss_point_equals_the_material_point(paths):
    name, fe, mp, _ = paths
    worst = {"stress": 0.0, "lam_min": 0.0, "D": 0.0}
    for (s_fe, st_fe, _), (s_mp, st_mp) in zip(fe, mp, strict=True):
        scale = np.max(np.abs(s_mp))
        worst["stress"] = max(worst["stress"], np.max(np.abs(s_fe - s_mp)) / scale)
        for k in ("lam_min", "D"):
            a, b = getattr(st_fe, k), getattr(st_mp, k)
            worst[k] = max(worst[k], np.max(np.abs(a - b)) / abs(b))
    print(f"\n{name} mesh: worst relative differences FE vs material point:", worst)
    assert all(v < 1e-9 for v in worst.values())
    # the path did break: D rose, lam_min fell
    assert mp[-1][1].D > D0 + 0.2 and mp[-1][1].lam_min < LAM0


def test_unloading_is_stiffer_and_does_not_break(paths):
    _, fe, mp, _ = paths
    sv = np.array([r["sigma_v_platen"] for _, _, r in fe])
    D = np.array([float(st.D) for _, st in mp])
    eps = STRAINS
    peak = N_LOAD - 1
    k_load = (sv[peak] - sv[peak - 1]) / (eps[peak] - eps[peak - 1])
    k_unload = (sv[peak + 1] - sv[peak]) / (eps[peak + 1] - eps[peak])
    print(f"\nloading modulus at the peak {k_load:.4g} Pa, unloading {k_unload:.4g} Pa")
    assert D[peak] > D[peak - 1] > D0  # breaking at the peak
    assert k_unload > 1.2 * k_load
    # D constant during unloading and on reloading up to the previous peak strain
    unload = slice(peak + 1, peak + 1 + N_UNLOAD)
    np.testing.assert_array_equal(D[unload], D[peak])
    back = [i for i in range(peak + 1 + N_UNLOAD, len(eps)) if eps[i] <= eps[peak]]
    np.testing.assert_array_equal(D[back], D[peak])
    assert D[-1] > D[peak]  # breaks again past the previous maximum
    # and the FE gradation follows the same
    D_fe = np.array([st.D.mean() for _, st, _ in fe])
    np.testing.assert_allclose(D_fe, D, rtol=1e-12)


def test_the_oedometric_path_stays_elliptic_through_breakage(paths):
    """Breaking and unloading on the oedometric path (q/p = x below M: no sliding) keep every
    tangent elliptic (breakmat.localisation): the paper's model alone is well posed in the
    oedometer; the cone's sliding is what loses ellipticity (docs/model.md)."""
    *_, chi = paths
    assert min(chi) > 0.5

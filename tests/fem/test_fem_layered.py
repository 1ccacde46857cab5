"""A layered specimen: two gradations stacked in a smooth ring under platen pressure.

Each layer is then in its own homogeneous oedometric state: the same vertical stress, its own
strain and breakage. The layers are given by element centroid height.
"""

from __future__ import annotations

import numpy as np

from fem.run import run


def test_two_layers_break_differently():
    layers = [
        {"z_top": 0.010, "lam_min": 0.05, "D": 1.5},  # lower: well graded
        {"z_top": 0.020, "lam_min": 0.3, "D": 0.5},  # upper: nearly uniform, more crushable
    ]
    cfg = {
        "gradation": {"layers": layers},
        "mesh": {"nr": 2, "nz": 4},
        "loading": {"targets": [300e6], "steps": [6]},
    }
    res = run(cfg, None, progress=False)
    oed, c = res.oedometer, res.final
    zc = oed.mesh.p[1, oed.mesh.t].mean(axis=0)
    low, up = zc < 0.010, zc > 0.010
    st = c.state
    np.testing.assert_array_equal(st.lam_min0[low], 0.05)
    np.testing.assert_array_equal(st.D0[up], 0.5)
    for sel in (low, up):
        d = st.D[sel]
        assert np.ptp(d) < 1e-9 * d.mean()  # homogeneous within the layer
    print(f"\nD after 300 MPa: lower {st.D[low].mean():.4f}, upper {st.D[up].mean():.4f}")
    assert st.D[low].mean() > 1.5 and st.D[up].mean() > 0.5
    assert abs(st.D[low].mean() - st.D[up].mean()) > 0.1
    # same vertical stress everywhere; k0 in both layers
    np.testing.assert_allclose(c.stress[..., 1], -300e6, rtol=1e-8)
    np.testing.assert_allclose(c.stress[..., 0] / c.stress[..., 1], 0.4, rtol=1e-8)
    # each layer strains uniformly, differently
    ezz = np.moveaxis(c.state.strain, -1, 0)[1]
    assert np.ptp(ezz[low]) < 1e-9 * abs(ezz[low]).max()
    assert abs(ezz[low].mean() - ezz[up].mean()) > 1e-3 * abs(ezz).max()

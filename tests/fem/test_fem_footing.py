"""The FE footing (fem.footing): on a linear-elastic layer the settlement of a smooth rigid
punch approaches Boussinesq's half-space solution s = P (1 - nu^2) / (2 a E) as the layer
grows and the mesh is refined; statics hold at every step; the default crushable layer breaks
under the footing."""

from __future__ import annotations

import numpy as np
import pytest
from fem_helpers import fe_config

from fem import problems
from fem.run import run

E, NU, A = 50e6, 0.3, 0.1


def _elastic(size: float, nr_footing: int, nr: int, nz: int, grading: float = 1.2):
    cfg = problems.load(
        fe_config(
            "footing",
            material={"model": "linear_elastic", "E": E, "nu": NU, "p0": 0.0},
            geometry={"footing_radius": A, "layer_radius": size * A, "layer_depth": size * A},
            mesh={"nr_footing": nr_footing, "nr": nr, "nz": nz, "grading": grading},
            loading={"control": "force", "targets": [1e5], "steps": [1]},
            solver={"processes": 1},
        )
    )
    t = run(cfg, None, progress=False).table
    P, s = t["F_footing"][-1], t["settlement"][-1]
    return s / (P * (1 - NU**2) / (2 * A * E)), t


def test_the_rigid_punch_on_a_large_layer():
    """A layer of 100 a: within 2 % of the half-space (the layer's bonded base and smooth far
    side stiffen it by about 1.3 %); refining the mesh changes it by less than 0.3 %."""
    coarse, t = _elastic(100, 8, 30, 34)
    fine, _ = _elastic(100, 12, 48, 52, grading=1.12)
    assert 0.98 < fine < 1.0 and 0.98 < coarse < 1.0
    assert abs(fine - coarse) < 3e-3
    # the finite layer is stiffer, less so as it grows
    small, _ = _elastic(10, 8, 16, 20)
    assert small < coarse
    # statics: the footing's and the surcharge's forces reach the base
    np.testing.assert_allclose(t["F_footing"] + t["F_surcharge"], t["F_base"], rtol=1e-9, atol=1e-6)


@pytest.mark.slow
def test_the_default_crushable_layer_breaks_under_the_footing():
    cfg = problems.load(
        fe_config(
            "footing",
            loading={"targets": [0.01, 0.009], "steps": [10, 2]},
            mesh={"nr_footing": 6, "nr": 10, "nz": 12},
        )
    )
    res = run(cfg, None, progress=False)
    t = res.table
    assert np.all(np.diff(t["bearing"][:11]) > 0) and t["bearing"][-1] < t["bearing"][10]
    np.testing.assert_allclose(t["F_footing"] + t["F_surcharge"], t["F_base"], rtol=1e-8)
    D = np.asarray(res.final.state.D)
    assert D.max() > 1.5 and np.median(D) == pytest.approx(1.0, abs=1e-6)  # a zone


def test_an_over_graded_mesh_is_refused_by_name():
    """The default grading over five times the default's elements makes the last element of
    the depth 1.15 ** 99 = 1.02e6 times the first (the facet quadrature's inverse mapping fails on
    such elements): refused, naming the keys and the grading that would do."""
    cfg = fe_config("footing", mesh={"nr_footing": 8, "nr": 16, "nz": 100})
    with pytest.raises(
        ValueError,
        match=r"mesh.grading = 1.15 over mesh.nz = 100 elements .*"
        r"1.02e\+06 times the first \(at most 1000\).*at most 1.0723 for 100",
    ):
        problems.load(cfg)
    problems.load(
        fe_config("footing", mesh={"nr_footing": 8, "nr": 16, "nz": 100, "grading": 1.07})
    )


def test_depth_profile_one_slab_per_graded_row():
    """The footing's slabs are its element rows (graded towards the surface), so none is empty:
    every mean finite, and the slab means weighted by the slabs' volumes give the layer's mean."""
    cfg = problems.load(
        fe_config(
            "footing",
            material={"model": "linear_elastic", "E": E, "nu": NU, "p0": 0.0},
            mesh={"nr_footing": 4, "nr": 8, "nz": 30, "grading": 1.2},
            loading={"control": "force", "targets": [1e5], "steps": [1]},
            solver={"processes": 1},
        )
    )
    res = run(cfg, None, progress=False)
    ft = res.oedometer
    prof = ft.depth_profile(res.final)
    assert prof["z"].shape == (30,) and np.all(np.diff(prof["z"]) > 0)
    assert np.all(np.isfinite(prof["sigma_v"]))
    w, zq = ft.weights.ravel(), ft.z_points.ravel()
    sv = -np.asarray(res.final.stress)[..., 1].ravel()
    nodes = np.unique(ft.mesh.p[1])
    vol = np.array(
        [w[(zq > lo) & (zq < hi)].sum() for lo, hi in zip(nodes[:-1], nodes[1:], strict=True)]
    )
    assert np.all((prof["z"] > nodes[:-1]) & (prof["z"] < nodes[1:]))
    assert np.sum(vol * prof["sigma_v"]) / vol.sum() == pytest.approx(
        np.sum(w * sv) / w.sum(), rel=1e-12
    )


def test_the_non_elliptic_zone_starts_at_the_footings_edge():
    """The cone's sliding tangent loses ellipticity away from triaxial compression
    (docs/model.md, "Loss of ellipticity on the cone"): under the footing it does so first in
    the passive zone beside its edge, near the surface, and nowhere at the seated state."""
    from breakmat.localisation import ellipticity

    cfg = problems.load(
        fe_config(
            "footing",
            loading={"targets": [0.004], "steps": [4]},
            mesh={"nr_footing": 6, "nr": 10, "nz": 12},
            solver={"processes": 1},
        )
    )
    res = run(cfg, None, progress=False)
    frac = res.table["non_elliptic"]
    assert frac[0] == 0 and frac[1] == 0 and np.all(frac[2:] > 0) and frac[-1] < 0.01
    chi = ellipticity(res.final.tangent)
    basis = res.oedometer.basis
    r, z = basis.mapping.F(basis.quadrature[0])
    depth = res.oedometer.mesh.p[1].max() - z
    bad = chi <= 0
    # the VTU's volume fraction is that of these points (the CSV's column)
    w = res.oedometer.weights
    assert frac[-1] == pytest.approx(w[bad].sum() / w.sum(), rel=1e-12)
    # beside and under the edge, within a footing radius of the surface
    assert np.all((r[bad] > 0.8 * A) & (r[bad] < 4 * A) & (depth[bad] < A))
    # the nearest within the elements that touch the edge (a / 6 wide here)
    assert np.hypot(r[bad] - A, depth[bad]).min() < 0.25 * A

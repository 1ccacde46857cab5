"""Shear strength q <= M p (THEORY 6): the cone, its radial return coupled with the breakage
return, and the consistent tangent of the combined algorithm on every branch.

References: Jaky's formula and M = 6 sin(phi)/(3 - sin(phi)) by hand, the breakage stress (47)
(an independent closed form of the yield), q/p of the returned stress, central differences.
"""

import math

import numpy as np
import pytest
import test_material as tm

import breakmat as bm
from breakmat.models.shen_liu_2019.spec import ShenLiu2019Spec
from breakmat.tensor import invariants

P = tm.P
iso = tm.iso


def test_friction_angle_default_and_validation():
    assert P.friction_angle == pytest.approx(36.869897645844, rel=1e-12)  # asin(0.6)
    assert P.M == pytest.approx(1.5, rel=1e-14)
    p2 = P.replace(k0=0.5, friction_angle=None)
    assert math.sin(math.radians(p2.friction_angle)) == pytest.approx(0.5, rel=1e-14)
    for bad in (0.0, 60.0, -5.0, float("nan")):
        with pytest.raises(ValueError, match="friction_angle"):
            P.replace(friction_angle=bad)
    spec = ShenLiu2019Spec()
    base = dict(E=1e11, nu=0.09, G_f=300.0, c_s=3.0, r_max=1e-3, e0=0.6)
    assert spec.parameters({**base, "friction_angle": 30.0})["friction_angle"] == 30.0
    with pytest.raises(ValueError, match=r"material\.friction_angle.*70"):
        spec.parameters({**base, "friction_angle": 70.0})


def qp(mat, s):
    p, q = invariants(s)
    return p, q, q / p


def check(mat, eps, st, rtol=1e-7):
    """Stress, new state, and the FD error of the tangent."""
    s, C, new = mat.update(eps, st)
    Cn = tm.fd_tangent(mat, eps, st, h=1e-8 * max(1.0, np.abs(eps).max() * 10))
    err = np.abs(C - Cn).max() / np.abs(C).max()
    assert err < rtol, err
    return s, new, err


def on_yield(mat, new, s):
    """p at the end over the breakage stress (47) of the new gradation at the new void ratio."""
    p = invariants(s)[0]
    sf = bm.breakage_stress(
        mat.params, float(new.lam_min), float(new.D), float(mat.void_ratio(new.strain))
    )
    return p / sf


def test_every_branch_end_conditions_and_tangent():
    mat = bm.ShenLiu2019(P)
    M = P.M
    st = mat.initial_state((), 0.1, 1.5, seating="isotropic")
    errs = {}
    # elastic, inside the cone
    s, new, errs["elastic"] = check(mat, iso(0.01, 0.002), st)
    assert new.t == 0 and qp(mat, s)[2] < M
    # sliding: elastic trial far outside the cone, below breakage
    s, new, errs["sliding"] = check(mat, iso(0.01, 0.03), st)
    assert new.t == 0 and qp(mat, s)[2] == pytest.approx(M, rel=1e-12)
    # breaking inside the cone
    s, new, errs["breaking"] = check(mat, iso(0.05, 0.005), st)
    assert new.t > 0 and qp(mat, s)[2] < M
    assert on_yield(mat, new, s) == pytest.approx(1.0, rel=1e-9)
    # breaking and sliding: the returned state is on both surfaces
    s, new, errs["breaking+sliding"] = check(mat, iso(0.05, 0.12), st)
    assert new.t > 0 and qp(mat, s)[2] == pytest.approx(M, rel=1e-12)
    assert on_yield(mat, new, s) == pytest.approx(1.0, rel=1e-9)
    # continuing from there: breaking and sliding again
    s, new2, errs["continued breaking+sliding"] = check(mat, iso(0.055, 0.14), new)
    assert new2.t > new.t and qp(mat, s)[2] == pytest.approx(M, rel=1e-12)
    # crushing jump (a softening start) under shear, sliding
    soft = mat.initial_state((), 0.05, 0.5, seating="isotropic")
    sf = bm.breakage_stress(P, 0.05, 0.5, P.e0)
    ev = 1e-3
    while -mat.update(iso(ev), soft)[0][:3].mean() < 1.05 * sf:
        ev *= 1.2
    s, new, errs["crushing jump+sliding"] = check(mat, iso(ev, 3 * ev), soft)
    assert new.saturated and qp(mat, s)[2] == pytest.approx(M, rel=1e-12)
    # no tension
    s, C, new = mat.update(np.array([1e-3, 1e-3, 1e-3, 5e-3]), st)
    assert np.all(s == 0) and np.all(np.isfinite(C)) and np.linalg.cond(C) < 1e3
    errs["no tension"] = 0.0
    # 3-D, breaking and sliding
    m3 = bm.ShenLiu2019(P, layout="3d")
    s3 = m3.initial_state((), 0.1, 1.5, seating="isotropic")
    eps = np.array([-0.012, -0.032, -0.012, 0.09, -0.06, 0.12])
    s, new, errs["3d breaking+sliding"] = check(m3, eps, s3)
    assert new.t > 0 and qp(m3, s)[2] == pytest.approx(M, rel=1e-12)
    print("\nFD tangent relative error per branch:", {k: f"{v:.1e}" for k, v in errs.items()})


def test_oedometer_is_inside_the_default_cone_and_reaches_a_low_one():
    """Default (Jaky): q/p = x = 1 < M = 1.5 on the oedometric path, sigma_h/sigma_v = K0 exactly,
    breaking or not. With phi = 20 degrees (M = 0.77 < x) the oedometer slides on the cone and
    the lateral ratio rises above K0 (THEORY 6)."""
    mat = bm.ShenLiu2019(P)
    st = mat.initial_state((), 0.1, 1.5, seating="k0")
    for ez in (1e-3, 4e-2, 8e-2):
        s, _, _ = mat.update(np.array([0, -ez, 0, 0.0]), st)
        assert s[0] / s[1] == pytest.approx(P.k0, rel=1e-12)
    low = bm.ShenLiu2019(P.replace(friction_angle=20.0))
    s, _, _ = low.update(np.array([0, -1e-3, 0, 0.0]), low.initial_state((), 0.1, 1.5))
    p, q = invariants(s)
    assert q / p == pytest.approx(low.params.M, rel=1e-12)
    assert s[0] / s[1] > P.k0 + 0.05


def test_energy_driver_recovers_the_paper_on_the_isotropic_axis_and_breaks_earlier_in_shear():
    """THEORY 7: p_Psi = p on the isotropic axis (the same onset and gradation as the paper's
    driver); in the oedometer Psi = (1 + 16 b/9) Theta_0 p^(5/3), so the onset p falls by
    (1 + 16 b/9)^(-3/5) (closed form from the breakage stress (47))."""
    pd = bm.ShenLiu2019(P)
    en = bm.ShenLiu2019(P.replace(breakage_driver="energy"))
    st = pd.initial_state((), 0.1, 1.5, seating="isotropic")
    st_e = en.initial_state((), 0.1, 1.5, seating="isotropic")
    for ev in (0.02, 0.05, 0.08):
        a, b = pd.update(iso(ev), st), en.update(iso(ev), st_e)
        np.testing.assert_allclose(a[0], b[0], rtol=1e-12)
        assert a[2].t == pytest.approx(float(b[2].t), rel=1e-10, abs=1e-14)
    with pytest.raises(ValueError, match="breakage_driver"):
        P.replace(breakage_driver="q")
    # oedometric onset: bisect the axial strain at which t first moves
    b_ = en.law.b
    ratios = []
    for mat in (pd, en):
        s0 = mat.initial_state((), 0.1, 1.5, seating="k0")
        lo, hi = 1e-4, 0.2
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            lo, hi = (
                (mid, hi) if mat.update(np.array([0, -mid, 0, 0.0]), s0)[2].t == 0 else (lo, mid)
            )
        s = mat.update(np.array([0, -lo, 0, 0.0]), s0)[0]
        e = float(mat.void_ratio(np.array([0, -lo, 0, 0.0])))
        ratios.append(invariants(s)[0] / bm.breakage_stress(P, 0.1, 1.5, e))
    assert ratios[0] == pytest.approx(1.0, rel=1e-9)
    assert ratios[1] == pytest.approx((1 + 16 * b_ / 9) ** -0.6, rel=1e-9)

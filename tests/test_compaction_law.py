"""Plastic compaction from breakage (THEORY 10): the parameter, the law in Z, and the update's
end conditions.

References: the modified-Cam-clay normal computed from the stress (breakmat's ``direction``,
written from f = q^2 + M_p^2 p (p - p_c), independent of the coefficients c_v, c_d of the update),
closed forms on the isotropic axis and the oedometric ray, the breakage stress (47).
"""

import math

import numpy as np
import pytest
import test_material as tm

import breakmat as bm
from breakmat.contract import get_layout
from breakmat.models.shen_liu_2019.compaction import CompactionLaw, direction, factors
from breakmat.models.shen_liu_2019.elasticity import HertzPotential, shear_ratio
from breakmat.models.shen_liu_2019.spec import ShenLiu2019Spec
from breakmat.tensor import invariants

P = tm.P
iso = tm.iso


def test_coupling_angle_validation_names_the_fields_and_values():
    assert P.coupling_angle == 0.0 and P.tan2_omega == 0.0
    assert P.replace(coupling_angle=60.0).tan2_omega == pytest.approx(3.0, rel=1e-14)
    for bad in (-1.0, 90.0, 120.0, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="coupling_angle"):
            P.replace(coupling_angle=bad)
    # M_p^2 = x^2 + 3x = 4 for K0 = 0.4: M = 2 at phi = asin(3 M_p/(6 + M_p)) = 48.59 degrees
    assert P.M_p == pytest.approx(2.0, rel=1e-14)
    P.replace(coupling_angle=30.0, friction_angle=48.5)  # M < M_p: accepted
    with pytest.raises(ValueError, match=r"coupling_angle = 30\.0.*friction_angle = 50\.0") as e:
        P.replace(coupling_angle=30.0, friction_angle=50.0)
    assert "M_p = 2" in str(e.value)
    P.replace(coupling_angle=0.0, friction_angle=50.0)  # no compaction: any cone
    spec = ShenLiu2019Spec()
    base = dict(E=1e11, nu=0.09, G_f=300.0, c_s=3.0, r_max=1e-3, e0=0.6)
    assert spec.parameters({**base, "coupling_angle": 60.0})["coupling_angle"] == 60.0
    with pytest.raises(ValueError, match=r"material\.coupling_angle.*87"):
        spec.parameters({**base, "coupling_angle": 87.0})
    with pytest.raises(ValueError, match=r"material\.coupling_angle.*-5"):
        spec.parameters({**base, "coupling_angle": -5.0})
    with pytest.raises(ValueError, match=r"material\.coupling_angle.*friction_angle"):
        spec.parameters({**base, "coupling_angle": 60.0, "friction_angle": 55.0})


def test_outputs_and_energy_terms_appear_with_compaction_only():
    m0, m1 = bm.ShenLiu2019(P), bm.ShenLiu2019(P.replace(coupling_angle=45.0))
    assert "eps_p_v" not in m0.output_units and "dissipated_compaction" not in m0.energy_terms
    assert list(m1.output_units) == [*m0.output_units, "eps_p_v"]
    assert m1.energy_terms == (*m0.energy_terms, "dissipated_compaction")
    st = m1.initial_state((2,), 0.1, 1.5)
    assert list(m1.output_fields(st)) == list(m1.output_units)
    assert set(m1.energy_increments(st, st)) == set(m1.energy_terms)
    assert st.H_p.shape == st.Z.shape and np.all(st.H_p == 0)


@pytest.mark.parametrize("layout", ["axisymmetric", "3d"])
def test_the_update_direction_is_the_cam_clay_normal(layout):
    """Psi g/(sigma:g) from the stress equals -c_v Z_v/3 I + c_d dev Z (the update's form), at
    random states inside the ellipse; sigma : N = 1 and the flow ratio is (M_p^2 - eta^2) : 2 eta."""
    lay = get_layout(layout)
    law = HertzPotential(1e-7, 0.4)
    cl = CompactionLaw(1.0, law.b, 0.4, 1.5)
    rng = np.random.default_rng(7)
    for _ in range(50):
        Z = rng.normal(size=lay.ncomp) * 0.25
        Z[:3] -= 1.0
        sig = law.stress(Z, lay, tangent=False)[0]
        p, q = invariants(sig)
        if not 0 < q / p < math.sqrt(cl.Mp2):
            continue
        N = direction(sig, cl.Mp2)
        assert sig @ N == pytest.approx(1.0, rel=1e-12)
        ev, es = -N[:3].sum(), None
        dev = N.copy()
        dev[:3] += ev / 3.0
        dev[3:] *= 0.5
        es = math.sqrt(2.0 / 3.0 * ((dev[:3] ** 2).sum() + 2.0 * (dev[3:] ** 2).sum()))
        eta = q / p
        assert ev / es == pytest.approx((cl.Mp2 - eta**2) / (2.0 * eta), rel=1e-10)
        Zv = -Z[:3].sum()
        d = Z.copy()
        d[:3] += Zv / 3.0
        cv, cd, _, _ = cl.coef(np.array(shear_ratio(Z) ** 2))
        F = -cv * Zv / 3.0 * np.r_[np.ones(3), np.zeros(lay.ncomp - 3)] + cd * d
        np.testing.assert_allclose(law.energy(Z) * N, F, rtol=1e-10, atol=1e-14 * np.abs(F).max())


@pytest.mark.parametrize("k0", [0.2, 0.3, 0.4, 0.5, 0.6, 0.8])
def test_the_oedometric_ray_and_the_isotropic_axis(k0):
    """THEORY 10: on the ray dH_p is uniaxial (lateral ratio K0 kept) with c_v = c_d = 2/5 (so
    dh_p = -(2/5) tan^2(omega) Z_v d eta), for every K0; on the axis it is isotropic with
    c_v = 2/5; below the ray c_d < c_v and above it c_d > c_v (compaction at fixed strain draws
    rho to the ray)."""
    law = HertzPotential(1e-7, k0)
    x = 3 * (1 - k0) / (1 + 2 * k0)
    cl = CompactionLaw(1.0, law.b, k0, 1.5)
    lay = get_layout("axisymmetric")
    sig = law.stress(np.array([0.0, -1.0, 0.0, 0.0]), lay, tangent=False)[0]
    assert sig[0] / sig[1] == pytest.approx(k0, rel=1e-12)
    N = direction(sig, cl.Mp2)
    assert abs(N[0]) < 1e-14 * abs(N[1]) and N[2] == N[0] and N[3] == 0.0
    cv, cd, _, _ = cl.coef(np.array([2.0 / 3.0, 0.0]))
    assert cv[0] == pytest.approx(0.4, rel=1e-13) and cd[0] == pytest.approx(0.4, rel=1e-13)
    assert cv[1] == pytest.approx(0.4, rel=1e-14)
    assert cl.Mp2 == pytest.approx(x * x + 3 * x, rel=1e-14)
    assert (1 + 16 * law.b / 9) * (1 + 2 * k0) / 3 == pytest.approx(1.0, rel=1e-14)
    N_iso = direction(np.array([-1.0, -1.0, -1.0, 0.0]), cl.Mp2)
    np.testing.assert_allclose(N_iso, [-1 / 3, -1 / 3, -1 / 3, 0.0], rtol=1e-14)
    r2 = np.linspace(0.01, 1.3, 200)
    cv, cd, _, _ = cl.coef(r2)
    inside = law.stress_ratio(np.sqrt(r2)) < math.sqrt(cl.Mp2)
    below, above = inside & (r2 < 2 / 3 - 1e-3), inside & (r2 > 2 / 3 + 1e-3)
    assert np.all(cd[below] < cv[below]) and np.all(cd[above] > cv[above])


def test_the_segment_weight_is_the_integral_it_approximates():
    """beta = E I/eta_a: I is int_0^1 exp(-(1+k) u(lam)) (1 + wh (lam - 1/2)) dlam for the
    quadratic u with u'(0) = nu, u(1) = L (second order in q), phi_1 for linear u; checked by
    quadrature (scipy.integrate.quad), and its derivatives by central differences."""
    from scipy.integrate import quad

    for L, k, nu, wh in [
        (-0.02, 1.3, -0.018, 0.02),
        (-0.1, 5.0, -0.085, -0.01),
        (-0.3, 0.4, -0.3, 0),
    ]:
        E, beta, bL, bk, bn, bw = factors(*(np.array([v]) for v in (L, k, 1.0, nu, wh)))

        def g(lam, L=L, k=k, nu=nu, wh=wh):
            u = nu * lam + (L - nu) * lam * lam
            return np.exp(-(1 + k) * u) * (1 + wh * (lam - 0.5))

        exact = quad(g, 0, 1, epsabs=0, epsrel=1e-13)[0] * math.exp(k * L)
        q = (1 + k) * (L - nu)
        assert beta[0] == pytest.approx(exact, rel=1e-10 + abs(q) ** 3)
        h = 1e-6
        for i, d in enumerate((bL, bk, bn, bw)):
            args = [L, k, 1.0, nu, wh]
            dp, dm = list(args), list(args)
            j = (0, 1, 3, 4)[i]
            dp[j] += h
            dm[j] -= h
            fd = (factors(*map(np.atleast_1d, dp))[1] - factors(*map(np.atleast_1d, dm))[1]) / (
                2 * h
            )
            assert fd[0] == pytest.approx(d[0], rel=1e-7, abs=1e-9)
    E, beta, *_ = factors(np.array([-0.05]), np.array([2.0]), np.array([1.0]))
    z = 3.0 * 0.05
    assert beta[0] == pytest.approx(math.exp(-0.1) * math.expm1(z) / z, rel=1e-14)


@pytest.fixture(scope="module")
def comp():
    return bm.ShenLiu2019(P.replace(coupling_angle=60.0))


def test_no_compaction_without_breakage(comp):
    """Elastic steps, sliding on the cone alone, unloading and reloading below the previous
    maximum leave H_p exactly where it was."""
    st = comp.initial_state((), 0.1, 1.5, seating="isotropic")
    for eps in (iso(0.01), iso(0.01, 0.03)):  # elastic; sliding (q/p = M)
        s, _, new = comp.update(eps, st)
        assert new.t == 0 and np.all(new.H_p == 0) and new.dissipated_compaction == 0
    _, _, loaded = comp.update(iso(0.06), st)
    assert loaded.t > 0 and -loaded.H_p[:3].sum() > 0
    for ev in (0.055, 0.03, 0.05, 0.0599):  # unload, reload below the previous maximum
        _, _, new = comp.update(iso(ev), loaded)
        assert new.t == loaded.t
        np.testing.assert_array_equal(new.H_p, loaded.H_p)


def test_end_of_step_yield_cone_and_k0(comp):
    """Breaking steps end on the yield (the breakage stress (47) at the new gradation and void
    ratio), on the cone where they slide, and the oedometer keeps sigma_r/sigma_z = K0 with a
    uniaxial H_p."""
    st = comp.initial_state((), 0.1, 1.5, seating="isotropic")
    for eps, slides in ((iso(0.05, 0.005), False), (iso(0.05, 0.12), True)):
        s, _, new = comp.update(eps, st)
        p, q = invariants(s)
        sf = bm.breakage_stress(comp.params, float(new.lam_min), float(new.D),
                                float(comp.void_ratio(new.strain)))  # fmt: skip
        assert new.t > 0 and p / sf == pytest.approx(1.0, rel=1e-9)
        assert (q / p == pytest.approx(comp.params.M, rel=1e-12)) if slides else q / p < P.M
        assert new.dissipated_compaction == pytest.approx(3.0 * new.released, rel=1e-12)
    k0 = comp.initial_state((), 0.1, 1.5)
    for ez in (1e-2, 4e-2, 8e-2):
        s, _, new = comp.update(np.array([0, -ez, 0, 0.0]), k0)
        assert s[0] / s[1] == pytest.approx(P.k0, rel=1e-12)
        assert abs(new.H_p[0]) <= 1e-13 * abs(new.H_p[1]) and new.H_p[3] == 0
    assert new.t > 0 and new.H_p[1] < 0

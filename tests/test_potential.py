"""The stored-energy potential Psi(Z) = A Z_v^(5/2) f(rho) of THEORY section 3.

References: the closed forms of THEORY 3 (isotropic axis, oedometric ray), central finite
differences of Psi (stress) and of the stress (Hessian), Gauss-Legendre quadrature of the work
around closed paths, and the eigenvalues of the Hessian.
"""

import numpy as np
import pytest

import breakmat as bm
from breakmat.contract import LAYOUTS
from breakmat.models.shen_liu_2019.elasticity import HertzPotential, shear_ratio
from breakmat.tensor import invariants

THETA0 = 3.1e-7  # Pa^(-2/3), of the order of the paper's sand
AX = LAYOUTS["axisymmetric"]
L3 = LAYOUTS["3d"]


def random_states(n, layout, seed, scale=1e-2):
    rng = np.random.default_rng(seed)
    Z = rng.normal(0.0, 1.0, (n, layout.ncomp)) * scale
    Z[:, :3] -= rng.uniform(0.2, 3.0, (n, 1)) * scale
    return Z


@pytest.mark.parametrize("k0", [0.2, 0.4, 0.6, 0.8])
def test_isotropic_axis_and_oedometric_ray_are_the_papers_law(k0):
    """rho = 0: p = (Z_v/((5/2) Theta_0))^(3/2); oedometric ray: the same p(Z_v) and
    sigma_r/sigma_z = K0, q/p = x = 3(1-K0)/(1+2K0); all to 1e-12."""
    law = HertzPotential(THETA0, k0)
    x = 3 * (1 - k0) / (1 + 2 * k0)
    for Zv in (1e-5, 3e-3, 0.2):
        p_paper = (Zv / (2.5 * THETA0)) ** 1.5
        s, _ = law.stress(np.array([-Zv / 3] * 3 + [0.0]), AX)
        assert np.max(np.abs(s[:3] + p_paper)) <= 1e-12 * p_paper and s[3] == 0
        s, _ = law.stress(np.array([0.0, -Zv, 0.0, 0.0]), AX)
        p, q = invariants(s)
        assert p == pytest.approx(p_paper, rel=1e-12)
        assert s[0] / s[1] == pytest.approx(k0, rel=1e-12)
        assert s[2] / s[1] == pytest.approx(k0, rel=1e-12)
        assert q / p == pytest.approx(x, rel=1e-12)
        # the energy on the isotropic axis is Theta_0 p^(5/3) (THEORY 7)
        E = law.energy(np.array([-Zv / 3] * 3 + [0.0]))
        assert E == pytest.approx(THETA0 * p_paper ** (5 / 3), rel=1e-12)


@pytest.mark.parametrize("layout", [AX, L3])
def test_stress_is_the_gradient_and_tangent_the_hessian(layout):
    """Central differences of Psi give sigma, of sigma give dsigma/dZ (engineering shear in Z,
    tensor shear in sigma: the factor 2 of the shear components is in both)."""
    law = HertzPotential(THETA0, 0.4)
    Z = random_states(40, layout, 1, scale=1e-3)
    rho = shear_ratio(Z)
    Z = Z[rho < 0.95 * law.rho_0]
    s, C = law.stress(Z, layout)
    h = 1e-9
    for j in range(layout.ncomp):
        dZ = np.zeros(layout.ncomp)
        dZ[j] = h
        g = (law.energy(Z + dZ) - law.energy(Z - dZ)) / (2 * h)
        assert np.max(np.abs(g - s[:, j]) / np.abs(s).max(-1)) < 1e-7
        dC = (law.stress(Z + dZ, layout)[0] - law.stress(Z - dZ, layout)[0]) / (2 * h)
        assert np.max(np.abs(dC - C[:, :, j]) / np.abs(C).max((-1, -2))[:, None]) < 1e-6


def test_stress_ratio_rises_monotonically_to_infinity_at_rho_0():
    law = HertzPotential(THETA0, 0.4)
    b = law.b
    r0 = law.rho_0
    assert r0 == pytest.approx(1.571, abs=5e-4)  # THEORY 3
    assert r0**2 == pytest.approx((b + np.sqrt(b * b + 15 * b)) / (3 * b), rel=1e-14)
    rho = np.linspace(0.0, r0 * (1 - 1e-9), 20001)
    R = law.stress_ratio(rho)
    assert R[0] == 0 and np.all(np.diff(R) > 0) and R[-1] > 1e8
    Zv = 1e-2
    for M in (0.5, 1.5, 2.4):
        rm = law.cone_ratio(M)
        assert float(law.stress_ratio(rm)) == pytest.approx(M, rel=1e-13)
        # q/p of an actual state on the cone, in a direction of shear alone
        Z = np.array([-Zv / 3, -Zv / 3, -Zv / 3, 2 * rm * Zv / np.sqrt(2)])
        p, q = invariants(law.stress(Z, AX)[0])
        assert q / p == pytest.approx(M, rel=1e-12)


@pytest.mark.parametrize("k0", [0.2, 0.4, 0.8])
def test_hessian_positive_definite_wherever_p_positive(k0):
    """4000 random 3-D states with p > 0: the smallest eigenvalue of dsigma/dZ is positive,
    also at rho = 0.999 rho_0, where p is nearly 0 and q/p very large."""
    law = HertzPotential(THETA0, k0)
    Z = random_states(8000, L3, 2)
    rho = shear_ratio(Z)
    Z = Z[rho < law.rho_0][:4000]
    assert len(Z) == 4000
    s, C = law.stress(Z, L3)
    assert np.all(invariants(s)[0] > 0)
    lam = np.linalg.eigvalsh(0.5 * (C + np.swapaxes(C, 1, 2)))
    assert np.max(np.abs(C - np.swapaxes(C, 1, 2))) <= 1e-12 * np.abs(C).max()
    assert np.all(lam[:, 0] > 0)
    Zv = 1e-2
    Z1 = np.array([-Zv / 3, -Zv / 3, -Zv / 3, 0.0, 0.0, 2 * 0.999 * law.rho_0 * Zv / np.sqrt(2)])
    s1, C1 = law.stress(Z1, L3)
    p1, q1 = invariants(s1)
    assert p1 > 0 and q1 / p1 > 50 and np.linalg.eigvalsh(C1)[0] > 0


def gauss_cycle_work(law, layout, Zfun, dZfun, n=64, pieces=16):
    """Work of sigma.dZ around the closed path Z(s), s in [0, 1] (Gauss-Legendre, n nodes on
    each of ``pieces`` pieces), and the total |sigma.dZ|."""
    x, w = np.polynomial.legendre.leggauss(n)
    edges = np.linspace(0, 1, pieces + 1)
    W = Wabs = 0.0
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        s = 0.5 * (b - a) * (x + 1) + a
        sig = law.stress(Zfun(s), layout, tangent=False)[0]
        dW = (sig * dZfun(s)).sum(-1) * 0.5 * (b - a) * w
        W += dW.sum()
        Wabs += np.abs(dW).sum()
    return W, Wabs


def test_closed_elastic_Z_cycles_do_no_net_work():
    """sigma = dPsi/dZ: the work around a closed Z path is zero to rounding (1e-13 of the
    total |work|), for cycles that mix compression and shear in every component."""
    law = HertzPotential(THETA0, 0.4)
    rng = np.random.default_rng(3)
    for _ in range(5):
        Z0 = np.array([-4e-3, -6e-3, -4e-3, 0.0, 0.0, 0.0])
        a, c = rng.normal(0, 1.5e-3, (2, 6))

        def Zf(s, Z0=Z0, a=a, c=c):
            return Z0 + np.outer(np.cos(2 * np.pi * s), a) + np.outer(np.sin(4 * np.pi * s), c)

        def dZf(s, a=a, c=c):
            two_pi = 2 * np.pi
            return two_pi * (
                -np.outer(np.sin(two_pi * s), a) + 2 * np.outer(np.cos(2 * two_pi * s), c)
            )

        assert np.all(shear_ratio(Zf(np.linspace(0, 1, 200))) < 0.9 * law.rho_0)
        W, Wabs = gauss_cycle_work(law, L3, Zf, dZf)
        assert abs(W) <= 1e-13 * Wabs, W / Wabs


def strain_cycle_residual(mat, corners, n=400):
    """Net work of a closed strain cycle through the material (elastic, piecewise linear through
    ``corners``), Simpson's rule per segment from n steps, relative to the largest stored
    energy Psi(Z) eta along it."""
    st = mat.initial_state((), 0.1, 1.5, seating="isotropic")
    W = 0.0
    Umax = 0.0
    pts = list(corners) + [corners[0]]
    for e0, e1 in zip(pts[:-1], pts[1:], strict=True):
        s = np.linspace(0.0, 1.0, 2 * n + 1)
        eps = e0 + np.outer(s, e1 - e0)
        sig = np.array([mat.update(e, st)[0] for e in eps])
        f = sig @ (e1 - e0)
        W += (f[0] + f[-1] + 4 * f[1:-1:2].sum() + 2 * f[2:-1:2].sum()) / (6 * n)
        Z = np.array([mat.update(e, st)[2].Z for e in eps[:: 2 * n // 8]])
        Umax = max(Umax, float((mat.law.energy(Z) * bm.eta(0.1, 1.5)).max()))
        assert mat.update(eps[-1], st)[2].t == 0
        p, q = invariants(sig)
        assert np.all(q < 0.999 * mat.params.M * p)  # elastic: no sliding either
    return W / Umax


def test_strain_cycle_residual_is_of_the_order_of_the_strain():
    """In strain the cycle residual comes from the Hertz map H(eps) alone (Z cycles are exact):
    it scales with the strain amplitude (report in docs/performance.md). The old secant law gave
    about 8% of the stored energy on the larger of these cycles."""
    # G_f large enough that the cycles stay elastic (no breakage)
    mat = bm.ShenLiu2019(bm.Parameters(E=100e9, nu=0.09, G_f=3e6, c_s=3.0, r_max=1e-3, e0=0.6))
    out = []
    for ev0, ev1, g in ((1e-4, 3e-4, 1e-4), (0.01, 0.03, 0.01)):
        c = [np.array([-ev0 / 3] * 3 + [0.0]), np.array([-ev1 / 3] * 3 + [0.0])]
        corners = [c[0], c[1], c[1] + [0, 0, 0, g], c[0] + [0, 0, 0, g]]
        out.append(strain_cycle_residual(mat, corners))
    small, large = out
    print(f"strain-cycle residual / max stored: {small:.3e} (eps ~ 3e-4), {large:.3e} (eps ~ 3e-2)")
    assert abs(small) < 3e-4 and abs(large) < 1e-2
    assert abs(large) > 10 * abs(small)  # grows with the strain, as the finite-strain terms do


def test_material_tangent_under_shear_matches_finite_differences():
    """The consistent tangent with the full dsigma/dZ and the deviatoric parts of d alpha/d eps
    and dt/d eps: elastic, onset then hardening, continued hardening and unloading, all with
    shear strains of the order of the volumetric ones (axisymmetric and 3-D)."""
    import test_material as tm

    P = tm.P
    mat = bm.ShenLiu2019(P)
    st = mat.initial_state((), 0.1, 1.5, seating="isotropic")
    shear = np.array([1e-3, -2e-3, 5e-4, 0.0])
    assert mat.update(tm.iso(0.01, 0.004) + shear, st)[2].t == 0
    tm.check_tangent(mat, tm.iso(0.01, 0.004) + shear, st, rtol=1e-8)
    assert mat.update(tm.iso(0.04, 0.01), st)[2].t > 0
    tm.check_tangent(mat, tm.iso(0.04, 0.01), st, rtol=1e-8)
    st2 = mat.update(tm.iso(0.04, 0.01), st)[2]
    assert mat.update(tm.iso(0.045, 0.016), st2)[2].t > st2.t
    tm.check_tangent(mat, tm.iso(0.045, 0.016), st2, rtol=1e-8)
    assert mat.update(tm.iso(0.035, 0.02), st2)[2].t == st2.t
    tm.check_tangent(mat, tm.iso(0.035, 0.02), st2, rtol=1e-8)
    m3 = bm.ShenLiu2019(P, layout="3d")
    s3 = m3.initial_state((), 0.1, 1.5, seating="isotropic")
    eps = np.array([-0.012, -0.016, -0.012, 0.004, -0.003, 0.005])
    assert m3.update(eps, s3)[2].t > 0
    tm.check_tangent(m3, eps, s3, rtol=1e-8)

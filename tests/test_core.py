"""Core relations: the paper's trends (THEORY section 5), quadrature convergence, bad input."""

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

import breakmat as bm
from breakmat.models.shen_liu_2019.micro import eta_LD, nodes_for

PARAMS = bm.Parameters(E=100e9, nu=0.09, G_f=300.0, c_s=3.0, r_max=1e-3, e0=0.6)


def test_reference_values():
    assert bm.eta(0.5, 1.0) == pytest.approx(0.243866145791, rel=1e-11)
    assert bm.eta(0.1, 1.65) == pytest.approx(0.125819695039, rel=1e-11)


@pytest.mark.parametrize("lam", [1e-8, 1e-6, 1e-4, 1e-2, 0.3, 0.999])
@pytest.mark.parametrize("D", [0.0, 1.0, 2.0, 2.7, 3.0])
def test_node_rule_converged(lam, D):
    """The node-count rule is converged: 24 more nodes change eta and its derivatives by < 1e-12."""
    L = np.array([np.log(lam)])
    n = int(nodes_for(L)[0])
    a = eta_LD(L, np.array([D]), order=2)
    b = eta_LD(L, np.array([D]), order=2, n=n + 24)
    assert abs(a[0][0] / b[0][0] - 1) < 1e-12
    scale = abs(b[0][0])
    for x, y in zip(a[1:3], b[1:3], strict=True):
        assert abs(x[0] - y[0]) <= 1e-11 * scale + 1e-10 * abs(y[0])
    for x, y in zip(a[3:], b[3:], strict=True):
        assert abs(x[0] - y[0]) <= 1e-9 * scale + 1e-8 * abs(y[0])


def test_eta_peak_in_D():
    """Fig. 3a: K Theta / p^(1/3) = 3/(5 eta) peaks near D = 1.65 (argmin of eta at Lam = 0.01)."""
    res = minimize_scalar(
        lambda d: float(bm.eta(0.01, d)),
        bounds=(0.5, 2.9),
        method="bounded",
        options={"xatol": 1e-6},
    )
    assert abs(res.x - 1.65) < 0.01


def test_breakage_stress_size_effect():
    """Fig. 4: sigma_f ~ r_max^(-3/5)."""
    r = np.array([1e-4, 1e-3, 1e-2])
    sf = [bm.breakage_stress(PARAMS.replace(r_max=ri), 0.1, 1.5, 0.6) for ri in r]
    slope = np.polyfit(np.log(r), np.log(sf), 1)[0]
    assert slope == pytest.approx(-0.6, abs=1e-6)


def test_bulk_modulus_slope():
    """Fig. 2: K ~ p^(1/3) below breakage."""
    p = np.geomspace(1e4, 1e7, 7)
    K = bm.bulk_modulus(PARAMS, p, 0.1, 1.5, 0.6)
    slope = np.polyfit(np.log(p), np.log(K), 1)[0]
    assert slope == pytest.approx(1 / 3, abs=1e-12)


@pytest.mark.parametrize("lam", [0.01, 0.1, 0.5])
def test_breakage_stress_rises_with_D(lam):
    """Fig. 5: sigma_f rises monotonically in D at fixed Lam (where it is finite)."""
    D = np.linspace(0.3, 2.4, 15)
    sf = bm.breakage_stress(PARAMS, lam, D, 0.6)
    finite = np.isfinite(sf)
    assert finite.sum() >= 10
    assert np.all(np.diff(sf[finite]) > 0)


def test_breakage_stress_formula_and_yield_rule():
    """(47) by hand, and the energy rule raises sigma_f by 2^(3/5)."""
    Q = bm.breakage_q(0.1, 1.5)
    th1 = bm.theta_1(PARAMS.E, PARAMS.nu, PARAMS.c_s)
    by_hand = (PARAMS.G_f / (th1 * PARAMS.r_max * Q)) ** 0.6 / 1.6
    assert bm.breakage_stress(PARAMS, 0.1, 1.5, 0.6) == pytest.approx(by_hand, rel=1e-13)
    ratio = bm.breakage_stress(PARAMS.replace(yield_rule="energy"), 0.1, 1.5, 0.6) / by_hand
    assert ratio == pytest.approx(2**0.6, rel=1e-13)
    y = bm.yield_function(PARAMS, by_hand, 0.1, 1.5, 0.6)
    assert abs(y) < 1e-10 * PARAMS.G_f


def test_breakage_stress_infinite_for_ultimate():
    lam_u, D_u = bm.ultimate_gradation(0.1, 1.5)
    assert 2.4 < D_u < 2.7
    assert np.isinf(bm.breakage_stress(PARAMS, lam_u, D_u + 0.05, 0.6))


def test_omega_dimensions_and_pair_energy():
    """Omega^3 = (9/16)((1-nu^2)/E)^2: the per-particle deflection of a Hertz pair."""
    E, nu, r, f = 70e9, 0.2, 1e-3, 5.0
    Es = E / (2 * (1 - nu**2))
    approach = (9 * f**2 / (16 * Es**2 * (r / 2))) ** (1 / 3)  # Hertz, two spheres radius r
    assert bm.hertz_omega(E, nu) * r ** (-1 / 3) * f ** (2 / 3) == pytest.approx(approach / 2)
    assert bm.hertz_omega(8 * E, nu) == pytest.approx(bm.hertz_omega(E, nu) / 4)


def test_calibration_inverts_the_forward_relations():
    K = bm.bulk_modulus(PARAMS, 2e5, 0.2, 1.2, 0.55)
    assert bm.calibrate_E(K, 2e5, 0.2, 1.2, 0.55, PARAMS.nu, PARAMS.c_s) == pytest.approx(
        PARAMS.E, rel=1e-12
    )
    for rule in ("paper", "energy"):
        P = PARAMS.replace(yield_rule=rule)
        sf = bm.breakage_stress(P, 0.2, 1.2, 0.55)
        G = bm.calibrate_G_f(sf, P.E, P.nu, P.c_s, P.r_max, 0.2, 1.2, 0.55, yield_rule=rule)
        assert G == pytest.approx(P.G_f, rel=1e-12)


def test_Q_is_the_rate_of_eta_along_the_flow():
    """Along dGamma/dtau = F: d eta/dtau = -Q and ds/dtau = 2 (finite difference along F)."""
    lam, D, h = 0.07, 1.8, 1e-6
    F_lam, F_D = bm.flow_direction(lam, D)
    e_p = bm.eta(lam + h * F_lam, D + h * F_D)
    e_m = bm.eta(lam - h * F_lam, D - h * F_D)
    assert (e_p - e_m) / (2 * h) == pytest.approx(-bm.breakage_q(lam, D), rel=1e-7)
    s = lambda a, b: bm.specific_surface(a, b, 1.0)  # noqa: E731
    ds = (s(lam + h * F_lam, D + h * F_D) - s(lam - h * F_lam, D - h * F_D)) / (2 * h)
    assert ds == pytest.approx(2.0, rel=1e-7)


def test_path_table_matches_direct_evaluation():
    path = bm.breakage_path(0.1, 1.5)
    assert path.end == "ultimate"
    rng = np.random.default_rng(1)
    t = rng.uniform(0, path.t_end, 20)
    pt = path.at(t)
    direct = bm.eta(np.exp(pt.L), pt.D)
    assert np.max(np.abs(pt.eta / direct - 1)) < 1e-10
    sd = bm.specific_surface(np.exp(pt.L), pt.D, 1.0)
    assert np.max(np.abs(pt.s / sd - 1)) < 1e-9
    q = bm.breakage_q(np.exp(pt.L), pt.D)
    assert np.max(np.abs(pt.Q - q)) < 1e-9 * path.Q[0]
    # gamma only moves forward: lam_min falls, D rises, s rises
    assert np.all(np.diff(path.L) <= 0) and np.all(np.diff(path.D) >= 0)
    assert np.all(np.diff(path.s) > 0)


def test_path_regimes():
    """THEORY 4: near-uniform starts saturate at D = 3; well-graded ones reach Q = 0 at D ~ 2.5."""
    near_uniform = bm.breakage_path(0.5, 1.0)
    assert near_uniform.end == "D=3"
    assert near_uniform.lam_min[-1] > 0.3
    graded = bm.breakage_path(0.01, 2.0)
    assert graded.end == "ultimate" and 2.4 < graded.D[-1] < 2.7
    assert abs(graded.Q[-1]) < 1e-10
    softening = bm.breakage_path(0.05, 0.5)
    assert softening.end == "lam_floor" and np.all(softening.Q_t > 0)


@pytest.mark.parametrize(
    "call, field",
    [
        (lambda: bm.eta(0.0, 1.0), "lam_min"),
        (lambda: bm.eta(1.0, 1.0), "lam_min"),
        (lambda: bm.eta(0.5, 3.1), "D"),
        (lambda: bm.eta(0.5, -0.1), "D"),
        (lambda: bm.eta(np.nan, 1.0), "lam_min"),
        (lambda: bm.eta(0.5, 1.0, order=3), "order"),
        (lambda: bm.specific_surface(0.5, 1.0, -1.0), "r_max"),
        (lambda: bm.coordination_number(0.01, 0.1, 1.0, 3.0), "lam"),
        (lambda: bm.coordination_number(0.5, 0.1, 1.0, 0.0), "c_s"),
        (lambda: bm.Parameters(E=-1.0, nu=0.1, G_f=1, c_s=3, r_max=1e-3, e0=0.6), "E"),
        (lambda: PARAMS.replace(yield_rule="maximum"), "yield_rule"),
        (lambda: PARAMS.replace(nu=0.5), "nu"),
        (lambda: PARAMS.replace(e0=float("nan")), "e0"),
        (lambda: bm.bulk_modulus(PARAMS, -1.0, 0.1, 1.5, 0.6), "p"),
        (lambda: bm.breakage_stress(PARAMS, 0.1, 1.5, -1.5), "e"),
        (lambda: bm.calibrate_E(-1.0, 1e5, 0.1, 1.5, 0.6, 0.1, 3.0), "K_B"),
        (lambda: bm.breakage_path(0.1, np.inf), "D"),
    ],
)
def test_bad_input_names_the_field(call, field):
    with pytest.raises(ValueError, match=field):
        call()


def test_no_silent_nan_at_domain_edges():
    lam = np.array([1e-8, 0.999, 0.5, 0.5, 0.5])
    D = np.array([3.0, 0.0, 2.0, 3.0, 0.0])
    for order in (0, 1, 2):
        res = bm.eta(lam, D, order=order)
        vals = [res] if order == 0 else [v for v in res if v is not None]
        assert all(np.all(np.isfinite(v)) for v in vals)
    res = bm.specific_surface(lam, D, 1e-3, order=2)
    assert all(np.all(np.isfinite(v)) for v in res)

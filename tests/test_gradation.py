"""Tests of the Gradation object, the sieve fit and the relative breakage indices.

The references are independent of the code under test: eq. (2) is rewritten here as a plain
power law, the integrals are done with ``scipy.integrate.quad``, and the sieve data are
sampled from known gradations.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

from breakmat.models.shen_liu_2019.gradation import Gradation, SieveFit, fit_sieve
from breakmat.models.shen_liu_2019.relative_breakage import (
    einav_breakage,
    hardin_breakage,
    relative_breakage,
)

# --------------------------------------------------------------------------------------------
# Independent references
# --------------------------------------------------------------------------------------------


def passing_ref(g: Gradation, d: float) -> float:
    """Eq. (2) written out directly, as a function of the diameter d in m."""
    x = d / (2.0 * g.r_max)
    if x <= g.lam_min:
        return 0.0
    if x >= 1.0:
        return 1.0
    a = 3.0 - g.D
    if a == 0.0:
        return math.log(x / g.lam_min) / math.log(1.0 / g.lam_min)
    # (x^a - Lam^a) / (1 - Lam^a), with expm1 so that a -> 0 does not cancel
    e_x, e_lam = math.expm1(a * math.log(x)), math.expm1(a * math.log(g.lam_min))
    return (e_x - e_lam) / -e_lam


def _kinks(grads, lo, hi, log=np.log):
    pts = {log(x) for g in grads for x in (g.d_min, g.d_max) if lo < x < hi}
    return sorted(pts)


_QUAD = dict(epsabs=1e-14, epsrel=1e-12, limit=400)


def hardin_ref(g0: Gradation, g: Gradation, cutoff: float) -> float:
    """Hardin's B_r from its definition, integrated over log10(d) with quad."""
    top = max(g0.d_max, g.d_max)
    lo, hi = math.log10(cutoff), math.log10(top)
    pts = _kinks([g0, g], cutoff, top, log=math.log10)
    Bp0 = quad(lambda t: 1.0 - passing_ref(g0, 10.0**t), lo, hi, points=pts, **_QUAD)[0]
    Bt = quad(
        lambda t: passing_ref(g, 10.0**t) - passing_ref(g0, 10.0**t), lo, hi, points=pts, **_QUAD
    )[0]
    return Bt / Bp0


def einav_ref(g0: Gradation, g: Gradation, D_u: float, d_min=None) -> float:
    """Einav's B_r from its definition, integrated over ln(d) with quad."""
    top = max(g0.d_max, g.d_max)
    if d_min is None:

        def F_u(d):
            return min(1.0, (d / g0.d_max) ** (3.0 - D_u))

        bottom = 1e-60  # the power-law tail below is (1e-60 / d_M)^(3-D_u) / (3-D_u): negligible
        pts = _kinks([g0, g], bottom, top)
    else:
        g_u = Gradation(d_min / g0.d_max, D_u, g0.r_max)

        def F_u(d):
            return passing_ref(g_u, d)

        bottom = min(d_min, g0.d_min, g.d_min)
        pts = _kinks([g0, g, g_u], bottom, top)
    lo, hi = math.log(bottom), math.log(top)
    Bt = quad(
        lambda t: passing_ref(g, math.exp(t)) - passing_ref(g0, math.exp(t)),
        lo,
        hi,
        points=pts,
        **_QUAD,
    )[0]
    Bp = quad(
        lambda t: F_u(math.exp(t)) - passing_ref(g0, math.exp(t)), lo, hi, points=pts, **_QUAD
    )[0]
    return Bt / Bp


# --------------------------------------------------------------------------------------------
# Strategies
# --------------------------------------------------------------------------------------------

special_D = st.sampled_from([0.0, 2.0, 3.0])
any_D = st.one_of(special_D, st.floats(0.0, 3.0))
lam_any = st.floats(1e-8, 0.99)
r_any = st.floats(1e-5, 0.1)


@st.composite
def gradations(draw, lam=lam_any, D=any_D, r=r_any):
    return Gradation(draw(lam), draw(D), draw(r))


# --------------------------------------------------------------------------------------------
# Gradation object
# --------------------------------------------------------------------------------------------


def test_sizes_and_diameter_convention():
    g = Gradation(0.1, 2.0, 1e-3)
    assert g.r_min == pytest.approx(1e-4, rel=1e-15)
    assert g.d_max == 2e-3
    assert g.d_min == pytest.approx(2e-4, rel=1e-15)
    # A 1 mm diameter is a 0.5 mm radius: lam = 0.5, M = (0.5 - 0.1) / (1 - 0.1) at D = 2.
    assert float(g.passing(1e-3)) == pytest.approx(0.4 / 0.9, rel=1e-14)
    assert float(g.mass_passing(0.5)) == pytest.approx(0.4 / 0.9, rel=1e-14)


def test_specific_surface_property():
    g = Gradation(0.25, 1.0, 2e-3)
    s = 3.0 * 2.0 * (1.0 - 0.25) / (1.0 - 0.25**2)  # eq. (33) at D = 1
    assert g.specific_surface == pytest.approx(s / 2e-3, rel=1e-13)


def test_gradation_is_frozen():
    g = Gradation(0.1, 2.0, 1e-3)
    with pytest.raises(AttributeError):
        g.D = 2.5


@settings(max_examples=150, deadline=None)
@given(gradations())
def test_passing_monotone_from_0_to_1(g):
    d = np.sort(np.concatenate([np.geomspace(g.d_min / 10, g.d_max * 10, 301), [0.0]]))
    P = g.passing(d)
    assert np.all(np.diff(P) >= -1e-15)
    assert np.all(P[d <= g.d_min] == 0.0)
    assert np.all(P[d >= g.d_max] == 1.0)
    assert float(g.passing(g.d_min)) == 0.0
    assert float(g.passing(g.d_max)) == 1.0
    assert np.all((P >= 0.0) & (P <= 1.0))


@settings(max_examples=100, deadline=None)
@given(gradations(lam=st.floats(1e-6, 0.99)))
def test_passing_matches_power_law(g):
    d = np.geomspace(g.d_min, g.d_max, 41)[1:-1]
    ref = np.array([passing_ref(g, x) for x in d])
    np.testing.assert_allclose(g.passing(d), ref, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("D0", [0.0, 2.0, 3.0])
def test_passing_continuous_at_special_D(D0):
    d = np.geomspace(2e-5, 2e-3, 50)
    P0 = Gradation(0.01, D0, 1e-3).passing(d)
    for eps in (1e-7, -1e-7):
        if 0.0 <= D0 + eps <= 3.0:
            P1 = Gradation(0.01, D0 + eps, 1e-3).passing(d)
            assert np.max(np.abs(P1 - P0)) < 1e-6


def _quad_log(f, lam_min, **kw):
    """int_{lam_min}^1 f(lam) dlam, computed as int f(e^s) e^s ds."""
    return quad(lambda s: f(math.exp(s)) * math.exp(s), math.log(lam_min), 0.0, **_QUAD, **kw)[0]


@settings(max_examples=40, deadline=None)
@given(gradations(lam=st.floats(1e-6, 0.95)))
def test_number_density_integrates_to_one(g):
    total = _quad_log(lambda x: float(g.number_density(x)), g.lam_min)
    assert total == pytest.approx(1.0, abs=1e-10)
    assert float(g.number_density(g.lam_min * 0.5)) == 0.0
    assert float(g.number_density(1.5)) == 0.0


@settings(max_examples=30, deadline=None)
@given(gradations(lam=st.floats(1e-6, 0.95)), st.floats(0.0, 1.0))
def test_mass_passing_is_normalised_lam3_moment_of_number_density(g, frac):
    """dM/dlam = lam^3 p(lam) / int lam^3 p: eqs. (2) and (4) describe the same packing."""

    def moment(x):
        return x**3 * float(g.number_density(x))

    lam = math.exp(frac * math.log(g.lam_min))  # log-uniform in [Lam, 1]
    total = _quad_log(moment, g.lam_min)
    part = quad(
        lambda s: moment(math.exp(s)) * math.exp(s), math.log(g.lam_min), math.log(lam), **_QUAD
    )[0]
    assert float(g.mass_passing(lam)) == pytest.approx(part / total, abs=1e-10)


# --------------------------------------------------------------------------------------------
# Sieve fit
# --------------------------------------------------------------------------------------------

fit_lam = st.floats(1e-4, 0.9)
fit_D = st.floats(0.2, 2.9)
fit_r = st.floats(1e-4, 0.05)
low_D = st.floats(0.0, 2.5)


def _check_fit(fit, g, r_fixed=False):
    fg = fit.gradation
    dense = np.geomspace(g.d_min / 2, g.d_max * 1.5, 400)
    # Measured worst cases over ~600 random and corner gradations: passing 6e-11, D 5e-10,
    # r_max 4e-11 (relative), Lam 1e-10 (relative); the bounds below leave a margin of ~20.
    assert fit.success
    assert fit.rms < 1e-10
    assert np.max(np.abs(fg.passing(dense) - g.passing(dense))) < 1e-9
    assert fg.D == pytest.approx(g.D, abs=1e-8)
    assert fg.r_max == pytest.approx(g.r_max, rel=0.0 if r_fixed else 1e-9)
    # Lam is resolved only where it moves the curve, by about (3-D) Lam^(3-D).
    if (3.0 - g.D) * g.lam_min ** (3.0 - g.D) > 1e-3:
        assert fg.lam_min == pytest.approx(g.lam_min, rel=1e-8)


@settings(max_examples=40, deadline=None)
@given(gradations(lam=fit_lam, D=fit_D, r=fit_r))
def test_fit_reproduces_exact_curve(g):
    d = np.geomspace(g.d_min, g.d_max, 12)
    fit = fit_sieve(d, g.passing(d))
    _check_fit(fit, g)


@settings(max_examples=40, deadline=None)
@given(gradations(lam=fit_lam, D=fit_D, r=fit_r))
def test_fit_reproduces_exact_curve_with_fixed_r_max(g):
    d = np.geomspace(g.d_min, g.d_max, 12)
    fit = fit_sieve(d, g.passing(d), r_max=g.r_max)
    _check_fit(fit, g, r_fixed=True)
    assert fit.gradation.r_max == g.r_max


@settings(max_examples=20, deadline=None)
@given(gradations(lam=fit_lam, D=fit_D, r=fit_r), st.randoms(use_true_random=False))
def test_fit_sieves_beyond_the_ends_any_order_and_percent(g, rnd):
    # 10 sieves spanning the curve plus one retaining everything and one passing everything
    d = np.concatenate(
        [
            [0.7 * g.d_min],
            np.geomspace(g.d_min, g.d_max, 10)[1:-1],
            [0.9999 * g.d_max, 1.4 * g.d_max],
        ]
    )
    perm = list(range(d.size))
    rnd.shuffle(perm)
    d = d[perm]
    P = 100.0 * g.passing(d)
    fit = fit_sieve(d, P, unit="percent")
    _check_fit(fit, g)
    # residuals are in fraction passing, in input row order
    np.testing.assert_array_equal(fit.residuals, fit.gradation.passing(d) - P / 100.0)


def test_fit_resolves_d_min_from_steep_fine_tail():
    """Regression: almost every sieve passes < 1e-3, so Lam moves the cost by ~1e-16 only.

    Without the re-seeded polish, the fit drifts to Lam = 1e-12 with a passing error of 5e-7.
    """
    g = Gradation(0.0003196267682256781, 0.8007685380549356, 0.003288216335739391)
    d = np.geomspace(g.d_min, g.d_max, 12)
    _check_fit(fit_sieve(d, g.passing(d)), g)


def test_from_sieve_returns_the_fitted_gradation():
    g = Gradation(0.05, 2.3, 4e-3)
    d = np.geomspace(g.d_min, g.d_max, 10)
    fit = fit_sieve(d, g.passing(d))
    assert isinstance(fit, SieveFit)
    assert Gradation.from_sieve(d, g.passing(d)) == fit.gradation
    fixed = Gradation.from_sieve(d, g.passing(d), r_max=4e-3)
    assert fixed.r_max == 4e-3
    assert fixed.D == pytest.approx(2.3, abs=1e-8)


@pytest.mark.parametrize("seed", range(6))
def test_fit_noisy_data_has_sensible_residual(seed):
    g = Gradation(0.02, 2.0, 5e-3)
    sigma = 0.01
    d = np.geomspace(g.d_min * 1.2, g.d_max * 0.95, 12)
    rng = np.random.default_rng(seed)
    P = np.maximum.accumulate(np.clip(g.passing(d) + rng.normal(0.0, sigma, d.size), 0.0, 1.0))
    fit = fit_sieve(d, P)
    rms_true = float(np.sqrt(np.mean((g.passing(d) - P) ** 2)))
    # The truth is a feasible point, so the least-squares optimum cannot be worse; with 3
    # parameters for 12 points it cannot be much better either.
    assert fit.rms <= rms_true * (1.0 + 1e-9)
    assert fit.rms >= 0.5 * rms_true
    assert 0.3 * sigma < fit.rms < 1.5 * sigma
    np.testing.assert_allclose(np.sqrt(np.mean(fit.residuals**2)), fit.rms, rtol=1e-14)
    fg = fit.gradation
    assert abs(fg.D - g.D) < 0.15
    assert fg.r_max == pytest.approx(g.r_max, rel=0.05)
    dense = np.geomspace(g.d_min, g.d_max, 200)
    assert np.max(np.abs(fg.passing(dense) - g.passing(dense))) < 3 * sigma


# --------------------------------------------------------------------------------------------
# Relative breakage
# --------------------------------------------------------------------------------------------


@settings(max_examples=60, deadline=None)
@given(
    gradations(
        lam=st.floats(1e-6, 0.95), D=st.one_of(st.sampled_from([0.0, 2.0]), st.floats(0.0, 2.5))
    )
)
def test_breakage_zero_for_identical(g):
    if g.d_max > 0.074e-3:
        assert hardin_breakage(g, g) == 0.0
    assert einav_breakage(g, g, D_u=2.6) == 0.0
    assert einav_breakage(g, g, D_u=2.7, d_min=g.d_min * 1e-3) == 0.0


def _path(n=25):
    """Ever finer gradations: Lam falls and D rises."""
    lam = np.geomspace(0.3, 1e-4, n)
    D = np.linspace(1.0, 2.6, n)
    return [Gradation(x, y, 5e-3) for x, y in zip(lam, D, strict=True)]


def test_breakage_increases_along_a_path_of_finer_gradations():
    path = _path()
    g0 = path[0]
    hardin = np.array([hardin_breakage(g0, g) for g in path])
    einav = np.array([einav_breakage(g0, g) for g in path])
    assert hardin[0] == 0.0 and einav[0] == 0.0
    assert np.all(np.diff(hardin) > 0.0)
    assert np.all(np.diff(einav) > 0.0)
    assert np.all(hardin <= 1.0)
    assert np.all(einav < 1.0)  # still coarser than the untruncated ultimate curve


@pytest.mark.parametrize("lam0", [0.5, 0.1, 1e-3])
def test_breakage_increases_with_D_at_fixed_lam(lam0):
    g0 = Gradation(lam0, 0.5, 1e-2)
    Ds = np.linspace(0.5, 3.0, 26)
    hardin = [hardin_breakage(g0, Gradation(lam0, D, 1e-2)) for D in Ds]
    einav = [einav_breakage(g0, Gradation(lam0, D, 1e-2), d_min=1e-8) for D in Ds]
    assert np.all(np.diff(hardin) > 0.0)
    assert np.all(np.diff(einav) > 0.0)


@settings(max_examples=60, deadline=None)
@given(
    st.floats(1e-5, 0.9),
    st.floats(0.0, 2.5),
    st.floats(0.0, 1.0),
    st.floats(0.0, 1.0),
    st.floats(1e-4, 0.05),
)
def test_finer_current_gives_breakage_in_unit_interval(lam0, D0, t_lam, t_D, r):
    g0 = Gradation(lam0, D0, r)
    g = Gradation(lam0 ** (1.0 + 3.0 * t_lam), D0 + (2.5 - D0) * t_D, r)  # finer everywhere
    if g0.d_max > 0.074e-3:
        assert -1e-12 <= hardin_breakage(g0, g) <= 1.0 + 1e-12
    assert -1e-12 <= einav_breakage(g0, g, D_u=2.6) <= 1.0 + 1e-12


@pytest.mark.parametrize("D_u", [2.5, 2.6, 2.9])
@pytest.mark.parametrize("d_min", [1e-7, 1e-5])
def test_einav_is_one_at_the_truncated_ultimate(D_u, d_min):
    g0 = Gradation(0.3, 1.0, 5e-3)
    ultimate = Gradation(d_min / g0.d_max, D_u, g0.r_max)
    assert einav_breakage(g0, ultimate, D_u=D_u, d_min=d_min) == pytest.approx(1.0, abs=1e-12)


def test_einav_tends_to_one_toward_the_untruncated_ultimate():
    g0 = Gradation(0.3, 1.0, 5e-3)
    lams = np.geomspace(1e-2, 1e-12, 11)
    B = np.array([einav_breakage(g0, Gradation(x, 2.6, 5e-3)) for x in lams])
    assert np.all(np.diff(B) > 0.0)
    assert B[-1] > 0.999
    # By hand, int (F_u - F) dln d = Lam^a (-ln Lam) / (1 - Lam^a) for F = eq. (2) with D = D_u.
    a = 3.0 - 2.6
    Bp = quad(
        lambda t: math.exp(a * t) - passing_ref(g0, g0.d_max * math.exp(t)),
        -400.0,
        0.0,
        points=[math.log(0.3)],
        **_QUAD,
    )[0]
    missing = lams**a * -np.log(lams) / (1.0 - lams**a)
    np.testing.assert_allclose(1.0 - B, missing / Bp, rtol=1e-8)


def test_hardin_is_one_when_everything_passes_the_cutoff():
    g0 = Gradation(0.2, 1.5, 2e-3)
    dust = Gradation(0.1, 2.5, 0.03e-3)  # d_max = 0.06 mm < 0.074 mm
    assert hardin_breakage(g0, dust) == pytest.approx(1.0, abs=1e-15)


BREAKAGE_CASES = [
    (Gradation(0.3, 1.0, 5e-3), Gradation(0.1, 2.0, 5e-3)),
    (Gradation(0.3, 1.0, 5e-3), Gradation(1e-4, 3.0, 5e-3)),
    (Gradation(0.5, 0.0, 5e-3), Gradation(1e-3, 2.5, 5e-3)),
    (Gradation(0.2, 2.0, 1e-3), Gradation(1e-2, 2.4, 1e-3)),  # cutoff inside both curves
    (Gradation(0.01, 1.8, 1e-3), Gradation(1e-3, 2.2, 1e-3)),  # cutoff below the initial d_min
    (Gradation(0.3, 1.0, 5e-3), Gradation(0.05, 2.0, 4e-3)),  # current d_max smaller
    (Gradation(0.3, 1.0, 5e-3), Gradation(0.3, 1.0, 6e-3)),  # coarser: negative B_r
]


@pytest.mark.parametrize(("g0", "g"), BREAKAGE_CASES)
def test_hardin_against_quadrature(g0, g):
    for cutoff in (0.074e-3, 0.5e-3):
        assert hardin_breakage(g0, g, cutoff=cutoff) == pytest.approx(
            hardin_ref(g0, g, cutoff), abs=1e-10
        )


@pytest.mark.parametrize(("g0", "g"), BREAKAGE_CASES)
def test_einav_against_quadrature(g0, g):
    assert einav_breakage(g0, g, D_u=2.6) == pytest.approx(einav_ref(g0, g, 2.6), abs=1e-10)
    assert einav_breakage(g0, g, D_u=2.8, d_min=1e-6) == pytest.approx(
        einav_ref(g0, g, 2.8, d_min=1e-6), abs=1e-10
    )


def test_relative_breakage_of_many_gradations_against_quadrature():
    """The vectorised indices (one call, every branch of the closed forms in one array: cutoff
    below the initial d_min and inside both curves, D at 0, 2 and 3, a coarser current
    gradation) against the quadrature of their definitions, point by point."""
    r = 1e-3
    pairs = [
        ((0.3, 1.0), (0.1, 2.0)),
        ((0.3, 1.0), (1e-4, 3.0)),
        ((0.5, 0.0), (1e-3, 2.5)),
        ((0.2, 2.0), (1e-2, 2.4)),  # the cutoff (0.074 mm) inside both curves
        ((0.01, 1.8), (1e-3, 2.2)),  # the cutoff below the initial d_min
        ((0.3, 1.0), (0.3, 0.5)),  # coarser: negative B_r
        ((0.25, 1.0), (0.25, 1.0)),  # no breakage
    ]
    (lam0, D0), (lam, D) = (np.array(v).T for v in zip(*pairs, strict=True))
    einav, hardin = relative_breakage(lam0.reshape(7, 1), D0[:, None], lam[:, None], D[:, None], r)
    assert einav.shape == hardin.shape == (7, 1)
    for k, ((l0, d0), (l1, d1)) in enumerate(pairs):
        g0, g = Gradation(l0, d0, r), Gradation(l1, d1, r)
        assert einav[k, 0] == pytest.approx(einav_ref(g0, g, 2.6), abs=1e-10)
        assert hardin[k, 0] == pytest.approx(hardin_ref(g0, g, 0.074e-3), abs=1e-10)
    assert einav[-1, 0] == 0.0 and hardin[-1, 0] == 0.0
    assert relative_breakage(lam0, D0, lam, D, r, cutoff=None)[1] is None


def test_relative_breakage_bad_input_names_the_field():
    with pytest.raises(ValueError, match="lam_min0"):
        relative_breakage([0.3, 1.2], 1.0, 0.1, 2.0, 1e-3)
    with pytest.raises(ValueError, match="D must"):
        relative_breakage(0.3, 1.0, 0.1, [2.0, np.nan], 1e-3)
    with pytest.raises(ValueError, match="cutoff"):
        relative_breakage(0.3, 1.0, 0.1, 2.0, 1e-5)  # grains below the 0.074 mm cutoff
    with pytest.raises(ValueError, match=r"lam_min0 = 1e-06, D0 = 3.0, point 1 .* <= 0"):
        relative_breakage([0.3, 1e-6], [1.0, 3.0], 1e-7, 3.0, 1e-3)  # finer than the ultimate


def test_einav_allows_D_u_3_when_truncated():
    g0 = Gradation(0.3, 1.0, 5e-3)
    g = Gradation(1e-2, 2.5, 5e-3)
    assert einav_breakage(g0, g, D_u=3.0, d_min=1e-6) == pytest.approx(
        einav_ref(g0, g, 3.0, d_min=1e-6), abs=1e-10
    )


# --------------------------------------------------------------------------------------------
# Bad input
# --------------------------------------------------------------------------------------------


@settings(max_examples=50, deadline=None)
@given(st.one_of(st.floats(max_value=0.0), st.floats(min_value=1.0), st.just(math.nan)))
def test_bad_lam_min(lam):
    with pytest.raises(ValueError, match="lam_min"):
        Gradation(lam, 2.0, 1e-3)


@settings(max_examples=50, deadline=None)
@given(st.one_of(st.floats(max_value=-1e-300), st.floats(min_value=3.0 + 1e-12), st.just(math.nan)))
def test_bad_D(D):
    with pytest.raises(ValueError, match="D must"):
        Gradation(0.1, D, 1e-3)


@pytest.mark.parametrize("r_max", [-1e-3, 0.0, math.nan, math.inf, "big"])
def test_bad_r_max(r_max):
    with pytest.raises(ValueError, match="r_max"):
        Gradation(0.1, 2.0, r_max)


def test_non_scalar_field():
    with pytest.raises(ValueError, match="D must be a scalar"):
        Gradation(0.1, [2.0, 2.1], 1e-3)


def test_bad_diameter_in_passing():
    with pytest.raises(ValueError, match="diameter"):
        Gradation(0.1, 2.0, 1e-3).passing([1e-3, -1e-3])


D_OK = [1e-4, 3e-4, 1e-3, 3e-3]
P_OK = [0.1, 0.3, 0.7, 1.0]


@pytest.mark.parametrize(
    ("d", "P", "kwargs", "match"),
    [
        (D_OK, P_OK[:3], {}, "same length"),
        (D_OK[:2], P_OK[:2], {}, "at least 3 rows"),
        ([1e-4, -3e-4, 1e-3, 3e-3], P_OK, {}, r"diameters must be > 0.*index \(1,\)"),
        ([1e-4, 0.0, 1e-3, 3e-3], P_OK, {}, "diameters must be > 0"),
        (D_OK, [0.1, 0.3, 1.2, 1.0], {}, r"passing must lie in \[0, 1\].*index \(2,\)"),
        (D_OK, [0.1, -0.3, 0.7, 1.0], {}, "passing must lie in"),
        (D_OK, [10, 30, 70, 101], {"unit": "percent"}, r"passing must lie in \[0, 100\]"),
        (D_OK, [0.1, 0.7, 0.3, 1.0], {}, "passing must not decrease.*row 2"),
        ([3e-3, 1e-3, 3e-4, 1e-4], [1.0, 0.3, 0.7, 0.1], {}, "passing must not decrease.*row 1"),
        ([1e-4, 3e-4, 3e-4, 3e-3], P_OK, {}, "diameters must be distinct; rows 1 and 2"),
        (D_OK, [0.1, math.nan, 0.7, 1.0], {}, "passing must be finite"),
        ([1e-4, math.inf, 1e-3, 3e-3], P_OK, {}, "diameters must be finite"),
        (D_OK, [0.0, 0.0, 0.7, 1.0], {}, "at least 2 values strictly between"),
        (D_OK, P_OK, {"unit": "percentage"}, "unit"),
        (D_OK, P_OK, {"r_max": 0.4e-3}, r"r_max = 0.0004 m is below half the diameter 0.001"),
        (D_OK, P_OK, {"r_max": -1.0}, "r_max must be > 0"),
        ([[1e-4, 3e-4], [1e-3, 3e-3]], [[0.1, 0.3], [0.7, 1.0]], {}, "1-D"),
        (D_OK, P_OK, {"lam_bounds": (0.5, 0.1)}, "lam_bounds"),
        (D_OK, P_OK, {"lam_bounds": (0.0, 0.5)}, "lam_bounds"),
    ],
)
def test_bad_sieve_data(d, P, kwargs, match):
    with pytest.raises(ValueError, match=match):
        fit_sieve(d, P, **kwargs)
    with pytest.raises(ValueError, match=match):
        Gradation.from_sieve(d, P, **kwargs)


def test_fixed_r_max_of_half_the_largest_sieve_is_accepted():
    fit = fit_sieve(D_OK, P_OK, r_max=1.5e-3)
    assert fit.gradation.r_max == 1.5e-3


def test_bad_breakage_arguments():
    g0 = Gradation(0.3, 1.0, 5e-3)
    g = Gradation(0.1, 2.0, 5e-3)
    with pytest.raises(ValueError, match="cutoff"):
        hardin_breakage(g0, g, cutoff=-1.0)
    with pytest.raises(ValueError, match="cutoff = 0.02 m is not below"):
        hardin_breakage(g0, g, cutoff=0.02)
    with pytest.raises(ValueError, match="D_u must be < 3"):
        einav_breakage(g0, g, D_u=3.0)
    with pytest.raises(ValueError, match="D_u must lie in"):
        einav_breakage(g0, g, D_u=3.5)
    with pytest.raises(ValueError, match="d_min must be below"):
        einav_breakage(g0, g, d_min=0.02)
    with pytest.raises(ValueError, match="d_min must be > 0"):
        einav_breakage(g0, g, d_min=0.0)
    with pytest.raises(ValueError, match="breakage potential"):
        einav_breakage(Gradation(1e-4, 2.8, 5e-3), g, D_u=2.6)
    with pytest.raises(TypeError, match="initial"):
        hardin_breakage((0.3, 1.0, 5e-3), g)
    with pytest.raises(TypeError, match="current"):
        einav_breakage(g0, None)

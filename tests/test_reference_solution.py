"""The stress-controlled reference solution (breakmat.models.shen_liu_2019.reference) and the material against it.

The reference integrates the paper's equations (35), (41)/(47) and the path (42) in stress
control; the material (breakmat.models.shen_liu_2019.material) integrates them in strain control with its own return
mapping. Shared building blocks: the breakage path table and theta_1 only.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq

import breakmat.models.shen_liu_2019.material as material_module
from breakmat.models.shen_liu_2019.breakage import (
    BreakagePath,
    breakage_path,
    breakage_q,
    breakage_stress,
    yield_function,
)
from breakmat.models.shen_liu_2019.elasticity import hertz_h
from breakmat.models.shen_liu_2019.material import ShenLiu2019
from breakmat.models.shen_liu_2019.micro import eta as eta_direct
from breakmat.models.shen_liu_2019.micro import theta_1
from breakmat.models.shen_liu_2019.params import Parameters
from breakmat.models.shen_liu_2019.reference import isotropic_reference

HARD = (0.1, 1.5)  # well-graded start: Q decreases along the path (hardening)
SOFT = (0.05, 0.5)  # Q rises along the whole path: a crushing jump to lam_floor


def make_params(**kw):
    base = dict(E=100e9, nu=0.09, G_f=300.0, c_s=3.0, r_max=1e-3, e0=0.6)
    base.update(kw)
    return Parameters(**base)


def theta_0(P):
    return float(theta_1(P.E, P.nu, P.c_s)) * (1.0 + P.e0) ** (2.0 / 3.0)


def h_of(eps_v):
    return hertz_h(np.asarray(eps_v, dtype=float))[0]


def h_inv(h):
    """eps_v from h(eps_v) = 1.5((1 - eps_v)^(-2/3) - 1), without cancellation."""
    return -np.expm1(-1.5 * np.log1p(np.asarray(h) / 1.5))


def iso_strain(eps_v):
    return -eps_v / 3.0 * np.array([1.0, 1.0, 1.0, 0.0])


@pytest.fixture(scope="module")
def hard_path():
    return breakage_path(*HARD)


@pytest.fixture(scope="module", params=["paper", "energy"])
def hard_case(request, hard_path):
    """Reference for the hardening start, dense up to 8x the breakage stress at e0."""
    P = make_params(yield_rule=request.param)
    sf0 = float(breakage_stress(P, *HARD, P.e0))
    ref = isotropic_reference(P, *HARD, p_max=8.0 * sf0, path=hard_path)
    return P, ref


def drive_material(P, lam_min, D, eps_max, n=100, mat=None):
    """n equal isotropic strain steps to eps_max: (eps_v, p, states)."""
    mat = ShenLiu2019(P) if mat is None else mat
    st = mat.initial_state((), lam_min, D, seating="isotropic")
    evs = eps_max * np.arange(1, n + 1) / n
    ps, states = [], []
    for ev in evs:
        sig, _, st = mat.update(iso_strain(ev), st)
        ps.append(-sig[:3].sum() / 3.0)
        states.append(st)
    return evs, np.array(ps), states, mat


# ----------------------------------------------------------------------------- 1. elastic limit


@pytest.mark.parametrize("p0", [1e3, 1e-3])
def test_elastic_limit_matches_closed_form(hard_path, p0):
    """No breakage (huge G_f): h(eps_v) = (5/2) Theta_0 eta (p^(2/3) - p0^(2/3)) to 1e-10."""
    P = make_params(G_f=1e12, p0=p0)
    p_out = np.geomspace(p0, 1e9, 300)
    ref = isotropic_reference(P, *HARD, p_max=1e9, p_out=p_out, path=hard_path)
    assert np.isnan(ref.p_yield) and ref.jumps == []
    assert np.all(ref.t == 0.0)
    eta0 = float(eta_direct(*HARD))
    h_exact = 2.5 * theta_0(P) * eta0 * (p_out ** (2.0 / 3.0) - p0 ** (2.0 / 3.0))
    rel = np.abs(h_of(ref.eps_v[1:]) / h_exact[1:] - 1.0)
    assert rel.max() < 1e-10, rel.max()
    assert ref.eps_v[0] == 0.0 and abs(ref.e[0] - P.e0) < 1e-15
    np.testing.assert_allclose(ref.e, (1 + P.e0) * (1 - ref.eps_v) - 1, rtol=0, atol=1e-15)
    # the inversion used for the strain-driven comparison: p(eps_v) is exact to ~1e-12
    back = ref.p_at_strain(ref.eps_v[1:])
    assert np.max(np.abs(back / p_out[1:] - 1.0)) < 1e-11


# ----------------------------------------------------------------------------- 2. first yield


def test_first_yield_is_breakage_stress(hard_case):
    """First yield at sigma_f (47) with the void ratio at that moment (fixed point), to 1e-8."""
    P, ref = hard_case
    eta0 = float(eta_direct(*HARD))
    c_el = 2.5 * theta_0(P) * eta0
    p = float(breakage_stress(P, *HARD, P.e0))
    for _ in range(60):
        eps = h_inv(c_el * (p ** (2.0 / 3.0) - P.p0 ** (2.0 / 3.0)))
        e = (1 + P.e0) * (1 - eps) - 1
        p_new = float(breakage_stress(P, *HARD, e))
        if abs(p_new / p - 1) < 1e-15:
            break
        p = p_new
    assert abs(ref.p_yield / p - 1.0) < 1e-8, (ref.p_yield, p)
    assert abs(ref.eps_v_yield / eps - 1.0) < 1e-8
    # below yield the gradation is unchanged, above it it has moved
    st = ref.at_p([0.999 * p, 1.001 * p])
    assert st["t"][0] == 0.0 and st["t"][1] > 1e-6
    assert ref.jumps == []


# ----------------------------------------------------------------------------- 3. consistency


def test_yield_consistency_on_breaking_branch(hard_case):
    """y = 0 (41) along the breaking branch, evaluated directly at (lam_min, D), to 1e-8 cG_f."""
    P, ref = hard_case
    br = ref.p > ref.p_yield * (1 + 1e-9)
    assert br.sum() > 20
    y = yield_function(P, ref.p[br], ref.lam_min[br], ref.D[br], ref.e[br])
    assert np.max(np.abs(y)) / (P.c * P.G_f) < 1e-8
    # hardening start: Q decreases and t, D increase along the branch
    Q = breakage_q(ref.lam_min[br], ref.D[br])
    assert np.all(np.diff(Q) < 0)
    assert np.all(np.diff(ref.t[br]) > 0) and np.all(np.diff(ref.D[br]) > 0)
    assert np.all(np.diff(ref.eps_v) > 0)


def test_reference_converged_in_rtol(hard_path):
    """Tightening the tolerance changes the reference by far less than the checks need."""
    P = make_params()
    p_out = np.geomspace(P.p0, 3e8, 60)
    a = isotropic_reference(P, *HARD, p_max=3e8, p_out=p_out, rtol=1e-9, path=hard_path)
    b = isotropic_reference(P, *HARD, p_max=3e8, p_out=p_out, rtol=1e-12, path=hard_path)
    assert np.max(np.abs(a.eps_v[1:] / b.eps_v[1:] - 1)) < 1e-9
    assert np.max(np.abs(a.t - b.t)) < 1e-9


# ----------------------------------------------------------------------------- 4. the key check


def test_material_matches_reference_100_steps(hard_case, record_property):
    """100 equal strain steps to the strain of 5x the first breakage stress: |p/p_ref - 1| < 0.1%."""
    P, ref = hard_case
    assert float(ref.path.Q_t[0]) < 0  # a hardening start
    eps_max = float(ref.at_p([5.0 * ref.p_yield])["eps_v"][0])
    evs, p_mat, states, _ = drive_material(P, *HARD, eps_max)
    p_ref = ref.p_at_strain(evs)
    err = p_mat / p_ref - 1.0
    k = int(np.argmax(np.abs(err)))
    record_property("max_rel_err", float(np.abs(err).max()))
    record_property("at_step", k + 1)
    print(
        f"\n[{P.yield_rule}] max |p/p_ref - 1| = {abs(err[k]):.3e} at step {k + 1}; "
        f"first breaking step {int(np.argmax(p_ref > ref.p_yield)) + 1}"
    )
    elastic = p_ref < ref.p_yield
    assert 30 < elastic.sum() < 70  # both regimes are well represented
    assert np.max(np.abs(err[elastic])) < 1e-9  # elastic steps are exact
    assert np.max(np.abs(err)) < 1e-3
    # the gradation follows the reference too
    t_ref = ref.at_strain(evs)["t"]
    t_mat = np.array([s.t for s in states])
    assert np.max(np.abs(t_mat - t_ref)) < 1e-3 * t_ref.max()


def test_material_converges_to_reference(hard_path):
    """With 10x more steps the material's stress error drops by far more than 10x (2nd order)."""
    P = make_params()
    sf0 = float(breakage_stress(P, *HARD, P.e0))
    ref = isotropic_reference(P, *HARD, p_max=6.0 * sf0, p_out=[P.p0], path=hard_path)
    eps_max = float(ref.at_p([5.0 * ref.p_yield])["eps_v"][0])
    mat = ShenLiu2019(P)
    errs = []
    for n in (100, 1000):
        evs, p_mat, _, _ = drive_material(P, *HARD, eps_max, n=n, mat=mat)
        errs.append(np.max(np.abs(p_mat / ref.p_at_strain(evs) - 1.0)))
    assert errs[1] < 1e-5 and errs[1] < errs[0] / 50, errs


# ----------------------------------------------------------------------------- 5. crushing jump


@pytest.fixture(scope="module")
def soft_case():
    P = make_params()
    mat = ShenLiu2019(P)
    st = mat.initial_state((), *SOFT, seating="isotropic")
    path = mat.paths[int(st.path_id)]
    sf0 = float(breakage_stress(P, *SOFT, P.e0))
    ref = isotropic_reference(P, *SOFT, p_max=1e5 * sf0, path=path)
    return P, mat, path, ref


def test_softening_start_jumps_to_path_end(soft_case):
    P, _, path, ref = soft_case
    assert path.end == "lam_floor" and np.all(path.Q_t > 0)  # Q rises all the way
    assert len(ref.jumps) == 1
    jump = ref.jumps[0]
    assert jump.p == ref.p_yield and jump.eps_v == ref.eps_v_yield
    assert jump.t_before == 0.0 and jump.t_after == path.t_end
    assert ref.p_saturated == ref.p_yield
    # first yield is still the breakage stress (47) at the current void ratio
    e_y = (1 + P.e0) * (1 - ref.eps_v_yield) - 1
    assert abs(ref.p_yield / float(breakage_stress(P, *SOFT, e_y)) - 1) < 1e-8
    # after the jump: saturated, elastic with the final eta, from the jump state
    p = np.geomspace(ref.p_yield * 1.0001, 100 * ref.p_yield, 30)
    st = ref.at_p(p)
    assert np.all(st["t"] == path.t_end)
    np.testing.assert_allclose(st["lam_min"], path.lam_min[-1], rtol=1e-12)
    np.testing.assert_allclose(st["D"], path.D[-1], rtol=1e-12)
    h_exact = h_of(ref.eps_v_yield) + 2.5 * theta_0(P) * path.eta[-1] * (
        p ** (2 / 3) - ref.p_yield ** (2 / 3)
    )
    assert np.max(np.abs(h_of(st["eps_v"]) / h_exact - 1)) < 1e-10
    # at the jump stress itself the state is the one after the jump
    assert ref.at_p([ref.p_yield])["t"][0] == path.t_end


def _soft_drive(soft_case):
    P, mat, path, ref = soft_case
    eps_max = ref.eps_v_yield * 100 / 60.5  # yield in the middle of step 61
    evs, p_mat, states, _ = drive_material(P, *SOFT, eps_max, mat=mat)
    return evs, p_mat, states, ref.p_at_strain(evs)


def test_material_crushing_jump_lands_on_path_end(soft_case):
    P, _, path, ref = soft_case
    evs, p_mat, states, p_ref = _soft_drive(soft_case)
    k_jump = int(np.argmax(evs > ref.eps_v_yield))
    assert k_jump == 60
    for k, st in enumerate(states):
        if k < k_jump:
            assert st.t == 0.0 and not st.saturated
            assert abs(p_mat[k] / p_ref[k] - 1) < 1e-9
        else:
            assert st.t == path.t_end and st.saturated
            assert abs(st.lam_min / path.lam_min[-1] - 1) < 1e-12
            assert abs(st.D - path.D[-1]) < 1e-12


def test_material_stress_after_crushing_jump(soft_case):
    """After the jump the material should follow the reference as closely as on hardening."""
    evs, p_mat, _, p_ref = _soft_drive(soft_case)
    err = p_mat / p_ref - 1.0
    print(
        f"\n[soft] errors at steps 61, 62, 70, 100: {err[60]:.3e} {err[61]:.3e} "
        f"{err[69]:.3e} {err[99]:.3e}"
    )
    assert np.max(np.abs(err)) < 1e-3


# ----------------------------------------------------------------------------- 6. mid-branch jump


def synthetic_path(n=601, q0=0.05, eta=0.12):
    """A path with Q falling, rising and falling again, constant eta, ending at D = 3."""
    t = np.linspace(0.0, 3.0, n)
    Q = q0 * (2 + np.cos(np.pi * t)) * np.exp(-0.3 * t) / 3
    Q_t = q0 / 3 * np.exp(-0.3 * t) * (-np.pi * np.sin(np.pi * t) - 0.3 * (2 + np.cos(np.pi * t)))
    one = np.ones(n)
    return BreakagePath(
        t=t,
        L=np.log(HARD[0]) - 0.2 * t,
        D=HARD[1] + 0.5 * t,
        s=3 + t,
        eta=eta * one,
        Q=Q,
        L_t=-0.2 * one,
        D_t=0.5 * one,
        s_t=one,
        eta_t=0 * one,
        Q_t=Q_t,
        end="D=3",
        lam_floor=1e-8,
    )


def test_hardening_softening_hardening_path(monkeypatch):
    """Constant eta makes the strain breakage independent, so t(p) solves y = 0 directly."""
    path = synthetic_path()
    P = make_params()
    ref = isotropic_reference(P, *HARD, p_max=4e8, p_out=np.geomspace(P.p0, 4e8, 800), path=path)
    kappa = P.c * P.G_f / (float(theta_1(P.E, P.nu, P.c_s)) * P.r_max)
    c_el = 2.5 * theta_0(P) * 0.12

    def state_exact(p):
        eps = h_inv(c_el * (p ** (2 / 3) - P.p0 ** (2 / 3)))
        return eps, kappa / ((1 + P.e0) * (1 - eps) * p) ** (5 / 3)  # Q needed for y = 0

    # one jump, from the Q minimum (Q_t = 0) to the next point with the same Q, then
    # hardening to the path end (D = 3) and saturation
    t_soft = brentq(lambda s: float(path.at(s).Q_t), 1.0, 1.5, xtol=1e-15)
    assert len(ref.jumps) == 1
    jump = ref.jumps[0]
    assert abs(jump.t_before - t_soft) < 1e-10
    assert abs(float(path.at(jump.t_after).Q) / float(path.at(t_soft).Q) - 1) < 1e-12
    assert float(path.at(jump.t_after).Q_t) < 0 and 2.0 < jump.t_after < 3.0
    p_soft = brentq(lambda p: state_exact(p)[1] - float(path.at(t_soft).Q), 1e7, 1e9, xtol=1e-6)
    assert abs(jump.p / p_soft - 1) < 1e-9
    assert ref.p_yield < jump.p < ref.p_saturated < 4e8
    assert abs(state_exact(ref.p_saturated)[1] / float(path.Q[-1]) - 1) < 1e-9
    # strain: closed form everywhere; gradation: Q(t(p)) = kappa / ((1+e) p)^(5/3)
    eps, Qreq = state_exact(ref.p)
    assert np.max(np.abs(h_of(ref.eps_v[1:]) / h_of(eps[1:]) - 1)) < 1e-10
    breaking = (ref.p > ref.p_yield * (1 + 1e-9)) & (ref.p < ref.p_saturated)
    assert breaking.sum() > 50
    Q_ref = path.at(ref.t[breaking]).Q
    assert np.max(np.abs(Q_ref / Qreq[breaking] - 1)) < 1e-9
    # the material walks the same path (injected) and matches step by step
    monkeypatch.setattr(material_module, "breakage_path", lambda *a, **k: path)
    evs, p_mat, states, _ = drive_material(P, *HARD, float(ref.eps_v[-1]))
    st_ref = ref.at_strain(evs)
    assert np.max(np.abs(p_mat / st_ref["p"] - 1)) < 1e-9
    assert np.max(np.abs(np.array([s.t for s in states]) - st_ref["t"])) < 1e-8


def test_rejects_bad_range(hard_path):
    P = make_params()
    with pytest.raises(ValueError, match="p_max"):
        isotropic_reference(P, *HARD, p_max=0.5 * P.p0, path=hard_path)
    with pytest.raises(ValueError, match="p_out"):
        isotropic_reference(P, *HARD, p_max=1e6, p_out=[1e7], path=hard_path)
    with pytest.raises(ValueError, match="path"):
        isotropic_reference(P, 0.2, 1.5, p_max=1e6, path=hard_path)

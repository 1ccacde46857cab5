"""The consistent tangent of the breaking step with compaction (THEORY 10) against central
differences on every branch, and the crushing jump at a fixed strain against its closed forms.

With coupling_angle > 0 the crushing jump happens at the onset strain: the gradation moves while
compaction along Z lowers Psi as eta^tan^2(omega) exactly, so the stress drops by
(eta_j/eta_n)^(3 tan^2(omega)/5) and the landing is where Q eta^tan^2(omega) is back at its onset
value; the energy over the jump is Delta U = -(1 + tan^2 omega) Phi_b (no work is done).
"""

import numpy as np
import pytest
import test_material as tm

import breakmat as bm
from breakmat.tensor import invariants

iso = tm.iso


def check(mat, eps, st, rtol=1e-7):
    s, C, new = mat.update(eps, st)
    Cn = tm.fd_tangent(mat, eps, st, h=1e-8 * max(1.0, np.abs(eps).max() * 10))
    err = np.abs(C - Cn).max() / np.abs(C).max()
    assert err < rtol, err
    return s, new, err


def onset_strain(mat, st, gamma_ratio=0.0):
    """The isotropic strain (with engineering shear gamma_ratio times it) of the onset of
    breakage in one step from ``st`` (bisection on t moving)."""
    lo, hi = 1e-5, 0.3
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        moved = mat.update(iso(mid, gamma_ratio * mid), st)[2].t > st.t
        lo, hi = (lo, mid) if moved else (mid, hi)
    return hi


@pytest.mark.parametrize("omega", [45.0, 70.0])
def test_tangent_on_every_branch(omega):
    mat = bm.ShenLiu2019(tm.P.replace(coupling_angle=omega))
    M = mat.params.M
    st = mat.initial_state((), 0.1, 1.5, seating="isotropic")
    errs = {}
    _, new, errs["elastic"] = check(mat, iso(0.01, 0.002), st)
    assert new.t == 0
    s, new, errs["sliding"] = check(mat, iso(0.01, 0.03), st)
    assert new.t == 0 and np.all(new.H_p == 0)
    s, new, errs["breaking (onset)"] = check(mat, iso(0.05), st)
    assert new.t > 0 and new.dissipated_compaction > 0
    s, nb, errs["breaking (onset, shear)"] = check(mat, iso(0.05, 0.005), st)
    assert nb.t > 0 and invariants(s)[1] / invariants(s)[0] < M
    s, n2, errs["breaking (continued)"] = check(mat, iso(0.055, 0.006), nb)
    assert n2.t > nb.t
    s, nbs, errs["breaking+sliding"] = check(mat, iso(0.05, 0.12), st)
    assert nbs.t > 0 and invariants(s)[1] / invariants(s)[0] == pytest.approx(M, rel=1e-12)
    s, n3, errs["breaking+sliding (continued)"] = check(mat, iso(0.055, 0.14), nbs)
    assert n3.t > nbs.t and invariants(s)[1] / invariants(s)[0] == pytest.approx(M, rel=1e-12)
    s, n4, errs["unloading"] = check(mat, iso(0.045, 0.004), nb)
    assert n4.t == nb.t and np.array_equal(n4.H_p, nb.H_p)
    # a softening start: a crushing jump below omega_crit = 54.4 degrees, compaction-stable
    # hardening above it
    soft = mat.initial_state((), 0.05, 0.5, seating="isotropic")
    ey = onset_strain(mat, soft)
    name = "crushing jump" if omega < 54.4 else "stabilised softening"
    s, nj, errs[name] = check(mat, iso(1.2 * ey, 1e-4), soft)
    assert nj.t > 0
    s, nj, errs[name + "+sliding"] = check(mat, iso(1.2 * ey, 3.6 * ey), soft)
    assert nj.t > 0 and invariants(s)[1] / invariants(s)[0] == pytest.approx(M, rel=1e-12)
    # saturation (D = 3) and elastic after it
    near = mat.initial_state((), 0.5, 1.0, seating="isotropic")
    s, ns, errs["saturation"] = check(mat, iso(0.2, 1e-4), near)
    assert ns.saturated and ns.D == pytest.approx(3.0, abs=1e-12)
    s, n5, errs["after saturation"] = check(mat, iso(0.25, 1e-4), ns)
    assert n5.t == ns.t
    # 3-D, breaking and breaking+sliding
    m3 = bm.ShenLiu2019(mat.params, layout="3d")
    s3 = m3.initial_state((), 0.1, 1.5, seating="isotropic")
    s, _, errs["3d breaking"] = check(
        m3, np.array([-0.012, -0.032, -0.015, 0.009, -0.006, 0.012]), s3
    )
    s, _, errs["3d breaking+sliding"] = check(
        m3, np.array([-0.012, -0.032, -0.012, 0.09, -0.06, 0.12]), s3
    )
    assert invariants(s)[1] / invariants(s)[0] == pytest.approx(M, rel=1e-12)
    print(f"\nomega = {omega}: FD tangent relative error per branch:",
          {k: f"{v:.1e}" for k, v in errs.items()})  # fmt: skip


def test_tangent_of_a_jump_onto_a_hardening_stretch():
    """(0.15, 0.8) jumps below omega_crit = 28.1 degrees onto a hardening stretch of its path,
    then hardens in the same step."""
    mat = bm.ShenLiu2019(tm.P.replace(coupling_angle=20.0))
    part = mat.initial_state((), 0.15, 0.8, seating="isotropic")
    ey = onset_strain(mat, part)
    _, npj, err = check(mat, iso(1.05 * ey, 1e-4), part)
    assert npj.t > 0 and not npj.saturated and mat.paths[int(npj.path_id)].at(npj.t).Q_t < 0


@pytest.mark.parametrize(
    "omega, start", [(30.0, (0.05, 0.5)), (45.0, (0.05, 0.5)), (20.0, (0.15, 0.8))]
)
def test_crushing_jump_at_the_onset_strain_closed_forms(omega, start):
    """Step from the seating state to just past the onset strain (1e-10 more): the stress drops
    by (eta_1/eta_n)^(3 tau/5), Q eta^tau is back at its onset value (unless saturated), and
    U_1 - U* = -(1 + tau) Phi_b with Phi_p = tau Phi_b; the stress-controlled reference shows the
    same instability as a strain jump at constant stress."""
    mat = bm.ShenLiu2019(tm.P.replace(coupling_angle=omega))
    tau = mat.params.tan2_omega
    st = mat.initial_state((), *start, seating="isotropic")
    path = mat.paths[int(st.path_id)]
    ey = onset_strain(mat, st)
    below = mat.update(iso(ey * (1 - 1e-9)), st)
    s1, _, new = mat.update(iso(ey * (1 + 1e-10)), st)
    assert below[2].t == 0 and new.t > 0
    p_star, p1 = invariants(below[0])[0], invariants(s1)[0]
    e0, e1 = path.at(0.0), path.at(float(new.t))
    assert p1 / p_star == pytest.approx((e1.eta / e0.eta) ** (0.6 * tau), rel=1e-6)
    assert p1 < p_star
    if not new.saturated:
        assert e1.Q * e1.eta**tau == pytest.approx(e0.Q * e0.eta**tau, rel=1e-9)
    dU = mat.stored_energy(new) - mat.stored_energy(below[2])
    assert dU == pytest.approx(-(1 + tau) * new.released, rel=1e-6)
    assert new.dissipated_compaction == pytest.approx(tau * new.released, rel=1e-12)
    # eps_p_v: Delta h_p = (2/5) tau/(1 + (2/5) tau) (eta_n Z_v* - eta_1 Z_v1), exact
    assert mat.output_fields(new)["eps_p_v"] > 0
    # under stress control the reference crushes at constant stress with a jump in strain
    _stress_control_collapses(mat.params, start, path, 3 * p_star)


def _stress_control_collapses(params, start, path, p_max):
    """The stress-controlled reference jumps at the onset stress, its strain jumping there."""
    from breakmat.models.shen_liu_2019.reference_compaction import compaction_reference

    ref = compaction_reference(params, *start, p_max, kind="isotropic", path=path)
    assert len(ref.jumps) >= 1 and ref.jumps[0][0] == pytest.approx(ref.sigma_yield, rel=1e-12)
    before = ref.loading([ref.sigma_yield * (1 - 1e-9)])["eps_v"][0]
    after = ref.loading([ref.sigma_yield])["eps_v"][0]
    assert after > before + 1e-4


def test_compaction_stabilises_a_softening_start_under_strain_control():
    """Above omega_crit (Q_t/Q + tan^2(omega) eta_t/eta < 0 at the start; 54.4 degrees for
    (0.05, 0.5)) the strain-driven point does not jump: its gradation moves continuously with
    the strain from the onset, while its stress falls (strain softening); under stress control
    the same start still collapses at the onset stress."""
    mat = bm.ShenLiu2019(tm.P.replace(coupling_angle=60.0))
    st = mat.initial_state((), 0.05, 0.5, seating="isotropic")
    path = mat.paths[int(st.path_id)]
    assert path.Q_t[0] / path.Q[0] + 3.0 * path.eta_t[0] / path.eta[0] < 0
    ey = onset_strain(mat, st)
    out = [mat.update(iso(ey * f), st) for f in (1 + 1e-10, 1 + 1e-6, 1.01, 1.05)]
    t = np.array([float(o[2].t) for o in out])
    p = np.array([invariants(o[0])[0] for o in out])
    assert t[0] < 1e-7 and np.all(np.diff(t) > 0)
    assert t[1] / t[0] == pytest.approx(1e4, rel=1e-2)  # t grows in proportion to the strain
    assert np.all(np.diff(p[1:]) < 0)
    _stress_control_collapses(mat.params, (0.05, 0.5), path, 3 * p[0])

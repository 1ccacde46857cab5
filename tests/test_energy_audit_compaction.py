"""The energy audit with plastic compaction (THEORY 8 and 10), from the work actually done.

W_H = Delta U + Phi_b + Phi_s + Phi_p with W_H the driver's trapezoidal Hertz work, U = eta Psi(Z)
of the states and the dissipations the updates report; its residual must fall at the rate of the
step rule (second order). Phi_p = tan^2(omega) Phi_b is checked against the plastic work measured
from the states, sum (sigma_n + sigma_n+1)/2 . Delta H_p (the state's H_p and stress), which the
update does not use; in FE the volume integrals close the same balance.
"""

import numpy as np
import pytest
import test_energy_audit as ea

import breakmat as bm

OMEGA = 45.0


def residual(T):
    """max |W_H - Delta U - Phi_b - Phi_s - Phi_p| over the path / total |W_H| of the path."""
    r = T["work_H"] - (T["stored"] - T["stored"][0]) - T["released"]
    r = r - T["dissipated_shear"] - T["dissipated_compaction"]
    return float(np.abs(r).max() / np.abs(np.diff(T["work_H"])).sum())


@pytest.mark.parametrize(
    "rule, drv, name",
    [("paper", "p", n) for n in ea.MONOTONE[:3] + ea.CYCLIC]
    + [("energy", "energy", n) for n in ("isotropic", "oedometer", "triaxial")],
)
def test_balance_with_compaction_closes_at_the_rate_of_the_step_rule(rule, drv, name):
    mat = bm.ShenLiu2019(ea.P.replace(yield_rule=rule, breakage_driver=drv, coupling_angle=OMEGA))
    T40, T80 = ea.run(mat, name, 40), ea.run(mat, name, 80)
    r40, r80 = residual(T40), residual(T80)
    # measured: 2.0-2.2e-3 at 80 steps on the compression paths, 1e-5 triaxial, ratios 0.24-0.31
    # (monotone), 0.38-0.81 (cyclic, reversals inside steps)
    assert r80 < 5e-3, (r40, r80)
    assert r80 < (0.35 if name in ea.MONOTONE else 0.85) * r40, (r40, r80)
    tau = mat.params.tan2_omega
    for col in ("released", "dissipated_shear", "surface", "dissipated_compaction"):
        assert np.all(np.diff(T80[col]) >= -1e-9 * np.abs(T80[col]).max()), col
    assert T80["dissipated_compaction"][-1] > 0.05 * T80["work_H"].max() * tau / (1 + tau)
    # compaction is plastic: eps_p_v never decreases
    assert np.all(np.diff(T80["eps_p_v"]) >= 0) and T80["eps_p_v"][-1] > 0


def _plastic_work(mat, strains, st):
    """Strain-driven steps: the compaction dissipation of the updates and the plastic work
    sum (sigma_n + sigma_n+1)/2 . Delta H_p measured from the states."""
    sig0, work = mat.stress(st), 0.0
    first = st
    for eps in strains:
        sig1, _, new = mat.update(eps, st)
        work += 0.5 * float((sig0 + sig1) @ (new.H_p - st.H_p))
        sig0, st = sig1, new
    return work, float(st.dissipated_compaction - first.dissipated_compaction), st


@pytest.mark.parametrize("path", ["isotropic", "oedometer", "shear"])
def test_plastic_work_is_tan2_omega_times_the_released_energy(path):
    """sigma : dH_p = tan^2(omega) dPhi_b (THEORY 10), to the step rule: the measured plastic work
    approaches the update's Phi_p = tan^2(omega) Phi_b at second order (shear: along the cone,
    breaking and sliding)."""
    mat = bm.ShenLiu2019(ea.P.replace(coupling_angle=OMEGA))
    gaps = []
    for n in (40, 80):
        lam = np.linspace(0, 1, n + 1)[1:]
        if path == "isotropic":
            st = mat.initial_state((), 0.1, 1.5, seating="isotropic")
            eps = [-0.08 * x / 3 * np.array([1, 1, 1, 0.0]) for x in lam]
        elif path == "oedometer":
            st = mat.initial_state((), 0.1, 1.5)
            eps = [np.array([0, -0.1 * x, 0, 0.0]) for x in lam]
        else:
            st = mat.initial_state((), 0.1, 1.5, seating="isotropic")
            eps = [
                -0.07 * x / 3 * np.array([1, 1, 1, 0.0]) + np.array([0, 0, 0, 0.1 * x]) for x in lam
            ]
        work, phi_p, end = _plastic_work(mat, eps, st)
        assert end.released > 0 and phi_p == pytest.approx(mat.params.tan2_omega * end.released)
        gaps.append(abs(work / phi_p - 1))
    assert gaps[1] < 5e-3 and gaps[1] < 0.35 * gaps[0], gaps


def test_fe_smooth_ring_equals_the_material_point_with_compaction():
    """The smooth-ring FE oedometer (a homogeneous field) with coupling_angle > 0 equals one
    material point under the same axial strain at every step, to 1e-9 (nothing in fem/ knows
    of compaction)."""
    from fem import config
    from fem.oedometer import build, programme

    user = {
        "material": {"coupling_angle": 60.0},
        "mesh": {"nr": 2, "nz": 2},
        "gradation": {"lam_min": 0.25, "D": 1.0},
        "loading": {
            "control": "displacement",
            "targets": [0.05, 0.03],
            "steps": [6, 2],
            "spacing": "linear",
        },
    }
    cfg = config.load(user)
    oed = build(cfg)
    mat = oed.material
    assert mat.params.coupling_angle == 60.0
    point = mat.initial_state((), 0.25, 1.0, seating="k0")
    c = oed.initial()
    for t in programme(c.t, cfg.targets, cfg.steps, cfg.spacing):
        c, _ = oed.advance(c, float(t))
        s, _, point = mat.update(np.array([0.0, -t, 0.0, 0.0]), point)
        assert np.max(np.abs(c.stress - s)) <= 1e-9 * np.max(np.abs(s))
    assert point.t > 0 and -point.H_p[1] > 0.01

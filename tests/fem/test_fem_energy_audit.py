"""The energy audit of THEORY 8 (and 10, with plastic compaction) as volume integrals in the FE
oedometer's response table."""

import numpy as np
import pytest

from fem.run import run


def balance(material: dict, gradation: dict, wall: str) -> dict:
    """For 16 + 8 and 32 + 16 geometric steps to 400 MPa and back to 1 MPa on a 3 x 3 ring:
    steps -> (max |W_H - Delta U - Phi_b - Phi_s - Phi_p| / total |W_H|, the table), the
    dissipations the table's columns give (Phi_p where the material compacts)."""
    res = {}
    for steps in (16, 32):
        cfg = {
            "material": material,
            "mesh": {"nr": 3, "nz": 3},
            "boundary": {"wall": wall},
            "gradation": gradation,
            "loading": {
                "targets": [400e6, 1e6],
                "steps": [steps, steps // 2],
                "spacing": "geometric",
            },
            "output": {"vtu": False},
        }
        t = run(cfg, progress=False).table
        wh, U = t["energy_work_H"], t["energy_stored"]
        r = wh - (U - U[0]) - t["energy_released"] - t["energy_dissipated_shear"]
        if "energy_dissipated_compaction" in t:
            r = r - t["energy_dissipated_compaction"]
        res[steps] = (np.abs(r).max() / np.abs(np.diff(wh)).sum(), t)
    return res


@pytest.mark.parametrize("wall", ["smooth", "rough"])
def test_fe_balance_of_the_volume_integrals(wall):
    """W_H = Delta U + Phi_b + Phi_s integrated over the specimen closes at the rate of the step
    rule (second order), through breakage, on a homogeneous (smooth) and a non-homogeneous
    (rough, sliding on the cone near the wall) ring; the FE strain work is the driver's."""
    material = {"yield_rule": "energy", "breakage_driver": "energy"}
    res = balance(material, {"lam_min": 0.1, "D": 1.5}, wall)
    (r8, _), (r16, t) = res[16], res[32]
    # measured: smooth 2.3e-2 -> 5.4e-3 (second order), rough 3.0e-2 -> 1.1e-2 (the cone's
    # backward-Euler return near the wall, first order where the stress rotates)
    assert r16 < 2e-2 and r16 < (0.35 if wall == "smooth" else 0.5) * r8, (r8, r16)
    assert t["energy_released"][-1] > 0.02 * t["energy_work_H"].max()
    # energy driver and rule: surface = Phi_b, approached at the rate of the step rule
    # (measured, smooth ring: 0.80 at 16 + 8 steps, 0.94 at 32 + 16)
    gap = [abs(1 - x["energy_surface"][-1] / x["energy_released"][-1]) for _, x in res.values()]
    assert gap[1] < 0.5 * gap[0] and gap[1] < 0.1, gap
    assert np.all(np.diff(t["energy_dissipated_shear"]) >= 0)


@pytest.mark.parametrize("wall", ["smooth", "rough"])
def test_fe_balance_with_compaction(wall):
    """The FE volume integrals close W_H = Delta U + Phi_b + Phi_s + Phi_p at the step rule's rate
    on the smooth ring (homogeneous) and the rough one (sliding on the cone near the wall), and
    the compaction column is the tan^2(omega) share of the released energy."""
    res = balance({"coupling_angle": 60.0}, {"lam_min": 0.25, "D": 1.0}, wall)
    (r16, _), (r32, t) = res[16], res[32]
    # measured: smooth 2.4e-2 -> 5.6e-3, rough 3.5e-2 -> 1.1e-2 (as without compaction)
    assert r32 < 2e-2 and r32 < (0.35 if wall == "smooth" else 0.6) * r16, (r16, r32)
    np.testing.assert_allclose(
        t["energy_dissipated_compaction"], 3.0 * t["energy_released"], rtol=1e-10
    )
    assert t["mean_eps_p_v"][-1] > 0.01 and np.all(np.diff(t["mean_eps_p_v"]) >= -1e-15)

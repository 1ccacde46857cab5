r"""Drained triaxial compression of a crushable sand with the two breakage drivers side by side.

Objective
    Show what ``breakage_driver`` changes under shear. The same specimen (the paper's grains:
    E = 100 GPa, G_f = 300 J/m^2, r_max = 1 mm, e0 = 0.6; initial gradation Lam = 0.1,
    D = 1.5) is seated isotropically, compressed isotropically to the cell pressure
    sigma_c = 30 MPa, then sheared in drained triaxial compression at constant cell pressure
    to an axial strain of 5 % (:func:`breakmat.driver.triaxial`), once with
    ``breakage_driver = "p"`` (the paper: breakage is driven by the mean stress alone) and once
    with ``"energy"`` (driven by the stored energy, which also rises with the stress ratio,
    THEORY 7).

Equations
    Stress from the potential :math:`\sigma = \partial\Psi/\partial Z`,
    :math:`\Psi = A Z_v^{5/2}(1 + 2b\rho^2 + b\rho^4)` (THEORY 3); the shear cone
    :math:`q \le Mp` with M from ``friction_angle`` (default Jaky's 36.87 degrees for
    K0 = 0.4, M = 1.5; THEORY 6). At failure on the cone, at constant cell pressure,
    :math:`\sigma_v = \sigma_c (3 + 2M)/(3 - M)`, i.e. p = 2 sigma_c = 60 MPa, a little above the
    isotropic breakage onset of about 48.7 MPa. The isotropic onset is the same for both
    drivers; under shear the "p" driver breaks only once p passes it, the "energy" driver
    earlier and more.

What to look at
    ``triaxial_drivers.png``: q and the volumetric strain against the axial strain, the stress
    path in p-q with the cone q = M p, and D against the axial strain, both drivers in each
    panel. The returned dict has the final D of each driver (``D_final``).

Run time
    ``python examples/triaxial_drivers.py OUTDIR``: 100 shear steps per driver, about 3 s;
    ``main(outdir, coarse=True)`` (30 steps, what the tests run) about 1 s.
    ``docs/triaxial.png`` (in ``docs/shear_paths.md``) is this figure (``main(OUTDIR)``, dpi 100).
"""

from __future__ import annotations

import sys
from pathlib import Path

import breakmat as bm
from breakmat import driver
from breakmat.app import plots
from breakmat.app.point import AxialStrain

PARAMS = bm.Parameters(E=100e9, nu=0.09, G_f=300.0, c_s=3.0, r_max=1e-3, e0=0.6)
GRADATION = (0.1, 1.5)  # lam_min, D
SIGMA_C = 30e6  # Pa, cell pressure
EPS_A = 0.05  # axial strain of the shearing


def run(breakage_driver: str, n_steps: int):
    """(table of the shearing, material) of the drained triaxial test with one driver."""
    mat = AxialStrain(bm.ShenLiu2019(PARAMS.replace(breakage_driver=breakage_driver)))
    state = mat.initial_state((), *GRADATION, seating="isotropic")
    _, state = driver.isotropic(mat, state, p_max=SIGMA_C, n_steps=20)
    start = -float(state.strain[mat.layout.axial])
    table, _ = driver.triaxial(mat, state, eps_a=[start + EPS_A], sigma_c=SIGMA_C, n_steps=n_steps)
    return table, mat


def main(outdir, coarse: bool = False, dpi: int = 100) -> dict:
    """Run both drivers and write ``triaxial_drivers.png`` (and one CSV per driver) into
    ``outdir``; returns the tables, the final D and q/p of each driver and the files."""
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    n = 30 if coarse else 100
    tables, files = {}, {}
    for name in ("p", "energy"):
        tables[name], mat = run(name, n)
        files[f"csv_{name}"] = outdir / f"triaxial_{name}.csv"
        tables[name].to_csv(files[f"csv_{name}"])
    M = mat.params.M
    fig = plots.shear_figure(
        None,
        M,
        rf"drained triaxial compression, $\sigma_c$ = {SIGMA_C / 1e6:g} MPa: the two breakage drivers",
        tables={f'breakage_driver = "{k}"': (t, 0) for k, t in tables.items()},
    )
    files["png"] = plots.save(fig, outdir / "triaxial_drivers.png", dpi=dpi)
    out = {
        "tables": tables,
        "M": M,
        "D_initial": GRADATION[1],
        "D_final": {k: float(t["D"][-1]) for k, t in tables.items()},
        "q_over_p_final": {k: float(t["q"][-1] / t["p"][-1]) for k, t in tables.items()},
        "files": files,
    }
    for k in tables:
        print(
            f'breakage_driver = "{k}": D {GRADATION[1]} -> {out["D_final"][k]:.4f}, '
            f"q/p = {out['q_over_p_final'][k]:.4f} (M = {M:.4g})"
        )
    print("wrote " + ", ".join(str(f) for f in files.values()))
    return out


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: python examples/triaxial_drivers.py OUTDIR")
    main(sys.argv[1])

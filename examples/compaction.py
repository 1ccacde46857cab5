r"""Plastic compaction from breakage (THEORY 10): the default slag's oedometer at several coupling
angles.

Objective
    Show what ``coupling_angle`` (omega) does to a compression curve. The calibrated slag of the
    FE default (E = 94.79 GPa, nu = 0.09, G_f = 77.91 J/m^2, c_s = 3, r_max = 0.85 mm, e0 = 0.8,
    K0 = 0.4, seating at 1 kPa; initial gradation Lam = 0.25, D = 1.0) is loaded
    oedometrically to sigma_v = 690 MPa and unloaded to 1 MPa at one material point
    (:func:`breakmat.driver.oedometer`: stress control of the strain-driven update), for
    omega = 0 (the paper), 45, 60, 70 and 75 degrees.

Equations
    While a point breaks its plastic Hertz strain dissipates tan^2(omega) times the elastic
    energy that breakage releases, :math:`\sigma:dH_p = \tan^2\omega\,d\Phi_b`, along the normal
    of the modified-Cam-clay ellipse of aspect :math:`M_p^2 = x^2 + 3x` (uniaxial on the
    oedometric ray, so sigma_h/sigma_v stays K0); the elastic law acts on the rest,
    :math:`dZ = (dH - dH_p)/\eta`. In the oedometer :math:`dh_p = -\tfrac25\tan^2\omega\,Z_v\,
    d\eta`. The compression index is :math:`C_c = -de/d\log_{10}\sigma_v`.

What to look at
    ``compaction.png``: (a) e against log sigma_v, loading and unloading: the knee at the onset
    of crushing (30 MPa, the same for every omega); (b) the compression index on loading: it
    jumps at the knee, decays as breakage slows, and rises again with the Hertzian index;
    (c) the rebound, the recovered part of the loading's change in e as the stress is removed:
    it stays large because the Hertzian unloading is stiff only as p^(1/3). The returned dict
    holds, per omega, e at the peak, e after unloading, the recovered fraction and the
    compression index at 25, 35 and 100 MPa (issue 24's table).

Run time
    ``python examples/compaction.py OUTDIR``: 200 loading and 60 unloading steps per omega,
    about 15 s; ``main(outdir, coarse=True)`` (60 and 15, what the tests run) about 5 s.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

import breakmat as bm
from breakmat import driver

SLAG = dict(E=94.79e9, nu=0.09, G_f=77.91, c_s=3.0, r_max=0.85e-3, e0=0.8, k0=0.4, p0=1e3)
GRADATION = (0.25, 1.0)  # lam_min, D
OMEGAS = (0.0, 45.0, 60.0, 70.0, 75.0)
SIGMA_MAX, SIGMA_END = 690e6, 1e6  # Pa
CC_AT = (25e6, 35e6, 100e6)  # Pa


def run(omega: float, n_load: int, n_unload: int) -> dict:
    """The oedometer at one coupling angle: the loading and unloading tables and the summary
    numbers (module docstring)."""
    mat = bm.ShenLiu2019(bm.Parameters(**SLAG, coupling_angle=omega))
    state = mat.initial_state((), *GRADATION, seating="k0")
    load, state = driver.oedometer(mat, state, sigma_v=[SIGMA_MAX], n_steps=n_load)
    unload, _ = driver.oedometer(mat, state, sigma_v=[SIGMA_END], n_steps=n_unload)
    e_peak, e_end = float(load["e"][-1]), float(unload["e"][-1])
    s, e = load["sigma_v"][1:], load["e"][1:]
    # the compression index of the table: central differences in log10 sigma_v, interpolated
    x = np.log10(s)
    cc = -np.gradient(e, x)
    return {
        "load": load,
        "unload": unload,
        "e_peak": e_peak,
        "e_end": e_end,
        "recovered": (e_end - e_peak) / (SLAG["e0"] - e_peak),
        "D_peak": float(load["D"][-1]),
        "cc": {float(c): float(np.interp(np.log10(c), x, cc)) for c in CC_AT},
        "cc_curve": (s, cc),
    }


def main(outdir, coarse: bool = False, dpi: int = 110) -> dict:
    """Run every omega and write ``compaction.png`` into ``outdir``; returns {omega: summary}
    (the numbers of :func:`run`, without the tables) and the figure's path under "png"."""
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    n_load, n_unload = (60, 15) if coarse else (200, 60)
    runs = {om: run(om, n_load, n_unload) for om in OMEGAS}
    png = plot(runs, outdir / "compaction.png", dpi=dpi)
    for om, r in runs.items():
        cc = " / ".join(f"{v:.3f}" for v in r["cc"].values())
        print(
            f"omega = {om:4.0f}: e = {r['e_peak']:.4f} at 690 MPa, {r['e_end']:.4f} after "
            f"unloading, recovered {r['recovered']:.2f}, C_c at 25/35/100 MPa {cc}"
        )
    out = {om: {k: v for k, v in r.items() if k not in ("load", "unload", "cc_curve")}
           for om, r in runs.items()}  # fmt: skip
    out["png"] = png
    return out


def plot(runs: dict, path, dpi: int = 110):
    """The three panels of the module docstring; returns ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b, c) = plt.subplots(1, 3, figsize=(14, 4.4))
    for om, r in runs.items():
        line = a.semilogx(r["load"]["sigma_v"][1:] / 1e6, r["load"]["e"][1:], lw=1.6,
                          label=rf"$\omega$ = {om:g}$^\circ$")[0]  # fmt: skip
        a.semilogx(r["unload"]["sigma_v"] / 1e6, r["unload"]["e"], "--", lw=1.2,
                   color=line.get_color())  # fmt: skip
        s, cc = r["cc_curve"]
        b.semilogx(s / 1e6, cc, color=line.get_color(), lw=1.4)
        u = r["unload"]
        frac = (u["e"] - r["e_peak"]) / (SLAG["e0"] - r["e_peak"])
        c.semilogx(u["sigma_v"] / 1e6, frac, color=line.get_color(), lw=1.4,
                   label=f"recovered {r['recovered']:.2f}")  # fmt: skip
    for ax in (a, b, c):
        ax.grid(True, which="both", alpha=0.3)
        ax.set_xlabel(r"vertical stress $\sigma_v$ (MPa)")
    for ax in (a, b):
        ax.axvline(30.0, color="0.6", lw=0.8, ls=":")  # the onset of crushing
    a.set_xlim(0.1, 1000.0)
    a.set_ylabel("void ratio e")
    a.set_title("(a) compression and unloading (dashed)")
    a.legend(fontsize=8)
    b.set_ylabel(r"compression index $-de/d\log_{10}\sigma_v$")
    b.set_title("(b) compression index on loading")
    b.set_xlim(1.0, 690.0)
    c.set_ylabel(r"$(e - e_{peak})/(e_0 - e_{peak})$")
    c.set_title(r"(c) rebound on unloading from 690 MPa")
    c.invert_xaxis()
    c.legend(fontsize=8, title="stiff only as $p^{1/3}$:", title_fontsize=8)
    fig.suptitle("default slag, oedometer: plastic compaction from breakage (coupling angle)")
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return Path(path)


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: python examples/compaction.py OUTDIR")
    main(sys.argv[1])

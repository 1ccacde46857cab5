r"""Calibrating the Shen & Liu (2019) model on Black Beauty slag, then 1-D compression to 690 MPa.

Objective
    Redo the calibration of the paper's section 4.3 and its prediction (Fig. 6): E from the bulk
    modulus K_B = 237 MPa measured by Hagerty et al. (1993) on Black Beauty slag, G_f from the
    breakage stress sigma_f = 18 MPa of the same tests, then a one-dimensional compression to
    690 MPa vertical stress (the largest stress of the tests). The paper reports E ~ 100 GPa
    and G_f ~ 300 J/m^2; the numbers obtained here are printed next to them.

    Hagerty, M. M., Hite, D. R., Ullrich, C. R. and Hagerty, D. J. (1993). One-dimensional
    high-pressure compression of granular media. J. Geotech. Eng. 119(1), 1-18.

The two inverse problems
    E from (34) with (28) and the (corrected) Hertz constant
    :math:`\Omega^3 = \tfrac{9}{16}((1-\nu^2)/E)^2` (THEORY 2):

    .. math:: \Theta(e_K) = \frac{3\,p_K^{1/3}}{5\,K_B\,\eta(\Lambda, D)},\qquad
              \Omega = \frac{\Theta(e_K)}{\tfrac65 4^{1/3}(\pi c_s)^{2/3}(1+e_K)^{2/3}},\qquad
              E = \tfrac34(1-\nu^2)\,\Omega^{-3/2}
              \quad(:func:`breakmat.calibrate_E`).

    G_f from (47): :math:`G_f = \Theta_1 r_{max}\,Q(\Lambda, D)\,((1+e_f)\sigma_f)^{5/3}/c`
    (:func:`breakmat.calibrate_G_f`), with c = 1 for the printed yield rule.

    Both need the void ratio at the stress of the measurement. Below the breakage stress the
    gradation is fixed, and (35), :math:`-de/(1+e) = \tfrac53\Theta(e)\eta p^{-1/3}dp`, integrates
    in closed form from the seating state (p0, e0) (THEORY 3):

    .. math:: 1+e = (1+e_0)\left[1 + \tfrac53\Theta(e_0)\,\eta\,(p^{2/3}-p_0^{2/3})\right]^{-3/2}.

    e_K depends on E through Theta, so E and e_K are found together by fixed-point iteration
    (the correction is of order 1e-4 and converges in a few sweeps).

Assumptions (the paper gives none of them; change :data:`ASSUMED` to try others)
    - **Initial gradation** Lam = 0.25, D = 1.0, **r_max = 0.85 mm**. Black Beauty is a coal-slag
      blasting grit sold in sieve fractions; a 12/40 mesh grit spans diameters 0.425-1.70 mm
      (Lam = 0.425/1.70 = 0.25). D = 1.0 puts 20 % of the mass below 0.85 mm, the coarse-skewed
      shape of a sieved grit. (A narrow 20/30 mesh fraction, Lam ~ 0.7, is the other natural
      reading; from such a near-uniform start the model's breakage path drives D to 3 at almost
      constant Lam and saturates, nothing like the fractal evolution of the paper's Fig. 6.)
    - **e0 = 0.80** at the seating pressure p0 = 1 kPa: an angular slag (G_s ~ 2.8) placed at a
      dry density of about 1.55 t/m^3.
    - **K_B = 237 MPa was measured at sigma_v = 100 kPa** (mean stress p_K = 60 kPa with
      K0 = 0.4), i.e. over the first load increment of the oedometer, about one atmosphere.
      The modulus (34) grows as p^(1/3), so K_B alone does not fix E: E scales as
      p_K^(-1/2). With E ~ 100 GPa, a K_B of 237 MPa is reached at a few tens of kPa, which is
      why a low stress is the only consistent reading of the paper's numbers.
    - **sigma_f = 18 MPa is the mean stress** of (47), the form in which the paper uses it. (Read
      as a vertical stress it would be 10.8 MPa mean, and G_f would be 0.43 times smaller.)
    - nu = 0.09, c_s = 3, K0 = 0.4 and the printed yield rule, as in the paper.

What comes out (default settings)
    E = 95 GPa (paper ~100 GPa) and G_f = 78 J/m^2 (paper ~300 J/m^2). E = 100 GPa would need
    p_K = 54 kPa. G_f is proportional to r_max, and 300 J/m^2 would need r_max = 3.3 mm, a
    much coarser grit; with the "energy" yield rule (c = 2) G_f halves. The paper's own Omega
    (16) is dimensionally wrong, so its G_f cannot be reproduced exactly whatever the
    assumptions. In the oedometer breakage starts at sigma_v = 30 MPa (p = 18 MPa, by
    construction); D then rises from 1.0 to about 2.6 at 690 MPa, close to the path's ultimate
    D_u = 2.66, while r_min falls from 0.21 to about 0.03 mm.

Outputs
    ``main(outdir, n_steps=30)`` writes ``hagerty_slag.csv`` (the driver table, SI units) and
    ``hagerty_slag.png`` (gradations, D and Lam, e and K against stress) into ``outdir``,
    prints the calibration and the final gradation, and returns them as a dict. ``n_steps``
    is the number of steps between successive reporting stresses (7 segments); the default
    run takes about 7 s of CPU time, ``n_steps=5`` about 3 s.

Run: ``python examples/hagerty_slag.py [OUTDIR]`` (default ``hagerty_out``).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import NamedTuple

import numpy as np

import breakmat as bm
from breakmat import driver
from breakmat.models.shen_liu_2019.gradation import Gradation
from breakmat.models.shen_liu_2019.relative_breakage import einav_breakage, hardin_breakage


class Assumptions(NamedTuple):
    """What the paper leaves open, SI units (see the module docstring for the reasons)."""

    lam_min: float = 0.25  # initial r_min / r_max
    D: float = 1.0  # initial fractal dimension
    r_max: float = 0.85e-3  # m, largest radius (d_max = 1.7 mm)
    e0: float = 0.80  # void ratio at the seating pressure p0
    p0: float = 1e3  # Pa, seating mean stress
    sigma_v_K: float = 100e3  # Pa, vertical stress at which K_B was measured
    sigma_f_is_mean: bool = True  # sigma_f = 18 MPa is the mean stress of (47)


#: The assumptions used by default.
ASSUMED = Assumptions()

#: Hagerty et al. (1993) as quoted by the paper (section 4.3), Pa.
MEASURED = {"K_B": 237e6, "sigma_f": 18e6}

#: Fixed by the paper (section 4.3).
NU, C_S, K0, YIELD_RULE = 0.09, 3.0, 0.4, "paper"

#: The paper's calibrated values, for comparison.
PAPER = {"E": 100e9, "G_f": 300.0}

#: Vertical stresses (Pa) at which the gradation is reported: 5 to 100 ksi.
SIGMA_V_LEVELS = (34.5e6, 69e6, 138e6, 276e6, 414e6, 552e6, 690e6)


def mean_stress_oedometric(sigma_v, k0: float = K0):
    """p = (1 + 2 K0) sigma_v / 3 on the K0 line."""
    return (1.0 + 2.0 * k0) * np.asarray(sigma_v) / 3.0


def elastic_void_ratio(E, nu, c_s, e0, p0, p, lam_min, D):
    """Void ratio at mean stress p (Pa) on elastic loading from (p0, e0): (35) integrated."""
    theta0 = bm.theta(E, nu, c_s, e0)
    x = 1.0 + (5.0 / 3.0) * theta0 * bm.eta(lam_min, D) * (p ** (2 / 3) - p0 ** (2 / 3))
    return (1.0 + e0) * x**-1.5 - 1.0


class Calibration(NamedTuple):
    """Result of :func:`calibrate` (SI units)."""

    params: bm.Parameters
    E: float  # Pa
    G_f: float  # J/m^2
    p_K: float  # Pa, mean stress of the K_B measurement
    e_K: float  # void ratio there
    sigma_f: float  # Pa, mean breakage stress used in (47)
    e_f: float  # void ratio there
    iterations: int  # fixed-point sweeps for (E, e_K)


def calibrate(
    a: Assumptions = ASSUMED, measured=MEASURED, tol: float = 1e-14, max_iter: int = 50
) -> Calibration:
    """E from K_B (34) and G_f from sigma_f (47), with the void ratios from (35)."""
    p_K = float(mean_stress_oedometric(a.sigma_v_K))
    sigma_f = (
        measured["sigma_f"]
        if a.sigma_f_is_mean
        else float(mean_stress_oedometric(measured["sigma_f"]))
    )
    e_K, E, sweeps, change = a.e0, np.nan, 0, np.inf
    while change > tol:
        if sweeps == max_iter:
            raise RuntimeError(f"E and e_K did not converge in {max_iter} sweeps")
        E_new = float(bm.calibrate_E(measured["K_B"], p_K, a.lam_min, a.D, e_K, NU, C_S))
        e_K = float(elastic_void_ratio(E_new, NU, C_S, a.e0, a.p0, p_K, a.lam_min, a.D))
        change = abs(E_new - E) / E_new if np.isfinite(E) else np.inf
        E, sweeps = E_new, sweeps + 1
    e_f = float(elastic_void_ratio(E, NU, C_S, a.e0, a.p0, sigma_f, a.lam_min, a.D))
    G_f = float(bm.calibrate_G_f(sigma_f, E, NU, C_S, a.r_max, a.lam_min, a.D, e_f, YIELD_RULE))
    params = bm.Parameters(
        E=E, nu=NU, G_f=G_f, c_s=C_S, r_max=a.r_max, e0=a.e0, k0=K0, yield_rule=YIELD_RULE, p0=a.p0
    )
    return Calibration(params, E, G_f, p_K, e_K, sigma_f, e_f, sweeps)


def compress(params, a: Assumptions = ASSUMED, levels=SIGMA_V_LEVELS, n_steps: int = 30):
    """Oedometer (zero lateral strain) from K0 seating through the ``levels`` (Pa)."""
    mat = bm.ShenLiu2019(params)
    state = mat.initial_state((), a.lam_min, a.D, seating="k0")
    table, final = driver.oedometer(mat, state, sigma_v=list(levels), n_steps=n_steps)
    return table, final, mat.paths[int(state.path_id)]


def main(outdir, n_steps: int = 30, assumptions: Assumptions = ASSUMED, verbose: bool = True):
    """Calibrate, compress to 690 MPa, write CSV and PNG into ``outdir``; returns a dict."""
    t0 = time.perf_counter()
    a = assumptions
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    cal = calibrate(a)
    P = cal.params
    table, final, path = compress(P, a, n_steps=n_steps)
    sv = table["sigma_v"]
    rows = [int(np.argmin(np.abs(sv - s))) for s in SIGMA_V_LEVELS]
    broke = np.flatnonzero(table["D"] > a.D)
    onset = (float(sv[broke[0] - 1]), float(sv[broke[0]])) if broke.size else None
    # the run is elastic before the onset: its void ratio must follow the closed form (35)
    el = slice(1, int(broke[0]) if broke.size else None)
    e_closed = elastic_void_ratio(P.E, NU, C_S, a.e0, a.p0, table["p"][el], a.lam_min, a.D)
    g0 = Gradation(a.lam_min, a.D, a.r_max)
    g1 = Gradation(float(final.lam_min), float(final.D), a.r_max)
    out = {
        "assumptions": a,
        "calibration": cal,
        "E": cal.E,
        "G_f": cal.G_f,
        "K_B_forward": float(bm.bulk_modulus(P, cal.p_K, a.lam_min, a.D, cal.e_K)),
        "sigma_f_forward": float(bm.breakage_stress(P, a.lam_min, a.D, cal.e_f)),
        "p_K_for_paper_E": cal.p_K * (cal.E / PAPER["E"]) ** 2,
        "r_max_for_paper_G_f": a.r_max * PAPER["G_f"] / cal.G_f,
        "elastic_e_error": float(np.max(np.abs(table["e"][el] - e_closed))),
        "onset_sigma_v": onset,
        "initial": (a.lam_min, a.D),
        "final": (float(final.lam_min), float(final.D)),
        "final_e": float(table["e"][-1]),
        "D_ultimate": float(path.D[-1]),
        "levels": {
            s: (float(table["lam_min"][i]), float(table["D"][i]), float(table["e"][i]))
            for s, i in zip(SIGMA_V_LEVELS, rows, strict=True)
        },
        "B_r_hardin": hardin_breakage(g0, g1),
        "B_r_einav": einav_breakage(g0, g1),
        "k0_ratio": float(np.max(np.abs(table["sigma_h"][1:] / sv[1:] - K0))),
        "table": table,
    }
    files = {"csv": outdir / "hagerty_slag.csv", "png": outdir / "hagerty_slag.png"}
    table.to_csv(files["csv"])
    plot(out, files["png"])
    out["files"] = files
    out["seconds"] = time.perf_counter() - t0
    if verbose:
        print(report(out))
    return out


def report(out: dict) -> str:
    """The printout of :func:`main`."""
    a, cal = out["assumptions"], out["calibration"]
    lam1, D1 = out["final"]
    lines = [
        "Black Beauty slag (Hagerty et al. 1993) with Shen & Liu (2019), section 4.3",
        "Assumed (not given in the paper):",
        f"  initial gradation   lam_min = {a.lam_min:g}, D = {a.D:g}, r_max = {a.r_max * 1e3:g} mm"
        f"  (d = {2 * a.lam_min * a.r_max * 1e3:.3g}-{2 * a.r_max * 1e3:.3g} mm)",
        f"  void ratio          e0 = {a.e0:g} at p0 = {a.p0 / 1e3:g} kPa",
        f"  K_B = {MEASURED['K_B'] / 1e6:g} MPa measured at sigma_v = {a.sigma_v_K / 1e3:g} kPa"
        f" (p = {cal.p_K / 1e3:g} kPa), where e = {cal.e_K:.5f}",
        f"  sigma_f = {MEASURED['sigma_f'] / 1e6:g} MPa read as the "
        f"{'mean' if a.sigma_f_is_mean else 'vertical'} stress: p = {cal.sigma_f / 1e6:g} MPa,"
        f" where e = {cal.e_f:.5f}",
        f"Fixed as in the paper: nu = {NU}, c_s = {C_S}, K0 = {K0}, yield rule '{YIELD_RULE}'",
        "",
        f"{'calibrated':22s}{'this example':>14s}{'paper':>10s}",
        f"{'  E (GPa)':22s}{cal.E / 1e9:14.1f}{PAPER['E'] / 1e9:>10.0f}",
        f"{'  G_f (J/m^2)':22s}{cal.G_f:14.1f}{PAPER['G_f']:>10.0f}",
        f"  E = 100 GPa would need K_B measured at p = {out['p_K_for_paper_E'] / 1e3:.1f} kPa"
        " (E ~ p_K^-1/2)",
        f"  G_f = 300 J/m^2 would need r_max = {out['r_max_for_paper_G_f'] * 1e3:.2f} mm"
        " (G_f ~ r_max)",
        f"  forward check: K_B(34) = {out['K_B_forward'] / 1e6:.9f} MPa, "
        f"sigma_f(47) = {out['sigma_f_forward'] / 1e6:.9f} MPa",
        "",
        "1-D compression (oedometer, K0 seating) to 690 MPa:",
    ]
    if out["onset_sigma_v"] is not None:
        lo, hi = out["onset_sigma_v"]
        lines.append(
            f"  breakage starts between sigma_v = {lo / 1e6:.2f} and {hi / 1e6:.2f} MPa"
            f" (expected {cal.sigma_f * 3 / (1 + 2 * K0) / 1e6:.2f} MPa)"
        )
    lines.append(
        f"  elastic part vs closed-form (35): max |de| = {out['elastic_e_error']:.1e};"
        f" max |sigma_h/sigma_v - K0| = {out['k0_ratio']:.1e}"
    )
    lines.append(f"  {'sigma_v (MPa)':>14s}{'lam_min':>10s}{'D':>8s}{'d_min (mm)':>12s}{'e':>8s}")
    for s, (lam, D, e) in out["levels"].items():
        lines.append(f"  {s / 1e6:14g}{lam:10.4f}{D:8.3f}{2 * lam * a.r_max * 1e3:12.4f}{e:8.4f}")
    lines += [
        f"  final gradation: lam_min = {lam1:.4f}, D = {D1:.3f} (ultimate of the path: "
        f"D_u = {out['D_ultimate']:.3f}), d_min = {2 * lam1 * a.r_max * 1e3:.3f} mm, "
        f"e = {out['final_e']:.4f}",
        f"  relative breakage: Hardin B_r = {out['B_r_hardin']:.3f}, "
        f"Einav B_r (D_u = 2.6) = {out['B_r_einav']:.3f}",
    ]
    if "seconds" in out:
        lines.append(f"{out['seconds']:.1f} s")
    return "\n".join(lines)


def plot(out: dict, path) -> None:
    """Four panels: gradations, D and Lam, e and K against stress."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    a, cal, t = out["assumptions"], out["calibration"], out["table"]
    fig, ax = plt.subplots(2, 2, figsize=(11, 8.2))
    g = ax[0, 0]
    cmap = plt.get_cmap("plasma")
    curves = [(0.0, a.lam_min, a.D)] + [(s, v[0], v[1]) for s, v in out["levels"].items()]
    for j, (s, lam, D) in enumerate(curves):
        x = np.geomspace(lam, 1.0, 200)
        style = (
            dict(color="k", ls="--") if j == 0 else dict(color=cmap(0.1 + 0.8 * j / len(curves)))
        )
        lab = "initial" if j == 0 else f"{s / 1e6:g} MPa (D={D:.2f})"
        g.semilogx(2 * a.r_max * x * 1e3, 100 * bm.mass_passing(x, lam, D), label=lab, **style)
    g.set_xlim(0.01, 2 * a.r_max * 1e3 * 1.1)
    g.set_ylim(0, 100)
    g.set_xlabel("particle diameter d (mm)")
    g.set_ylabel("mass passing (%)")
    g.set_title(r"gradation at vertical stress $\sigma_v$")
    g.legend(fontsize=7.5, loc="upper left")
    ax[1, 1].text(
        0.98,
        0.04,
        f"assumed: $\\Lambda_0$={a.lam_min:g}, $D_0$={a.D:g}, "
        f"$r_{{max}}$={a.r_max * 1e3:g} mm, $e_0$={a.e0:g}\n"
        f"calibrated: E={cal.E / 1e9:.1f} GPa, $G_f$={cal.G_f:.1f} J/m$^2$\n"
        f"(paper: 100 GPa, 300 J/m$^2$); $\\nu$={NU}, $c_s$={C_S:g}, $K_0$={K0}",
        transform=ax[1, 1].transAxes,
        fontsize=8,
        va="bottom",
        ha="right",
    )
    sv = t["sigma_v"][1:] / 1e6
    b = ax[0, 1]
    b.semilogx(sv, t["D"][1:], "C0-", label="D")
    b.axhline(out["D_ultimate"], color="C0", ls=":", lw=1, label=f"$D_u$ = {out['D_ultimate']:.2f}")
    b.set_ylabel("fractal dimension D", color="C0")
    b2 = b.twinx()
    b2.semilogx(sv, t["lam_min"][1:], "C1-")
    b2.set_yscale("log")
    b2.set_ylabel(r"size ratio $\Lambda = r_{min}/r_{max}$", color="C1")
    b.set_xlabel(r"vertical stress $\sigma_v$ (MPa)")
    b.set_title("gradation state")
    b.legend(fontsize=8, loc="center left")
    c = ax[1, 0]
    c.semilogx(sv, t["e"][1:], "k-")
    sf_v = cal.sigma_f * 3.0 / (1.0 + 2.0 * K0) / 1e6
    for axis in (b, c):
        axis.axvline(sf_v, color="grey", ls=":", lw=1)
    c.text(
        sf_v * 1.15,
        0.97,
        rf"$\sigma_f$: $\sigma_v$ = {sf_v:.0f} MPa",
        fontsize=8,
        color="grey",
        va="top",
        transform=c.get_xaxis_transform(),
    )
    b.set_xlim(1.0, 1e3)
    c.set_xlabel(r"vertical stress $\sigma_v$ (MPa)")
    c.set_ylabel("void ratio e")
    c.set_title("compression curve")
    d = ax[1, 1]
    d.loglog(t["p"][1:] / 1e6, t["K"][1:] / 1e6, "k-", label="K (34) along the run")
    d.loglog(
        [cal.p_K / 1e6],
        [MEASURED["K_B"] / 1e6],
        "r*",
        ms=11,
        label=f"K$_B$ = 237 MPa at p = {cal.p_K / 1e3:g} kPa (calibration)",
    )
    d.axvline(
        cal.sigma_f / 1e6,
        color="C3",
        ls=":",
        lw=1,
        label=rf"$\sigma_f$ = {cal.sigma_f / 1e6:g} MPa (calibration)",
    )
    d.set_xlabel(r"mean stress $\sigma_m$ (MPa)")
    d.set_ylabel("bulk modulus K (MPa)")
    d.set_title("elastic bulk modulus")
    d.legend(fontsize=8, loc="upper left")
    for axis in ax.ravel():
        axis.grid(True, which="both", alpha=0.3)
    fig.suptitle("Black Beauty slag, 1-D compression to 690 MPa (Shen & Liu 2019 model)")
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "hagerty_out")

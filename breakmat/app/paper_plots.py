r"""The paper's Figs. 2-7 drawn from :mod:`breakmat.app.paper_data` (matplotlib, Agg backend).

``plot_figN(data, ..., path, dpi)`` writes one PNG; the figures are described in
:mod:`breakmat.app.paper_data`.
"""

from __future__ import annotations

import numpy as np

import breakmat as bm

from .figkit import colours, save, subplots
from .paper_data import GRADATION, PA, PARAMS, SAMPLE_GRADATIONS


def _save(fig, path, dpi) -> None:
    """Lay ``fig`` out and write it to ``path`` (:func:`breakmat.app.figkit.save`)."""
    save(fig, path, dpi, tight=True)


def _assumption_text(params=PARAMS, gradation=GRADATION):
    lam, D = gradation
    return (
        f"initial $\\Lambda$={lam:g}, D={D:g}, $r_{{max}}$={params.r_max * 1e3:g} mm, "
        f"$e_0$={params.e0:g}\nE={params.E / 1e9:g} GPa, $\\nu$={params.nu:g}, "
        f"$c_s$={params.c_s:g}, $G_f$={params.G_f:g} J/m$^2$, $K_0$={params.k0:g}"
    )


def plot_fig2(d2, d6, path, dpi):
    fig, ax = subplots(figsize=(6.4, 4.8))
    for (*_, label), K, s in zip(SAMPLE_GRADATIONS, d2["K"], d2["slope"], strict=True):
        ax.loglog(d2["p"] / PA, K / PA, label=f"(34), {label}; slope {s:.4f}")
    t = d6["table"]
    ax.loglog(
        t["p"][1:] / PA,
        t["K"][1:] / PA,
        "k.",
        ms=4,
        label=r"K0 run of Fig. 6: (34) at current $e$, $\Lambda$, D",
    )
    onset = d6["onset_sigma_v"] * (1 + 2 * PARAMS.k0) / 3
    ax.axvline(onset / PA, color="grey", ls=":", lw=1)
    ax.text(onset / PA * 1.15, ax.get_ylim()[0] * 3, "breakage\nstarts", color="grey", fontsize=8)
    x0 = 1.0
    y0 = d2["K"][0][np.argmin(np.abs(d2["p"] / PA - x0))] / PA / 2.5
    ax.loglog([x0, 100 * x0], [y0, y0 * 100 ** (1 / 3)], "k--", lw=1)
    ax.text(8 * x0, y0 * 1.2, "slope 1/3", fontsize=9)
    ax.set_xlabel(r"mean stress $\sigma_m/P_a$  ($P_a$ = 101.325 kPa)")
    ax.set_ylabel(r"bulk modulus $K_B/P_a$")
    ax.set_title("Fig. 2: pressure dependence of the elastic bulk modulus")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7.5, loc="upper left")
    _save(fig, path, dpi)


def plot_fig3(d3, path, dpi):
    fig, (a, b) = subplots(1, 2, figsize=(11, 4.6))
    m = a.pcolormesh(
        d3["lam"],
        d3["D"],
        d3["modulus"],
        shading="auto",
        cmap="viridis",
        norm=_lognorm(d3["modulus"]),
    )
    cs = a.contour(
        d3["lam"],
        d3["D"],
        d3["modulus"],
        levels=[3, 5, 10, 20, 50, 100],
        colors="w",
        linewidths=0.7,
    )
    a.clabel(cs, fontsize=7, fmt="%g")
    a.plot(d3["ridge_lam"], d3["ridge_D"], "r-", lw=1.5, label=r"ridge: argmin$_D\,\eta$")
    a.plot([0.01], [d3["argmin_D"]], "r*", ms=12, label=rf"$\Lambda$=0.01: D={d3['argmin_D']:.3f}")
    a.set_xscale("log")
    a.set_xlabel(r"size ratio $\Lambda = r_{min}/r_{max}$")
    a.set_ylabel("fractal dimension D")
    a.set_title(r"$K_B\Theta/\sigma_m^{1/3} = 3/(5\eta)$")
    a.legend(fontsize=8, loc="lower left")
    fig.colorbar(m, ax=a, label=r"$3/(5\eta)$")
    for lam, c in d3["curves"].items():
        b.semilogy(d3["D"], c, label=rf"$\Lambda$={lam:g}")
        i = int(np.argmax(c))
        b.plot(d3["D"][i], c[i], "k.", ms=6)
    b.axvline(1.65, color="grey", ls=":", lw=1)
    b.text(1.68, 0.04, "D = 1.65", color="grey", fontsize=8, transform=b.get_xaxis_transform())
    b.set_xlabel("fractal dimension D")
    b.set_ylabel(r"$K_B\Theta/\sigma_m^{1/3} = 3/(5\eta)$")
    b.set_title("sections at fixed $\\Lambda$ (dots: maxima)")
    b.grid(True, which="both", alpha=0.3)
    b.legend(fontsize=8)
    fig.suptitle("Fig. 3a: influence of the gradation on the elastic modulus", fontsize=11)
    _save(fig, path, dpi)


def _lognorm(z):
    from matplotlib.colors import LogNorm

    return LogNorm(vmin=float(np.min(z)), vmax=float(np.max(z)))


def plot_fig4(d4, path, dpi):
    fig, ax = subplots(figsize=(6.4, 4.8))
    for (*_, label), sf, s in zip(SAMPLE_GRADATIONS, d4["sigma_f"], d4["slope"], strict=True):
        ax.loglog(d4["r_max"] * 1e3, sf / 1e6, label=f"{label}; slope {s:.4f}")
    x0 = 0.2
    y0 = float(np.interp(np.log(x0 * 1e-3), np.log(d4["r_max"]), d4["sigma_f"][1])) / 1e6 * 0.4
    ax.loglog([x0, 10 * x0], [y0, y0 * 10**-0.6], "k--", lw=1)
    ax.text(x0, y0 * 0.4, "slope -3/5", fontsize=9)
    ax.set_xlabel(r"largest particle radius $r_{max}$ (mm)")
    ax.set_ylabel(r"breakage stress $\sigma_f$ (MPa)")
    ax.set_title("Fig. 4: size effect on the breakage stress (47)")
    ax.text(
        0.98,
        0.97,
        _assumption_text().split("\n")[1] + f"\ne = {PARAMS.e0:g}",
        transform=ax.transAxes,
        ha="right",
        va="top",
        fontsize=7.5,
    )
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7.5, loc="lower left")
    _save(fig, path, dpi)


def plot_fig5(d5, path, dpi):
    fig, ax = subplots(figsize=(6.4, 4.8))
    for lam, s in d5["curves"].items():
        (line,) = ax.semilogy(d5["D"], s, label=rf"$\Lambda$={lam:g}")
        du = d5["D_ultimate"][lam]
        if du is not None:
            ax.axvline(du, color=line.get_color(), ls=":", lw=1)
    ax.set_ylim(0.1, 300)
    ax.set_xlabel("fractal dimension D")
    ax.set_ylabel(r"$\sigma_f\,(r_{max}\Theta/G_f)^{3/5}$")
    ax.set_title("Fig. 5: influence of the gradation on the breakage stress")
    ax.text(
        0.02,
        0.97,
        "dotted: Q = 0, ultimate gradation ($\\sigma_f\\to\\infty$)\n"
        f"e = {PARAMS.e0:g}, printed yield rule (c = 1)",
        transform=ax.transAxes,
        va="top",
        fontsize=8,
    )
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    _save(fig, path, dpi)


def plot_fig6(d6, path, dpi):
    r_max = PARAMS.r_max
    fig, ax = subplots(figsize=(7.2, 5.2))
    lam0, D0 = GRADATION
    cmap = colours("plasma")
    curves = [(0.0, lam0, D0)] + list(zip(d6["levels"], d6["lam_min"], d6["D"], strict=True))
    for j, (sv, lam, D) in enumerate(curves):
        x = np.geomspace(lam, 1.0, 200)
        d_mm = 2 * r_max * x * 1e3
        M = 100 * bm.mass_passing(x, lam, D)
        style = (
            dict(color="k", ls="--") if j == 0 else dict(color=cmap(0.1 + 0.8 * j / len(curves)))
        )
        lab = "initial" if j == 0 else f"{sv / 1e6:g} MPa (D={D:.2f})"
        if j > 0 and D == D0:
            lab += ", no breakage"
        ax.semilogx(d_mm, M, label=lab, **style)
    ax.set_xlim(0.02, 2.0)
    ax.set_ylim(0, 100)
    ax.set_xlabel("particle diameter d (mm)")
    ax.set_ylabel("mass passing (%)")
    ax.set_title(r"Fig. 6: gradation under K$_0$ compression (model, vertical stress $\sigma_v$)")
    ax.legend(fontsize=7.5, loc="upper left", title=r"$\sigma_v$", title_fontsize=8)
    ax.text(0.02, 0.42, _assumption_text(), transform=ax.transAxes, fontsize=7.5, va="top")
    ax.grid(True, which="both", alpha=0.3)
    ins = ax.inset_axes([0.50, 0.55, 0.27, 0.38])
    t = d6["table"]
    ins.semilogx(t["sigma_v"][1:] / 1e6, t["D"][1:], "k-", lw=1)
    ins.semilogx(d6["levels"] / 1e6, d6["D"], "o", color="C3", ms=3)
    ins.axhline(d6["path"].D[-1], color="grey", ls=":", lw=1)
    ins.text(1.2, d6["path"].D[-1] - 0.2, f"$D_u$={d6['path'].D[-1]:.2f}", fontsize=7, color="grey")
    ins.set_xlim(1, 1000)
    ins.set_xlabel(r"$\sigma_v$ (MPa)", fontsize=7)
    ins.set_ylabel("D", fontsize=7)
    ins.tick_params(labelsize=6.5)
    ins.grid(True, which="both", alpha=0.3)
    _save(fig, path, dpi)


def plot_fig7(d7, path, dpi):
    t = d7["table"]
    fig, (a, b) = subplots(
        2, 1, figsize=(6.8, 6.6), sharex=True, gridspec_kw={"height_ratios": [3, 2]}
    )
    colors = {"elastic": "#cfe8ff", "breakage": "#ffd9c2", "pseudo-elastic": "#d8f0d0"}
    for ax in (a, b):
        for name, rng in d7["regimes"].items():
            if rng is not None:
                ax.axvspan(rng[0] / 1e6, rng[1] / 1e6, color=colors[name], lw=0)
        ax.axvline(690e6 * (1 + 2 * PARAMS.k0) / 3 / 1e6, color="grey", ls=":", lw=1)
        ax.grid(True, which="both", alpha=0.3)
    a.semilogx(t["p"][1:] / 1e6, t["e"][1:], "k-")
    for name, rng in d7["regimes"].items():
        if rng is not None:
            x = np.sqrt(max(rng[0], 1e3) * rng[1]) / 1e6
            narrow = rng[1] / max(rng[0], 1e3) < 10
            a.text(
                x,
                0.5,
                name,
                ha="center",
                va="center",
                fontsize=9,
                rotation=90 if narrow else 0,
                transform=a.get_xaxis_transform(),
            )
    a.text(
        690e6 * 0.6 / 1e6 * 0.9,
        0.78,
        r"$\sigma_v$ = 690 MPa",
        rotation=90,
        fontsize=7.5,
        color="grey",
        ha="right",
        va="top",
    )
    a.set_ylabel("void ratio e")
    a.set_title("Fig. 7: predicted compression curve (K$_0$ path)")
    a.text(0.02, 0.25, _assumption_text(), transform=a.transAxes, fontsize=7.5, va="top")
    b.semilogx(
        d7["p_mid"] / 1e6,
        d7["compression_index"],
        "k-",
        label=r"compression index $-de/d\log_{10}\sigma_m$",
    )
    b.semilogx(
        d7["p_mid"] / 1e6,
        d7["rate"] / 10,
        "C3-",
        label=r"breakage rate $dD/d\log_{10}\sigma_m$ / 10",
    )
    b.axhline(d7["pseudo_rate"] / 10, color="C3", ls=":", lw=1)
    b.set_xlabel(r"mean stress $\sigma_m$ (MPa)")
    b.set_ylabel("per decade of stress")
    b.set_xlim(1e-3, t["p"][-1] / 1e6)
    b.legend(fontsize=8, loc="upper left")
    _save(fig, path, dpi)


def plot_fig7_compaction(d, path, dpi):
    """Fig. 7 at several coupling angles: e against log sigma_m, and the compression index
    (the knee at the onset of crushing, the same for every omega)."""
    fig, (a, b) = subplots(
        2, 1, figsize=(6.8, 6.6), sharex=True, gridspec_kw={"height_ratios": [3, 2]}
    )
    for om, r in d.items():
        t = r["table"]
        line = a.semilogx(t["p"][1:] / 1e6, t["e"][1:], lw=1.4, label=rf"$\omega$ = {om:g}$^\circ$")
        b.semilogx(r["p_mid"] / 1e6, r["compression_index"], lw=1.2, color=line[0].get_color())
    onset = next(iter(d.values()))["onset_p"]
    for ax in (a, b):
        if onset is not None:
            ax.axvline(onset / 1e6, color="grey", ls=":", lw=1)
        ax.grid(True, which="both", alpha=0.3)
    a.set_ylabel("void ratio e")
    a.set_title("Fig. 7 with plastic compaction (THEORY 10, K$_0$ path)")
    a.legend(fontsize=8, title="coupling angle", title_fontsize=8)
    b.set_xlabel(r"mean stress $\sigma_m$ (MPa)")
    b.set_ylabel(r"$-de/d\log_{10}\sigma_m$")
    b.set_xlim(1e-3, next(iter(d.values()))["table"]["p"][-1] / 1e6)
    _save(fig, path, dpi)

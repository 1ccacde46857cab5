"""Figures of the ``breakmat`` command (matplotlib, Agg backend): sieve fits and point runs.

Every function returns a :class:`matplotlib.figure.Figure`; :func:`save` writes it atomically
(:mod:`breakmat.app.figkit`), so a failed run leaves no partial PNG. Stresses are
plotted in MPa, diameters in mm, passing in percent, energies in kJ/m^3. The paper's figures
are :mod:`breakmat.app.figures`.
"""

from __future__ import annotations

import numpy as np

from .figkit import colours, mm_axis, save, subplots
from .point import loading_branch

__all__ = [
    "compression_figure",
    "data_figure",
    "energy_figure",
    "gradation_figure",
    "gradation_state_figure",
    "save",
    "shear_field",
    "shear_figure",
    "sieve_fit_figure",
]

LABELS = {"sigma_v": r"vertical stress $\sigma_v$ (MPa)", "p": r"mean stress $p$ (MPa)"}


def _curve(curve, parameters, values, n: int = 200):
    """A gradation's curve (:class:`breakmat.registry.GradationCurve`) in mm and percent."""
    d, passing = curve.curve(parameters, values, n)
    return 1e3 * d, 100.0 * passing


def sieve_fit_figure(diameters, passing, fit, title: str = ""):
    """Sieve data (diameters in m, passing as fraction) against the fitted eq. (2)."""
    g = fit.gradation
    fig, ax = subplots(figsize=(6.4, 4.6))
    x = np.geomspace(g.lam_min, 1.0, 400)
    d, M = 2e3 * g.r_max * x, 100.0 * g.mass_passing(x)
    d = np.concatenate([[d[0] * 0.7], d, [d[-1] * 1.4]])
    M = np.concatenate([[0.0], M, [100.0]])
    ax.semilogx(
        d,
        M,
        "C0-",
        label=(
            rf"eq. (2): $r_{{max}}$ = {g.r_max * 1e3:.4g} mm, $\Lambda$ = {g.lam_min:.4g}, "
            f"D = {g.D:.4g}"
        ),
    )
    ax.semilogx(
        np.asarray(diameters) * 1e3,
        100 * np.asarray(passing),
        "ko",
        ms=5,
        mfc="none",
        label=f"sieve data (rms residual {100 * fit.rms:.3g} %)",
    )
    ax.set_xlabel("particle diameter d (mm)")
    mm_axis(ax)
    ax.set_ylabel("mass passing (%)")
    ax.set_ylim(-2, 102)
    ax.set_title(title or "sieve fit, Shen & Liu (2019) eq. (2)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    return fig


def compression_figure(table, stress: str, measured=None, rms_e=None):
    """Void ratio against log stress, with measured points if given (the volumetric strain,
    downwards, for a material without a void ratio)."""
    fig, ax = subplots(figsize=(6.4, 4.6))
    s = table[stress] / 1e6
    y = "e" if "e" in table else "eps_v"
    ax.semilogx(s, table[y], "k-", lw=1.2, label="prediction")
    ax.semilogx(s[0], table[y][0], "ks", ms=4)
    if measured is not None:
        lab = "measured" + (f" (RMS error of e {rms_e:.3g})" if rms_e is not None else "")
        ax.semilogx(measured.values / 1e6, measured.e, "o", color="C3", mfc="none", label=lab)
    ax.set_xlabel(LABELS[stress])
    if y == "e":
        ax.set_ylabel("void ratio e")
    else:
        ax.set_ylabel(r"volumetric strain $\varepsilon_v$ (-, compression +)")
        ax.invert_yaxis()
    ax.set_title("compression curve")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def gradation_state_figure(table, stress: str, curve):
    """The gradation's fields (:class:`breakmat.registry.GradationCurve`; for the Shen-Liu model
    D and Lam) against stress: the last field on the left axis, the first on the right (log
    axes for the stress and for the fields that vary over decades)."""
    fig, ax = subplots(figsize=(6.4, 4.6))
    k = loading_branch(table[stress])
    s = table[stress] / 1e6
    left, right = curve.fields[-1], curve.fields[0]
    axes = {left: (ax, "C0"), right: (ax.twinx(), "C1")}
    for name, (a, color) in axes.items():
        draw = a.loglog if name in curve.log_fields else a.semilogx
        sym = curve.symbols[name]
        draw(s[1:k], table[name][1:k], f"{color}-", label=f"{sym}, first loading")
        if k < s.size:
            label = f"{sym}, unload/reload" if name == left else None
            draw(s[k - 1 :], table[name][k - 1 :], f"{color}:", lw=1, label=label)
        a.set_ylabel(curve.labels[name], color=color)
    ax.set_xlabel(LABELS[stress])
    lo, hi = curve.limits.get(left, (None, None))
    ax.set_ylim(lo, hi)
    ax.set_title("gradation state")
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = axes[right][0].get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, fontsize=8, loc="center left")
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    return fig


def gradation_figure(
    table, stress: str, curve, parameters, levels, at, measured=(), predicted=(), rms=None
):
    """Gradation curves (:class:`breakmat.registry.GradationCurve` ``curve`` of a material of
    ``parameters``) at the stresses ``levels`` (Pa) of the first loading branch.

    ``at`` are the gradation's fields at ``levels`` (:func:`breakmat.app.point.gradation_at`);
    ``measured`` are :class:`breakmat.io.pointconfig.MeasuredGradation`, ``predicted`` the
    fields at their stresses and ``rms`` their RMS errors (percent passing).
    """
    fig, ax = subplots(figsize=(7.0, 5.0))
    cmap = colours("plasma")
    first = {k: float(table[k][0]) for k in curve.fields}
    ax.semilogx(*_curve(curve, parameters, first), "k--", label="initial")
    sym = r"\sigma_v" if stress == "sigma_v" else "p"
    for j, (s, values) in enumerate(zip(levels, at, strict=True)):
        c = cmap(0.1 + 0.8 * (j + 1) / (len(levels) + 1))
        ax.semilogx(
            *_curve(curve, parameters, values),
            color=c,
            label=rf"${sym}$ = {s / 1e6:.4g} MPa: {curve.describe(values)}",
        )
    for i, (g, values) in enumerate(zip(measured, predicted, strict=True)):
        err = f", RMS {rms[i]:.3g} %" if rms is not None else ""
        color = f"C{i % 10}"
        ax.semilogx(
            *_curve(curve, parameters, values),
            ":",
            color=color,
            lw=1.5,
            label=rf"predicted at ${sym}$ = {g.value / 1e6:.4g} MPa",
        )
        ax.semilogx(
            g.sieve.diameters * 1e3,
            100 * g.sieve.passing,
            "o",
            mfc="none",
            color=color,
            label=f"measured at {g.stress} = {g.value / 1e6:.4g} MPa{err}",
        )
    ax.set_ylim(0, 100)
    ax.set_xlabel("particle diameter d (mm)")
    mm_axis(ax)
    ax.set_ylabel("mass passing (%)")
    ax.set_title("gradation on the first loading")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    return fig


def energy_figure(table, stress: str):
    """The energy audit (THEORY 8, kJ/m^3) against the step number: the Hertz work and the strain
    work, the stored energy, the released energy, the shear dissipation and the surface energy
    (the columns of the driver table that it has)."""
    fig, ax = subplots(figsize=(6.4, 4.6))
    step = table["step"]
    for name, style in (
        ("work_H", "k-"),
        ("work", "k:"),
        ("stored", "C0-"),
        ("released", "C1--"),
        ("dissipated_shear", "C2-."),
        ("surface", "C3-."),
    ):
        if name in table:
            ax.plot(step, table[name] / 1e3, style, label=name)
    k = loading_branch(table[stress])
    if k < step.size:
        ax.axvline(step[k - 1], color="grey", ls=":", lw=1)
        ax.text(
            step[k - 1],
            0.97,
            " unloading",
            color="grey",
            fontsize=8,
            va="top",
            transform=ax.get_xaxis_transform(),
        )
    ax.set_xlabel("step")
    ax.set_ylabel(r"energy per unit volume (kJ/m$^3$)")
    ax.set_title(r"energy audit: $W_H = \Delta U + \Phi_b + \Phi_s$")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def shear_field(table, curve) -> tuple[str, str]:
    """The column of a shear figure's fourth panel and its label: the gradation's last field
    (for the Shen-Liu model D) if the material has one, else the deviatoric strain."""
    if curve is not None:
        return curve.fields[-1], curve.labels[curve.fields[-1]]
    return "eps_s", r"deviatoric strain $\varepsilon_s$ (-)"


def shear_figure(
    table, M, title: str = "", start: int = 0, tables=None, field=("D", "fractal dimension D")
):
    """A 2 x 2 panel of a shear path: q against the axial strain, the volumetric strain against
    the axial strain, the stress path in p-q with the cone q = M p (and q = -M p if the path
    goes into extension; none if ``M`` is None), and the column ``field`` = (name, label; for
    the Shen-Liu model D) against the axial strain. Here q = sigma_v - sigma_h, signed
    (negative in extension; the table's ``q`` column is the invariant, its absolute value). The strains (percent, compression positive) are measured from row ``start`` (the
    start of shearing); ``tables`` (a dict label -> (table, start)) draws several runs
    side by side instead of ``table``."""
    runs = tables if tables is not None else {None: (table, start)}
    fig, axs = subplots(2, 2, figsize=(9.6, 7.6))
    (aq, av), (apq, aD) = axs
    p_max, q_max = 0.0, 0.0
    for j, (label, (t, k)) in enumerate(runs.items()):
        c = (f"C{j}", ("-", "--", "-.", ":")[j % 4])  # dashes show overlapping paths
        ea = 100.0 * (t["eps_a"][k:] - t["eps_a"][k])
        ev = 100.0 * (t["eps_v"][k:] - t["eps_v"][k])
        p, q = t["p"][k:] / 1e6, (t["sigma_v"][k:] - t["sigma_h"][k:]) / 1e6  # signed q
        style = dict(color=c[0], ls=c[1], label=label)
        aq.plot(ea, q, **style)
        av.plot(ea, ev, **style)
        apq.plot(p, q, **style)
        apq.plot(p[0], q[0], "o", color=c[0], ms=4)
        aD.plot(ea, t[field[0]][k:], **style)
        p_max, q_max = max(p_max, float(p.max())), max(q_max, float(np.abs(q).max()))
    if M is not None:
        pl = np.array([0.0, 1.1 * max(p_max, q_max / M)])
        apq.plot(pl, M * pl, "k--", lw=1, label=rf"cone $q = Mp$, M = {M:.3g}")
        if any(float((t["sigma_v"][k:] - t["sigma_h"][k:]).min()) < 0 for t, k in runs.values()):
            apq.plot(pl, -M * pl, "k--", lw=1)
    aq.set_ylabel(r"$q = \sigma_v - \sigma_h$ (MPa)")
    av.set_ylabel(r"volumetric strain $\varepsilon_v$ (%, compression +)")
    aD.set_ylabel(field[1])
    for a in (aq, av, aD):
        a.set_xlabel(r"axial strain $\varepsilon_a$ since the start of shearing (%)")
    apq.set_xlabel(r"mean stress $p$ (MPa)")
    apq.set_ylabel(r"$q = \sigma_v - \sigma_h$ (MPa)")
    apq.set_xlim(left=0.0)
    aq.set_title("stress-strain")
    av.set_title("volume change")
    apq.set_title("stress path")
    aD.set_title("breakage")
    for a in axs.flat:
        a.grid(True, alpha=0.3)
    if M is not None or tables is not None:  # the cone or the runs are labelled
        apq.legend(fontsize=8, loc="upper left")
    if tables is not None:
        aq.legend(fontsize=8, loc="lower right")
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def data_figure(spec: dict):
    """A figure described as data (:meth:`breakmat.registry.Calibration.figures`): its series
    over one axis, log in x if ``xlog``; stresses in Pa are drawn as given."""
    fig, ax = subplots(figsize=(6.4, 4.6))
    for series in spec["series"]:
        ax.plot(series["x"], series["y"], series.get("style", "-"), label=series["label"], ms=4)
    if spec.get("xlog"):
        ax.set_xscale("log")
    ax.set_xlabel(spec["xlabel"])
    ax.set_ylabel(spec["ylabel"])
    ax.set_title(spec["title"])
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig

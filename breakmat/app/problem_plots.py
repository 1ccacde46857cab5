"""Figures of the triaxial, footing and mesh problems (``breakmat triaxial``, ``breakmat
footing``, ``breakmat solve``):
from the response table, and a picture of a field on the mesh (matplotlib on the r-z section,
no ParaView needed). The oedometer's figures are :mod:`breakmat.app.oedometer_plots`.

- triaxial: ``<basename>_shear.png``, the deviator stress q and the volumetric strain against
  the axial strain since the start of shearing, and the stress path p-q with the cone q = M p
  (:func:`triaxial_figure`); ``<basename>_barrel.png``, the lateral face's radial
  displacement against height at the last step (:func:`barrel_figure`);
- footing: ``<basename>_load_settlement.png``, the mean bearing stress against settlement
  over the footing's radius (:func:`load_settlement_figure`); ``<basename>_field_D.png``, D
  (or another field) under the footing at the last step (:func:`field_figure`);
- mesh: with a platen ``<basename>_load_settlement.png`` (:func:`platen_figure`), and
  ``<basename>_field_D.png`` on the whole mesh at the last step.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..localisation import ellipticity
from .figkit import colours, save, subplots

__all__ = [
    "barrel_figure",
    "field_figure",
    "load_settlement_figure",
    "platen_figure",
    "triaxial_figure",
]


def triaxial_figure(table, M=None, title: str = "triaxial test"):
    """q and eps_v against eps_a (percent, since the start of shearing) and the p-q path."""
    t = {k: np.asarray(v, dtype=float) for k, v in table.items()}
    k = int(np.flatnonzero(t["stage"] == 0)[-1])  # the end of the consolidation
    ea = 100 * (t["eps_a"][k:] - t["eps_a"][k])
    ev = 100 * (t["eps_v"][k:] - t["eps_v"][k])
    fig, (aq, av, apq) = subplots(1, 3, figsize=(13.5, 4.2), layout="constrained")
    aq.plot(ea, t["q"][k:] / 1e6, "k-", label="q (platen)")
    aq.plot(ea, t["q_mean"][k:] / 1e6, "C0--", label="q (specimen mean)")
    aq.set_xlabel(r"axial strain $\varepsilon_a$ since the start of shearing (%)")
    aq.set_ylabel("deviator stress q (MPa)")
    aq.legend(fontsize=8)
    av.plot(ea, ev, "k-")
    av.set_xlabel(r"axial strain $\varepsilon_a$ since the start of shearing (%)")
    av.set_ylabel(r"volumetric strain $\varepsilon_v$ (%, compression +)")
    p, q = t["p"] / 1e6, t["q"] / 1e6
    apq.plot(p, q, "k-", label="stress path (platen)")
    apq.plot(p[k], q[k], "ko", ms=4)
    if M is not None:
        pl = np.array([0.0, 1.1 * max(float(p.max()), float(np.abs(q).max()) / M)])
        apq.plot(pl, M * pl, "k--", lw=1, label=rf"cone $q = Mp$, M = {M:.3g}")
    apq.set_xlabel("mean stress p (MPa)")
    apq.set_ylabel("q (MPa)")
    apq.set_xlim(left=0.0)
    apq.legend(fontsize=8)
    for a in (aq, av, apq):
        a.grid(True, alpha=0.3)
    fig.suptitle(title)
    return fig


def barrel_figure(profile, radius: float, title: str = "barrelling"):
    """The lateral face's radial displacement (mm) against height (mm), from a depth profile
    with ``u_r_face``."""
    fig, ax = subplots(figsize=(4.6, 5.2), layout="constrained")
    z = 1e3 * np.asarray(profile["z"])
    ax.plot(1e3 * np.asarray(profile["u_r_face"]), z, "k-o", ms=3)
    ax.axvline(0.0, color="grey", lw=0.8)
    ax.set_xlabel(r"radial displacement of the lateral face $u_r$ (mm)")
    ax.set_ylabel("height z (mm)")
    ax.set_title(f"{title} (R = {1e3 * radius:.3g} mm)")
    ax.grid(True, alpha=0.3)
    return fig


def load_settlement_figure(table, radius: float, title: str = "footing"):
    """The mean bearing stress (MPa) against settlement / radius."""
    t = {k: np.asarray(v, dtype=float) for k, v in table.items()}
    fig, ax = subplots(figsize=(6.0, 4.4), layout="constrained")
    ax.plot(t["s_over_a"], t["bearing"] / 1e6, "k-o", ms=2.5)
    ax.set_xlabel(f"settlement / footing radius (a = {radius:.3g} m)")
    ax.set_ylabel("mean bearing stress F / (pi a^2) (MPa)")
    ax.set_title(f"{title}: load-settlement")
    ax.grid(True, alpha=0.3)
    return fig


def platen_figure(table, title: str = "platen"):
    """The platen's mean bearing stress (MPa) against its settlement (mm)."""
    t = {k: np.asarray(v, dtype=float) for k, v in table.items()}
    fig, ax = subplots(figsize=(6.0, 4.4), layout="constrained")
    ax.plot(1e3 * t["settlement"], t["bearing"] / 1e6, "k-o", ms=2.5)
    ax.set_xlabel("settlement of the platen (mm)")
    ax.set_ylabel("mean bearing stress F / A (MPa)")
    ax.set_title(f"{title}: load-settlement")
    ax.grid(True, alpha=0.3)
    return fig


def field_figure(problem, c, field: str = "D", window=None, title: str = ""):
    """The element means of an output field of a committed solution ``c`` on the problem's
    mesh (r-z section, mm), clipped to ``window`` = (r_max, depth below the top) in m; the
    elements where a point's tangent has lost ellipticity outlined in red."""
    from matplotlib.collections import PolyCollection

    from fem.output import element_average

    values = element_average(problem.basis, np.asarray(problem.fields(c)[field], dtype=float))
    mesh = problem.mesh
    corners = mesh.t[:4] if mesh.t.shape[0] >= 4 else mesh.t[:3]
    polys = np.moveaxis(mesh.p[:, corners], 0, -1) * 1e3  # (nverts, nelems, 2)
    polys = np.swapaxes(polys, 0, 1)
    fig, ax = subplots(figsize=(6.4, 4.8), layout="constrained")
    pc = PolyCollection(polys, array=values, cmap=colours("viridis"), edgecolors="face")
    ax.add_collection(pc)
    # the elements with a point whose tangent has lost ellipticity (breakmat.localisation)
    lost = ellipticity(c.tangent).min(axis=1) <= 0
    if lost.any():
        ax.add_collection(
            PolyCollection(
                polys[lost],
                facecolors="none",
                edgecolors="tab:red",
                linewidths=0.8,
                label=f"tangent not elliptic ({int(lost.sum())} elements)",
            )
        )
        ax.legend(loc="lower right", fontsize="small")
    top = 1e3 * float(mesh.p[1].max())
    if window is not None:
        ax.set_xlim(0.0, 1e3 * window[0])
        ax.set_ylim(top - 1e3 * window[1], top)
    else:
        ax.autoscale_view()
    ax.set_aspect("equal")
    ax.set_xlabel("r (mm)")
    ax.set_ylabel("z (mm)")
    fig.colorbar(pc, ax=ax, label=field)
    ax.set_title(title or f"{field} at step {int(round(c.t))}")
    return fig


def problem_figures(kind: str, result, out, basename: str, dpi: int = 120) -> list:
    """Write the figures of a triaxial or footing run (module docstring); their paths."""
    from .. import registry

    cfg, table, problem, final = result.config, result.table, result.oedometer, result.final
    spec = registry.get(cfg.model)
    paths = []
    if kind == "triaxial":
        M = spec.shear_strength(cfg.material)
        paths.append(save(triaxial_figure(table, M), out / f"{basename}_shear.png", dpi))
        prof = problem.depth_profile(final)
        paths.append(save(barrel_figure(prof, cfg.radius), out / f"{basename}_barrel.png", dpi))
    elif kind == "footing":
        fig = load_settlement_figure(table, cfg.footing_radius)
        paths.append(save(fig, out / f"{basename}_load_settlement.png", dpi))
        field = spec.gradation.fields[-1] if spec.gradation is not None else "p"
        a = cfg.footing_radius
        fig = field_figure(
            problem,
            final,
            field,
            window=(min(4 * a, cfg.layer_radius), min(4 * a, cfg.layer_depth)),
        )
        paths.append(save(fig, out / f"{basename}_field_{field}.png", dpi))
    elif kind == "mesh":
        if "bearing" in table:
            fig = platen_figure(table, Path(cfg.mesh_file).name)
            paths.append(save(fig, out / f"{basename}_load_settlement.png", dpi))
        field = spec.gradation.fields[-1] if spec.gradation is not None else "p"
        p = problem.mesh.p
        r = problem.platen_radius  # the picture around the platen, where the breakage is
        size = (float(p[0].max()), float(p[1].max() - p[1].min()))
        window = None if r is None else (min(4 * r, size[0]), min(4 * r, size[1]))
        fig = field_figure(problem, final, field, window=window)
        paths.append(save(fig, out / f"{basename}_field_{field}.png", dpi))
    return paths

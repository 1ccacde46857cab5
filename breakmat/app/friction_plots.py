r"""Figures of wall friction in an FE oedometer: where the load goes, and what it does.

Each function takes response tables (dicts of columns as :func:`fem.run.run` records them, or
as read back from the run's CSV) or depth profiles (:meth:`fem.oedometer.Oedometer.depth_profile`)
and returns a matplotlib Figure (object API only, no pyplot):

- :func:`forces_figure`: the base force over the platen force, and the ring's share
  F_ring / F_platen, against the platen stress (loading and unloading);
- :func:`depth_figure`: a field (e.g. D) of the depth profiles against the height above the
  base, one curve per profile;
- :func:`depth_levels`: the steps of a few load levels on the loading branch, to draw depth
  profiles at;
- :func:`apparent_curve_figure`: the apparent compression curve (the void ratio against the
  platen stress, what an oedometer test reports) beside the specimen-mean one (against the
  volume-mean vertical stress).
"""

from __future__ import annotations

import numpy as np

from .figkit import subplots


def _figure(ncols=1, figsize=(5.5, 4.0)):
    fig, axes = subplots(1, ncols, figsize=figsize, layout="constrained", squeeze=False)
    return fig, list(axes[0])


def _col(table, name):
    """A column of a response table as floats (the CSV's ``name [unit]`` headers read back by
    :func:`breakmat.io.csvdata.read_columns` without their units)."""
    if name not in table:
        raise KeyError(f"the table has no column {name!r}")
    return np.asarray(table[name], dtype=float)


def draw_forces(ax_ratio, ax_share, table, label=None, **style):
    """Draw F_base/F_platen (on ``ax_ratio``) and F_ring/F_platen (on ``ax_share``, unless
    None) against the platen stress (MPa)."""
    fp = _col(table, "F_platen")
    fb = _col(table, "F_base")
    fr = _col(table, "F_ring")
    s = _col(table, "sigma_v_platen") / 1e6
    ok = (fp > 0) & (s > 0)
    ax_ratio.semilogx(s[ok], fb[ok] / fp[ok], label=label, **style)
    if ax_share is not None:
        ax_share.semilogx(s[ok], fr[ok] / fp[ok], label=label, **style)


def forces_figure(tables: dict):
    """``tables``: label -> response table. Base/platen force ratio and the ring's share."""
    fig, (a, b) = _figure(2, (10, 4))
    for label, table in tables.items():
        draw_forces(a, b, table, label, marker="o", ms=2)
    a.set_ylabel(r"$F_{base}/F_{platen}$ (-)")
    b.set_ylabel(r"$F_{ring}/F_{platen}$ (-)")
    a.set_title("Load reaching the base")
    b.set_title("Load carried by the ring (friction)")
    for ax in (a, b):
        ax.set_xlabel(r"platen stress $\sigma_v$ (MPa)")
        ax.grid(True, which="both", alpha=0.3)
    a.legend()
    return fig


def draw_depth(ax, profile: dict, field: str, height: float, label=None, **style):
    """Draw ``profile[field]`` against z/H."""
    ax.plot(np.asarray(profile[field]), np.asarray(profile["z"]) / height, label=label, **style)


def depth_figure(profiles: dict, field: str, height: float, xlabel: str | None = None):
    """``profiles``: label -> depth profile. ``field`` against the height above the base."""
    fig, (ax,) = _figure()
    for label, prof in profiles.items():
        draw_depth(ax, prof, field, height, label, marker="o", ms=3)
    ax.set_xlabel(xlabel or field)
    ax.set_ylabel("height above the base z/H (-)")
    ax.set_title(f"{field} against depth (platen at z/H = 1)")
    ax.grid(True, alpha=0.3)
    ax.legend()
    return fig


def draw_apparent(ax, table, e0: float | None = None, label=None, color=None):
    """Draw e against the platen stress (solid) and against the specimen-mean vertical stress
    (dashed). e is the table's ``mean_e``, or without it e0 - (1 + e0) axial strain (the
    solids' volume is conserved)."""
    if "mean_e" in table:
        e = _col(table, "mean_e")
    else:
        e = e0 - (1 + e0) * _col(table, "axial_strain")
    sp = _col(table, "sigma_v_platen") / 1e6
    sm = _col(table, "sigma_v_mean") / 1e6
    ok = (sp > 0) & (sm > 0)
    (line,) = ax.semilogx(sp[ok], e[ok], "-", color=color, label=f"{label}: platen stress")
    ax.semilogx(sm[ok], e[ok], "--", color=line.get_color(), label=f"{label}: specimen mean")


def apparent_curve_figure(tables: dict, e0: float | None = None):
    """``tables``: label -> response table. Apparent and specimen-mean compression curves."""
    fig, (ax,) = _figure(figsize=(6, 4.5))
    for label, table in tables.items():
        draw_apparent(ax, table, e0, label)
    ax.set_xlabel(r"vertical stress $\sigma_v$ (MPa)")
    ax.set_ylabel("void ratio e (-)")
    ax.set_title("Apparent (platen) and specimen-mean compression curves")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    return fig


def depth_levels(table, n: int = 4) -> list[int]:
    """Up to ``n`` steps of the first loading branch, evenly spaced in log platen stress and
    ending at its peak (for :func:`depth_figure`)."""
    s = _col(table, "sigma_v_platen")
    peak = int(np.argmax(s))
    if peak == 0 or s[1] <= 0:
        return [peak]
    levels = np.geomspace(s[1], s[peak], n)
    steps = [int(np.argmin(np.abs(np.log(s[1 : peak + 1] / v)))) + 1 for v in levels]
    return sorted(set(steps))

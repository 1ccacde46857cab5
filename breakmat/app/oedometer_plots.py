r"""Figures of the global response of an FE oedometer run, and the comparison with measurements.

:func:`response_figures` writes these PNGs from the response table (the run's CSV) into a
folder, each drawn by its own function (which returns the matplotlib Figure):

- ``<basename>_stress_strain.png`` (:func:`stress_strain_figure`): vertical stress (platen and
  base) against axial strain;
- ``<basename>_e_log_sigma.png`` (:func:`e_log_sigma_figure`): void ratio ``mean_e`` against
  log vertical stress, with the measured points when given;
- ``<basename>_gradation.png`` (:func:`gradation_figure`): ``mean_D`` and ``mean_lam_min``
  against log vertical stress;
- ``<basename>_lateral_ratio.png`` (:func:`lateral_ratio_figure`): ring stress over platen
  stress, sigma_h / sigma_v;
- ``<basename>_sieve_curves.png`` (:func:`sieve_curves_figure`): only with measured sieve
  curves (below);
- with wall friction (a nonzero ``F_ring``), from :mod:`breakmat.app.friction_plots`:
  ``<basename>_forces.png`` (F_base/F_platen and F_ring/F_platen against the platen stress),
  ``<basename>_apparent.png`` (e against the platen stress beside e against the specimen-mean
  vertical stress) and, when the run's depth-profile CSVs are given (``depth``),
  ``<basename>_depth_D.png`` (D against the height at a few load levels of the loading branch,
  :func:`~breakmat.app.friction_plots.depth_levels`).

A figure whose columns the material does not output (e.g. ``linear_elastic`` has no e or D)
is left out. Each PNG is written to a temporary file and moved into place, so an interrupted
run never leaves a partial image.

Comparison with measurements (:func:`compare_measured`)
    Both curves are split into branches where the vertical stress changes direction (loading,
    unloading, reloading). The k-th measured branch is compared with the k-th predicted branch:
    the prediction is interpolated linearly in :math:`\log\sigma_v` at the measured stresses,
    and :math:`\mathrm{RMS} = \sqrt{\tfrac1n\sum_i (e_{pred}(\sigma_i) - e_i)^2}` over the
    measured points inside the predicted branch's stress range; points outside it are counted
    in ``n_outside`` and left out.

Measured gradations (:func:`compare_gradations`)
    A sieve curve measured after loading to :math:`\sigma_v` is compared with the gradation of
    the specimen's volume means of the material's gradation fields
    (:class:`breakmat.registry.GradationCurve`; for the Shen-Liu model the fractal gradation
    (2) of ``mean_lam_min`` and ``mean_D``), interpolated linearly in :math:`\log\sigma_v`
    (the fields over decades in log) on the first loading branch: :math:`\mathrm{RMS} = \sqrt{\tfrac1n\sum_i 100^2(M_{pred}(d_i) - M_i)^2}`
    in percent passing over the measured sieves. For a homogeneous specimen (smooth ring, one
    layer) this is the gradation of every point; for a non-homogeneous one the mean gradation
    stands in for the mixture of the points' gradations. The PNG
    ``<basename>_sieve_curves.png`` draws the measured and predicted curves.

Only matplotlib's object API is used (no pyplot, no global backend state).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..io.atomic import atomic_write_text
from ..io.csvdata import read_columns, read_measured_csv
from .figkit import figure, save, subplots

SIGMA_UNITS = {"Pa": 1.0, "kPa": 1e3, "MPa": 1e6, "GPa": 1e9}
_SIGMA_RE = re.compile(r"^sigma_v[ _]*[\[(]?(Pa|kPa|MPa|GPa)[\])]?$")
_E_RE = re.compile(r"^e(\s*[\[(]-[\])])?$")


@dataclass(frozen=True)
class Measured:
    """Measured points: vertical stress ``sigma_v`` (Pa) and void ratio ``e``, in file order."""

    sigma_v: np.ndarray
    e: np.ndarray
    path: Path


@dataclass(frozen=True)
class Comparison:
    """Prediction at the measured stresses (:func:`compare_measured`).

    ``e_predicted`` is NaN at the points outside the predicted branch's stress range;
    ``rms_e`` is over the other ``n_compared`` points.
    """

    measured: Measured
    branch: np.ndarray
    e_predicted: np.ndarray
    rms_e: float
    n_compared: int
    n_outside: int

    def summary(self) -> str:
        out = f", {self.n_outside} outside the predicted stress range" if self.n_outside else ""
        return (
            f"RMS error of e at {self.n_compared} measured stresses: {self.rms_e:.4g} "
            f"({self.measured.path.name}{out})"
        )


def read_measured(path) -> Measured:
    """Read a CSV of measurements (:func:`breakmat.io.csvdata.read_measured_csv`): a void ratio
    column ``e`` and a vertical stress column whose name states the unit: ``sigma_v_Pa``,
    ``sigma_v_kPa``, ``sigma_v_MPa``, ``sigma_v_GPa`` (also ``sigma_v [MPa]`` or ``sigma_v
    (MPa)``). Lines starting with ``#`` are comments; other columns are ignored. Raises
    ``ValueError`` naming the file, line and column."""
    path = Path(path)
    curve = read_measured_csv(path, prefer="sigma_v")
    if curve.stress != "sigma_v":
        raise ValueError(
            f"measured CSV {str(path)!r} needs a vertical stress column named with its unit "
            f"(sigma_v_Pa, sigma_v_kPa or sigma_v_MPa), not {curve.column!r}"
        )
    return Measured(curve.values, curve.e, path)


def branches(sigma) -> np.ndarray:
    """Branch number of every point: it grows where the stress changes direction."""
    sigma = np.asarray(sigma, dtype=float)
    out = np.zeros(len(sigma), dtype=int)
    direction, k = 0, 0
    for i in range(1, len(sigma)):
        d = int(np.sign(sigma[i] - sigma[i - 1]))
        if d and direction and d != direction:
            k += 1
        if d:
            direction = d
        out[i] = k
    return out


def compare_measured(table: dict, measured: Measured) -> Comparison:
    """Predicted void ratio at the measured stresses and the RMS error (module docstring)."""
    if "mean_e" not in table:
        raise ValueError("the material gives no void ratio (mean_e): nothing to compare with")
    s_p = np.asarray(table["sigma_v_platen"], dtype=float)
    e_p = np.asarray(table["mean_e"], dtype=float)
    keep = s_p > 0
    s_p, e_p = s_p[keep], e_p[keep]
    b_p, b_m = branches(s_p), branches(measured.sigma_v)
    if b_m.max() > b_p.max():
        raise ValueError(
            f"the measurements have {b_m.max() + 1} loading/unloading branches, the "
            f"prediction only {b_p.max() + 1}"
        )
    pred = np.full(len(measured.e), np.nan)
    for k in range(b_m.max() + 1):
        idx = np.flatnonzero(b_p == k)
        if k > 0:  # the turning point ends the branch before and starts this one
            idx = np.concatenate([[idx[0] - 1], idx])
        x, y = np.log(s_p[idx]), e_p[idx]
        order = np.argsort(x)
        x, y = x[order], y[order]
        m = b_m == k
        xm = np.log(measured.sigma_v[m])
        inside = (xm >= x[0]) & (xm <= x[-1])
        vals = np.full(xm.shape, np.nan)
        vals[inside] = np.interp(xm[inside], x, y)
        pred[m] = vals
    ok = np.isfinite(pred)
    if not ok.any():
        raise ValueError(
            f"no measured stress of {measured.path.name} lies in the predicted range "
            f"{s_p.min():.4g} .. {s_p.max():.4g} Pa"
        )
    rms = float(np.sqrt(np.mean((pred[ok] - measured.e[ok]) ** 2)))
    return Comparison(measured, b_m, pred, rms, int(ok.sum()), int((~ok).sum()))


@dataclass(frozen=True)
class GradationComparison:
    """A measured sieve curve at ``sigma_v`` (Pa) and the predicted mean gradation there: the
    volume means of the gradation's fields (``values``) of the material's
    :class:`~breakmat.registry.GradationCurve` ``curve`` with ``parameters``."""

    sigma_v: float
    sieve: object  # breakmat.io.csvdata.SieveData: diameters (m), passing (fraction)
    values: dict
    curve: object
    parameters: dict
    rms_passing_percent: float

    def summary(self) -> str:
        fields = ", ".join(f"{k} = {v:.4g}" for k, v in self.values.items())
        return (
            f"measured gradation at sigma_v = {self.sigma_v / 1e6:.4g} MPa "
            f"({self.sieve.path.name}): predicted {fields}; RMS error of passing = "
            f"{self.rms_passing_percent:.4g} %"
        )


def compare_gradations(table: dict, measured, curve, parameters) -> list[GradationComparison]:
    """Predicted mean gradation at each measured ``(sigma_v, SieveData)`` (module docstring),
    for a material with the grain-size capability ``curve``
    (:class:`breakmat.registry.GradationCurve`) and ``parameters``.

    Raises ValueError naming the measurement whose stress lies outside the first loading
    branch of the prediction.
    """
    names = [f"mean_{k}" for k in curve.fields]
    if any(n not in table for n in names):
        raise ValueError(f"the run has no gradation ({', '.join(names)}): nothing to compare with")
    s_p = np.asarray(table["sigma_v_platen"], dtype=float)
    keep = s_p > 0
    first = branches(s_p[keep]) == 0
    x = np.log(s_p[keep][first])
    cols = {}
    for k in curve.fields:
        col = np.asarray(table[f"mean_{k}"], dtype=float)[keep][first]
        cols[k] = np.log(col) if k in curve.log_fields else col
    out = []
    for i, (sv, sieve) in enumerate(measured):
        if not (x[0] <= np.log(sv) <= x[-1] + 1e-12):
            raise ValueError(
                f"measured.gradation[{i}].sigma_v = {sv!r} Pa lies outside the first loading "
                f"branch of the prediction ({np.exp(x[0]):.4g} .. {np.exp(x[-1]):.4g} Pa)"
            )
        values = {}
        for k, col in cols.items():
            v = float(np.interp(np.log(sv), x, col))
            values[k] = float(np.exp(v)) if k in curve.log_fields else v
        diff = 100.0 * (curve.passing(parameters, values, sieve.diameters) - sieve.passing)
        rms = float(np.sqrt(np.mean(diff**2)))
        out.append(GradationComparison(float(sv), sieve, values, curve, dict(parameters), rms))
    return out


def write_comparison_csv(comparison: Comparison, path) -> Path:
    """Per-point comparison as CSV (atomic): sigma_v_Pa, branch, e_measured, e_predicted."""
    c = comparison
    lines = ["sigma_v_Pa,branch,e_measured,e_predicted\n"]
    lines += [
        f"{s!r},{int(b)},{e!r},{p!r}\n"
        for s, b, e, p in zip(
            c.measured.sigma_v.tolist(),
            c.branch,
            c.measured.e.tolist(),
            c.e_predicted.tolist(),
            strict=True,
        )
    ]
    lines.append(f"# {c.summary()}\n")
    return atomic_write_text(path, "".join(lines))


def _figure(figsize=(5.5, 4.0)):
    return subplots(figsize=figsize, layout="constrained")


def _logx(sigma):
    """Stresses (MPa) of the points with sigma_v > 0 and their mask (for log axes)."""
    sigma = np.asarray(sigma, dtype=float)
    return sigma > 0, sigma / 1e6


def stress_strain_figure(table):
    """Vertical stress at the platen and at the base against axial strain."""
    _, s_mpa = _logx(table["sigma_v_platen"])
    fig, ax = _figure()
    ax.plot(table["axial_strain"], s_mpa, "o-", ms=3, label="platen")
    ax.plot(table["axial_strain"], np.asarray(table["sigma_v_base"]) / 1e6, "--", label="base")
    ax.set_xlabel("axial strain (-)")
    ax.set_ylabel(r"vertical stress $\sigma_v$ (MPa)")
    ax.set_title("Vertical stress against axial strain")
    ax.grid(True, alpha=0.3)
    ax.legend()
    return fig


def e_log_sigma_figure(table, comparison: Comparison | None = None):
    """Void ratio ``mean_e`` against log vertical stress; the measured points of
    ``comparison`` and its RMS error in the title when given."""
    pos, s_mpa = _logx(table["sigma_v_platen"])
    fig, ax = _figure()
    ax.semilogx(s_mpa[pos], np.asarray(table["mean_e"])[pos], "o-", ms=3, label="FE prediction")
    if comparison is not None:
        m = comparison.measured
        ax.semilogx(m.sigma_v / 1e6, m.e, "s", mfc="none", color="C3", label=m.path.name)
        ax.set_title(f"Void ratio: RMS error of e = {comparison.rms_e:.3g}")
        ax.legend()
    else:
        ax.set_title("Void ratio against vertical stress")
    ax.set_xlabel(r"vertical stress $\sigma_v$ (MPa)")
    ax.set_ylabel("void ratio e (-)")
    ax.grid(True, which="both", alpha=0.3)
    return fig


def gradation_figure(table):
    """``mean_D`` (top) and ``mean_lam_min`` (bottom, log) against log vertical stress."""
    pos, s_mpa = _logx(table["sigma_v_platen"])
    fig = figure((5.5, 5.5), layout="constrained")
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    ax1.semilogx(s_mpa[pos], np.asarray(table["mean_D"])[pos], "o-", ms=3)
    ax1.set_ylabel("fractal dimension D (-)")
    ax1.set_title(r"Gradation (specimen means): D and $\lambda_{min}$")
    ax2.loglog(s_mpa[pos], np.asarray(table["mean_lam_min"])[pos], "s-", ms=3, color="C1")
    ax2.set_ylabel(r"size ratio $\lambda_{min}$ (-)")
    ax2.set_xlabel(r"vertical stress $\sigma_v$ (MPa)")
    for a in (ax1, ax2):
        a.grid(True, which="both", alpha=0.3)
    return fig


def _ratio_limits(ratio):
    """y-limits of the lateral ratio: ``min(0, 1.1 min)`` to ``max(1, 1.1 max)`` of its finite
    values, 0 to 1 when there are none."""
    finite = ratio[np.isfinite(ratio)]
    if not finite.size:
        return 0.0, 1.0
    return min(0.0, 1.1 * float(finite.min())), max(1.0, 1.1 * float(finite.max()))


def lateral_ratio_figure(table):
    """Ring stress over platen stress, sigma_h / sigma_v, against log vertical stress."""
    sv = np.asarray(table["sigma_v_platen"], dtype=float)
    pos, s_mpa = _logx(sv)
    ratio = np.asarray(table["sigma_h_ring"], dtype=float)[pos] / sv[pos]
    fig, ax = _figure()
    ax.semilogx(s_mpa[pos], ratio, "o-", ms=3)
    ax.set_xlabel(r"vertical stress $\sigma_v$ (MPa)")
    ax.set_ylabel(r"lateral stress ratio $\sigma_h/\sigma_v$ (-)")
    ax.set_title("Lateral stress ratio (ring over platen)")
    ax.set_ylim(*_ratio_limits(ratio))
    ax.grid(True, which="both", alpha=0.3)
    return fig


def _draw_sieve_comparison(ax, g: GradationComparison, color: str):
    """The predicted curve of ``g`` (up to 1.5 d_max, 100 % passing there) and its measured
    sieve points."""
    d, passing = g.curve.curve(g.parameters, g.values)
    ax.semilogx(
        np.r_[d, 1.5 * d[-1]] * 1e3,
        100 * np.r_[passing, 1.0],
        "-",
        color=color,
        label=rf"FE at $\sigma_v$ = {g.sigma_v / 1e6:.4g} MPa: {g.curve.describe(g.values)}",
    )
    ax.semilogx(
        g.sieve.diameters * 1e3,
        100 * g.sieve.passing,
        "o",
        mfc="none",
        color=color,
        label=f"{g.sieve.path.name} (RMS {g.rms_passing_percent:.3g} %)",
    )


def sieve_curves_figure(gradations):
    """Measured and predicted sieve curves of :func:`compare_gradations`, one colour each."""
    fig, ax = _figure((6.4, 4.6))
    for i, g in enumerate(gradations):
        _draw_sieve_comparison(ax, g, f"C{i % 10}")
    ax.set_ylim(0, 100)
    ax.set_xlabel("particle diameter d (mm)")
    ax.set_ylabel("mass passing (%)")
    ax.set_title("Gradation: measured and predicted (specimen means)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="upper left")
    return fig


def _figures(table, comparison, gradations, depth=None):
    """``(name, figure)`` of every figure the table's columns allow, in file order, each made
    when asked for."""
    from . import friction_plots as fp

    yield "stress_strain", stress_strain_figure(table)
    if "mean_e" in table:
        yield "e_log_sigma", e_log_sigma_figure(table, comparison)
    if "mean_D" in table and "mean_lam_min" in table:
        yield "gradation", gradation_figure(table)
    yield "lateral_ratio", lateral_ratio_figure(table)
    if gradations:
        yield "sieve_curves", sieve_curves_figure(gradations)
    if "F_ring" in table and np.any(np.asarray(table["F_ring"], dtype=float) != 0):
        yield "forces", fp.forces_figure({"FE": table})
        if "mean_e" in table:
            yield "apparent", fp.apparent_curve_figure({"FE": table})
        if depth is not None:
            profiles = {}
            for step in fp.depth_levels(table):
                prof = depth(step)
                if prof is not None and "D" in prof:
                    s = float(table["sigma_v_platen"][step]) / 1e6
                    profiles[f"{s:.3g} MPa (step {step})"] = prof
            if profiles:
                height = _slab_height(next(iter(profiles.values())))
                yield "depth_D", fp.depth_figure(profiles, "D", height, "fractal dimension D (-)")


def _slab_height(profile) -> float:
    """H of a depth profile whose slabs of equal height are centred at ``z``."""
    z = np.asarray(profile["z"], dtype=float)
    return float(z[-1] + z[0])


def depth_reader(csv_path, basename: str):
    """``depth(step)``: the depth profile of ``step`` read from the run's
    ``<basename>_depth_<step>.csv`` beside ``csv_path``, or None when it is not there."""
    folder = Path(csv_path).parent

    def depth(step: int):
        path = folder / f"{basename}_depth_{step:04d}.csv"
        return read_columns(path) if path.is_file() else None

    return depth


def response_figures(
    table,
    out_dir,
    basename: str = "oedometer",
    comparison: Comparison | None = None,
    dpi=120,
    gradations=(),
    depth=None,
) -> list[Path]:
    """Write the PNGs of the module docstring, ``<basename>_<name>.png``; returns their paths.

    ``table`` is the response table (dict of columns, e.g. ``OedometerResult.table``) or the
    path of the run's CSV. ``gradations`` (from :func:`compare_gradations`) adds
    ``<basename>_sieve_curves.png``; ``depth`` (``depth(step) -> profile or None``, e.g.
    :func:`depth_reader`; found beside the CSV when ``table`` is its path) the depth figure.
    Each figure is written before the next one is made.
    """
    if not isinstance(table, dict):
        if depth is None:
            depth = depth_reader(table, basename)
        table = read_columns(table)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    return [
        save(fig, out / f"{basename}_{name}.png", dpi)
        for name, fig in _figures(table, comparison, gradations, depth)
    ]

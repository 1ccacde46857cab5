"""The ``breakmat`` command: one entry point with subcommands.

- ``breakmat fit sieve.csv [--r-max MM] [--unit U] [--out DIR]``: fit eq. (2) to sieve data;
- ``breakmat calibrate [config.toml] [--out DIR]``: E from K_B and G_f from sigma_f;
- ``breakmat point [config.toml] [--out DIR]``: a material-point path (CSV, PNGs, JSON summary),
  optionally compared with measurements;
- ``breakmat oedometer [config.toml] --out DIR``: the axisymmetric FE oedometer (``breakmat.app.oedometer_cli``);
- ``breakmat sweep ...``: parameter sweeps of point or FE runs (:mod:`breakmat.app.sweep`);
- ``breakmat figures [--out DIR] [--coarse]``: the paper's figure analogues
  (:mod:`breakmat.app.figures`).

Every command works without a config file (the embedded defaults, shown by
``--print-default-config``); the schemas are in :mod:`breakmat.io.pointconfig`. Bad input ends with
one ``error: ...`` line on stderr naming the key, or the file, line and column, exit status 2
and no output file; a failed run (the driver's step cutting gave up) has status 1. Outputs are
written only after everything has been computed, each through a temporary file and
:func:`os.replace`.

Progress: ``point`` shows a bar over the path segments (the driver has no per-step callback;
the default run takes about 1 s), ``figures`` one over its 12 data and plot stages, on
stderr and only on a terminal. The FE host (``fem``) and matplotlib are imported only by the
commands that need them, so the material library stays free of both.
"""

from __future__ import annotations

import argparse
import contextlib
import errno
import json
import math
import os
import sys
import time
from pathlib import Path

from ..io.atomic import atomic_write_text
from ..io.runfolder import FolderInUse, output_folder

COMMANDS = {
    "fit": "fit the fractal gradation eq. (2) to a sieve CSV (r_max, Lam, D; PNG)",
    "calibrate": "E from a bulk modulus K_B, G_f from a breakage stress sigma_f (TOML block)",
    "point": "material-point path: oedometer, K0, isotropic, mixed or shear (CSV, PNGs, JSON)",
    "oedometer": "axisymmetric FE oedometer with scikit-fem (VTU/PVD, CSV)",
    "sweep": "parameter sweep of point or FE oedometer runs (breakmat.app.sweep)",
    "figures": "the paper's Figs. 2-7 recomputed (PNGs)",
    "plot": "re-draw the figures of a point or FE run from its CSV (PNGs)",
}


class UsageError(ValueError):
    """Bad command-line input (exit status 2)."""


class RunFailed(Exception):
    """A run that could not be completed, e.g. the driver's step cutting gave up (status 1)."""


def _fail(msg: str, code: int = 2) -> int:
    print(f"error: {msg}", file=sys.stderr)
    return code


def _outdir(path) -> Path:
    """Check that ``path`` can be an output folder, before anything is computed
    (:func:`breakmat.io.runfolder.output_folder`)."""
    try:
        return output_folder(path, "--out")
    except ValueError as exc:
        raise UsageError(str(exc)) from None


def _json_ready(x):
    if isinstance(x, dict):
        return {str(k): _json_ready(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_json_ready(v) for v in x]
    if isinstance(x, Path):
        return str(x)
    if hasattr(x, "item"):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def _parser(prog, description, epilog=None):
    return argparse.ArgumentParser(
        prog=prog,
        description=description,
        epilog=epilog,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )


# ------------------------------------------------------------------------------------ fit

FIT_EPILOG = """\
sieve CSV: a header line, then one row per sieve; blank lines and lines starting with '#'
are skipped, other columns are ignored, names are case-insensitive.
  diameter column (mm): d, d_mm, diameter, diameter_mm, size, size_mm, sieve_mm
  passing column: the name decides the unit:
    percent (0-100):  passing_percent, percent_passing, passing_pct, percent, pct, ...
    fraction (0-1):   passing_fraction, fraction_passing, fraction, fraction_finer
    passing, finer:   unit not stated: give --unit
outputs in DIR: <stem>_fit.png (data against the fit, log diameter axis, passing in %) and
<stem>_fit.json (the fitted values, SI units and mm).
"""


EXAMPLE_SIEVE_CSV = """\
# a 12/40 mesh slag grit (d = 0.425-1.70 mm); sieve openings in mm, percent passing
d_mm,passing_percent
0.300,0.0
0.425,1.2
0.600,7.1
0.850,19.5
1.180,44.0
1.700,98.6
2.360,100.0
"""


def _fit_parser() -> argparse.ArgumentParser:
    ap = _parser(
        "breakmat fit",
        "Least-squares fit of the truncated fractal gradation, eq. (2), to sieve data: the\n"
        "largest particle radius r_max [mm], the size ratio Lam = r_min/r_max [-] and the\n"
        "fractal dimension D [-].",
        FIT_EPILOG,
    )
    ap.add_argument("sieve", nargs="?", help="sieve CSV file (diameter in mm, passing; see below)")
    ap.add_argument(
        "--r-max",
        type=float,
        metavar="MM",
        help="fix the largest particle RADIUS [mm] (half the largest diameter; default: fitted)",
    )
    ap.add_argument(
        "--unit",
        choices=["percent", "fraction"],
        help="unit of the passing column [percent: 0-100 | fraction: 0-1] (default: from the "
        "column name)",
    )
    ap.add_argument(
        "--out", default="fit_out", metavar="DIR", help="output folder (default: %(default)s)"
    )
    ap.add_argument(
        "--print-example-csv",
        action="store_true",
        help="print an example sieve CSV (a 12/40 mesh slag grit, d in mm, %% passing) and exit",
    )
    return ap


def _fit(argv) -> int:
    args = _fit_parser().parse_args(argv)
    if args.print_example_csv:
        sys.stdout.write(EXAMPLE_SIEVE_CSV)
        return 0
    if args.sieve is None:
        raise UsageError("give a sieve CSV file (or --print-example-csv for an example)")
    from ..io.csvdata import read_sieve_csv
    from ..models.shen_liu_2019.gradation import fit_sieve

    out = _outdir(args.out)
    r_max = None
    if args.r_max is not None:
        if not (math.isfinite(args.r_max) and args.r_max > 0):
            raise UsageError(f"--r-max must be a finite number > 0 (mm); got {args.r_max!r}")
        r_max = args.r_max * 1e-3
    path = Path(args.sieve)
    if not path.is_file():
        raise UsageError(f"sieve file {str(path)!r} does not exist")
    data = read_sieve_csv(path, args.unit)
    try:
        fit = fit_sieve(data.diameters, data.passing, r_max=r_max, unit="fraction")
    except ValueError as exc:
        raise UsageError(f"--r-max: {exc}" if r_max is not None else str(exc)) from exc
    if not fit.success:
        raise RunFailed(f"the sieve fit did not converge: {fit.message}")
    _check_fit_usable(fit, path)
    warnings = _fit_warnings(data, fit, r_max)
    for w in warnings:
        print(f"warning: {w}", file=sys.stderr)
    png, js = _write_fit(out, path, data, fit, r_max, warnings)
    g = fit.gradation
    print(
        f"fitted eq. (2) to {data.diameters.size} sieves of {path}"
        f" ({'r_max fixed' if r_max is not None else 'r_max fitted'}):\n"
        f"  r_max   = {g.r_max * 1e3:.6g} mm   (d_max = {g.d_max * 1e3:.6g} mm)\n"
        f"  lam_min = {g.lam_min:.6g}      (d_min = {g.d_min * 1e3:.6g} mm)\n"
        f"  D       = {g.D:.6g}\n"
        f"  rms residual = {100 * fit.rms:.4g} % passing\n"
        f"for a run config:\n[gradation]\nlam_min = {g.lam_min:.10g}\nD = {g.D:.10g}\n"
        f"# [material] r_max = {g.r_max:.10g}  # m\n"
        f"wrote {png}, {js}"
    )
    return 0


#: How close to a bound of its domain a fitted D may come before the fit says so.
FIT_BOUND_TOL = 1e-3


def _check_fit_usable(fit, path: Path) -> None:
    """Refuse a fit whose parameters the other commands would reject (a run failure, 1)."""
    from ..models.shen_liu_2019.keys import SANITY
    from ..models.shen_liu_2019.validate import check_initial_gradation

    g = fit.gradation
    try:
        check_initial_gradation(g.lam_min, g.D, prefix="fitted ")
    except ValueError as exc:
        raise RunFailed(
            f"the fit of {path} gives a gradation no run accepts: {exc}; check the sieve data "
            "(units of the columns, the top and bottom sieves)"
        ) from exc
    lo, hi, _ = SANITY["r_max"]
    if not lo <= g.r_max <= hi:
        raise RunFailed(
            f"the fit of {path} gives r_max = {g.r_max:.6g} m, outside [{lo:g}, {hi:g}] m that "
            "the runs accept; check the diameter column's unit (mm) or fix --r-max"
        )


def _fit_warnings(data, fit, r_max) -> list[str]:
    """What a user should know about a fit that converged: an unsieved top, a parameter on the
    bound of its domain."""
    out = []
    top = float(data.passing.max())
    if top < 0.999 and r_max is None:
        out.append(
            f"the top sieve passes {100 * top:.4g} % (< 100 %): the largest grains were not "
            "sieved, so r_max is an extrapolation; fix it with --r-max if it is known"
        )
    D = fit.gradation.D
    for bound in (0.0, 3.0):
        if abs(D - bound) <= FIT_BOUND_TOL:
            out.append(
                f"D = {D:.6g} sits on the bound {bound:g} of its domain [0, 3]: the data do not "
                "pin D, and eq. (2) may not describe this curve"
            )
    return out


def _write_fit(out: Path, path: Path, data, fit, r_max, warnings=()) -> tuple[Path, Path]:
    """<stem>_fit.png and <stem>_fit.json of a sieve fit in ``out``."""
    from . import plots

    g = fit.gradation
    fig = plots.sieve_fit_figure(data.diameters, data.passing, fit, f"sieve fit: {path.name}")
    summary = {
        "sieve_csv": str(path),
        "r_max_mm": g.r_max * 1e3,
        "d_max_mm": g.d_max * 1e3,
        "d_min_mm": g.d_min * 1e3,
        "lam_min": g.lam_min,
        "D": g.D,
        "r_max_fixed": r_max is not None,
        "rms_passing_percent": 100 * fit.rms,
        "residuals_percent": (100 * fit.residuals).tolist(),
        "unit_of_file": data.unit,
        "warnings": list(warnings),
    }
    out.mkdir(parents=True, exist_ok=True)
    png = plots.save(fig, out / f"{path.stem}_fit.png", dpi=130)
    js = out / f"{path.stem}_fit.json"
    atomic_write_text(js, json.dumps(_json_ready(summary), indent=2) + "\n")
    return png, js


# ------------------------------------------------------------------------------ calibrate


def _schema(start: str, end: str | None = None) -> str:
    """The part of :mod:`breakmat.io.pointconfig`'s docstring after ``start`` (up to ``end``)."""
    from ..io import pointconfig

    text = pointconfig.__doc__.split(start)[1]
    return text if end is None else text.split(end)[0]


def _calibration(model: str | None = None):
    """The calibration capability of ``model`` (default: the registry's default model)."""
    from .. import registry

    name = registry.DEFAULT_MODEL if model is None else model
    cal = registry.get(name).calibration
    if cal is None:
        raise UsageError(f"material.model = {name!r} has no calibration (breakmat calibrate)")
    return cal


def _calibrate_parser() -> argparse.ArgumentParser:
    cal = _calibration()
    ap = _parser(
        "breakmat calibrate",
        cal.description,
        "config schema (SI units):\n" + cal.schema,
    )
    ap.add_argument("config", nargs="?", help="TOML file (keys override the embedded default)")
    ap.add_argument(
        "--out",
        metavar="DIR",
        help="also write DIR/material.toml (a valid point-run config; default: print only)",
    )
    ap.add_argument(
        "--print-default-config", action="store_true", help="print the embedded TOML and exit"
    )
    return ap


def _calibrate(argv) -> int:
    from .. import registry
    from ..io.toml import read_toml

    args = _calibrate_parser().parse_args(argv)
    if args.print_default_config:
        sys.stdout.write(_calibration().default_config)
        return 0
    out = _outdir(args.out) if args.out else None
    user, _ = read_toml(args.config)
    cal = _calibration(registry.model_of(user))
    cfg = cal.load(args.config)
    result = cal.run(cfg)
    block = cal.material_toml(result)
    lines = cal.report(cfg, result) + ["", block.rstrip()]
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        path = out / "material.toml"
        head = (
            "# written by `breakmat calibrate`; a valid `breakmat point` and "
            "`breakmat oedometer` config\n"
        )
        atomic_write_text(path, head + block)
        extras = cal.write_extras(cfg, result, out)
        lines.append("\nwrote " + ", ".join(str(p) for p in [path, *extras]))
    print("\n".join(lines))
    return 0


# ---------------------------------------------------------------------------------- point


def _point_parser() -> argparse.ArgumentParser:
    ap = _parser(
        "breakmat point",
        "Material-point path of the Shen & Liu (2019) model from a TOML config: oedometer\n"
        "(zero lateral strain, sigma_v [Pa] control), k0 (sigma_h = K0 sigma_v), isotropic\n"
        "(p [Pa] control), mixed (strain [-] / stress [Pa] per component), or the shear paths\n"
        "triaxial (drained, cell pressure sigma_c [Pa]), undrained (constant volume) and\n"
        "constant_p (mean stress p [Pa]) with strain targets [-] after an isotropic\n"
        "compression. Without a config:\n"
        "the calibrated slag in the oedometer to sigma_v = 690 MPa, unloaded to 1 MPa and\n"
        "reloaded to 690 MPa.\n\n"
        "Outputs in DIR (stem = output.basename): <stem>.csv (driver table, SI units, header\n"
        "'name [unit]'), <stem>_compression.png (e against log stress), <stem>_gradation_state.png\n"
        "(D and Lam against stress), <stem>_gradation.png (gradation curves at output.gradation_at),\n"
        "<stem>_energy.png (work_H, work, stored, released, dissipated_shear, surface [J/m^3]);\n"
        "for the shear paths <stem>_shear.png (q and eps_v against eps_a, the p-q path with\n"
        "q = M p, D against eps_a) and <stem>_energy.png instead; <stem>_summary.json and\n"
        "<stem>_config.toml (the merged config).",
        "config schema (SI units):\n"
        + _schema("Point-run schema (:func:`load_point`)::", "Sieve and measurement CSV"),
    )
    ap.add_argument("config", nargs="?", help="TOML file (keys override the embedded default)")
    ap.add_argument(
        "--out", default="point_out", metavar="DIR", help="output folder (default: %(default)s)"
    )
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")
    ap.add_argument(
        "--print-default-config", action="store_true", help="print the embedded TOML and exit"
    )
    return ap


def _point(argv) -> int:
    from ..io import pointconfig as pc

    args = _point_parser().parse_args(argv)
    if args.print_default_config:
        sys.stdout.write(pc.default_point_toml())
        return 0
    out = _outdir(args.out)
    t0 = time.perf_counter()
    cfg = pc.load_point(args.config)
    table = _run_point(cfg, progress=not args.no_progress)
    from ..io.stamp import stamp
    from ..io.toml import to_toml
    from . import plots, point
    from .provenance import provenance_json

    comparison = point.compare(cfg, table)
    levels = point.gradation_levels(cfg, table)
    figs = _point_figures(cfg, table, levels, comparison)
    stem = cfg.basename
    files = {"csv": out / f"{stem}.csv"}
    files.update({k: out / f"{stem}_{k}.png" for k in figs})
    files["summary"] = out / f"{stem}_summary.json"
    files["config"] = out / f"{stem}_config.toml"
    files["provenance"] = out / f"{stem}_provenance.json"
    summary = _point_summary(cfg, table, levels, comparison, files)
    out.mkdir(parents=True, exist_ok=True)
    command_line = ["breakmat", "point", *argv]
    table.to_csv(files["csv"], comments=[stamp(command_line)])
    for k, fig in figs.items():
        plots.save(fig, files[k], dpi=cfg.dpi)
    summary["seconds"] = time.perf_counter() - t0
    atomic_write_text(files["summary"], json.dumps(_json_ready(summary), indent=2) + "\n")
    config_toml = to_toml(cfg.raw)
    atomic_write_text(files["config"], "# merged config of this run\n" + config_toml)
    atomic_write_text(files["provenance"], provenance_json("breakmat point", config_toml, command_line))
    print("\n".join(_point_report(cfg, table, summary, comparison, files)))
    return 0


def _run_point(cfg, progress: bool):
    """The stitched driver table of a point config, one path segment at a time under a
    progress bar; RunFailed if the driver gives up or the void ratio reaches 0."""
    import numpy as np
    from tqdm import tqdm

    from ..contract import MaterialError
    from ..driver import DriverError
    from . import point

    mat, state = point.build_material(cfg)
    segs = point.segments(cfg)
    tables = []
    try:
        bar = tqdm(
            segs,
            desc=f"{cfg.kind} ({cfg.n_steps} steps per segment)",
            unit="segment",
            file=sys.stderr,
            disable=None if progress else True,
        )
        for seg in bar:
            table, state = seg(mat, state)
            tables.append(table)
    except (DriverError, MaterialError) as exc:
        raise RunFailed(
            f"the run failed in path segment {len(tables) + 1}: {exc}; nothing written"
        ) from exc
    except ValueError as exc:
        raise ValueError(
            f"the run failed in path segment {len(tables) + 1} for [material] {cfg.material} and "
            f"[{cfg.spec.initial_section or 'material'}] {cfg.fields}: {exc}"
        ) from exc
    table = point.stitch(tables)
    bad = np.flatnonzero(table["e"] <= 0) if "e" in table else np.zeros(0, int)
    if bad.size:
        k = int(bad[0])
        raise RunFailed(
            f"the void ratio reached e = {table['e'][k]:.4g} <= 0 at row {k} "
            f"({cfg.stress_name} = {table[cfg.stress_name][k]:.4g} Pa): the packing is too "
            "compressible for this path (check material.E, material.c_s, material.e0); "
            "nothing written"
        )
    return table


def _point_figures(cfg, table, levels, comparison) -> dict:
    """The figures of a point run, by the file-name suffix they are saved under."""
    from . import plots, point

    s = cfg.stress_name
    curve = cfg.spec.gradation
    if cfg.shear:
        title = {
            "triaxial": f"drained triaxial compression, sigma_c = {cfg.pressure / 1e6:.4g} MPa",
            "undrained": f"undrained (constant volume) shear from p = {cfg.pressure / 1e6:.4g} MPa",
            "constant_p": f"shear at constant p = {cfg.pressure / 1e6:.4g} MPa",
        }[cfg.kind]
        M = cfg.spec.shear_strength(cfg.material)
        return {
            "shear": plots.shear_figure(
                table, M, title, point.shear_start(table), field=plots.shear_field(table, curve)
            ),
            "energy": plots.energy_figure(table, "eps_a"),
        }
    figs = {
        "compression": plots.compression_figure(
            table, s, cfg.measured_curve, comparison.get("rms_e")
        ),
    }
    if curve is not None:
        figs["gradation_state"] = plots.gradation_state_figure(table, s, curve)
        figs["gradation"] = plots.gradation_figure(
            table,
            s,
            curve,
            cfg.material,
            levels,
            point.gradation_at(cfg, table, levels),
            measured=cfg.measured_gradations,
            predicted=point.gradation_at(cfg, table, [g.value for g in cfg.measured_gradations]),
            rms=comparison.get("rms_passing_percent"),
        )
    figs["energy"] = plots.energy_figure(table, s)
    return figs


#: The columns of a point run's ``final`` summary (those the table has).
FINAL_COLUMNS = ("sigma_v", "p", "e", "lam_min", "D")


def _point_summary(cfg, table, levels, comparison, files) -> dict:
    """The JSON summary of a point run (without its run time)."""
    from . import point

    s = cfg.stress_name
    names = ()
    if cfg.spec.gradation is not None:
        names = (*cfg.spec.gradation.fields, *(("e",) if "e" in table else ()))
    logs = () if cfg.spec.gradation is None else cfg.spec.gradation.log_fields
    at = point.state_at(table, s, levels, names, logs)
    return {
        "kind": cfg.kind,
        "rows": table.n_rows,
        "final": {k: float(table[k][-1]) for k in FINAL_COLUMNS if k in table},
        "peak": {s: float(table[s].max())},
        "gradation_at": [
            {s: float(v), **{k: float(at[k][i]) for k in names}} for i, v in enumerate(levels)
        ],
        "energy_J_per_m3": {k: float(table[k][-1]) for k in (*table.cumulative, "stored")},
        "comparison": comparison,
        "files": {k: v.name for k, v in files.items()},
    }


def _point_report(cfg, table, summary, comparison, files) -> list[str]:
    """The lines printed after a point run."""
    f = summary["final"]
    final = ", ".join(
        f"{k} = {v / 1e6:.4g} MPa" if k in ("sigma_v", "p") else f"{k} = {_short(k, v)}"
        for k, v in f.items()
    )
    lines = [f"{cfg.kind} path, {table.n_rows} rows, {summary['seconds']:.1f} s", f"final: {final}"]
    if "rms_e" in comparison:
        lines.append(
            f"measured compression curve: RMS error of e = {comparison['rms_e']:.4g} "
            f"({comparison['e_points']} points)"
        )
    for g, r in zip(
        cfg.measured_gradations, comparison.get("rms_passing_percent", ()), strict=True
    ):
        lines.append(
            f"measured gradation at {g.stress} = {g.value / 1e6:.4g} MPa: RMS error of passing "
            f"= {r:.4g} %"
        )
    lines.append("wrote " + ", ".join(str(p) for p in files.values()))
    return lines


def _short(name: str, value: float) -> str:
    """A final value as the point report prints it (e and D to 4 decimals)."""
    return f"{value:.4f}" if name in ("e", "D") else f"{value:.4g}"


# -------------------------------------------------------------------------------- figures


def _figures(argv) -> int:
    ap = _parser(
        "breakmat figures",
        "Recompute the analogues of the paper's Figs. 2-7 (bulk modulus [Pa] against mean\n"
        "stress [Pa], eta map, size effect of sigma_f [Pa] against r_max [m], sigma_f against D,\n"
        "gradation under K0 compression to sigma_v = 690 MPa, compression curve to 5 GPa)\n"
        "with breakmat.app.figures. About 12 s (7 s coarse).",
    )
    ap.add_argument(
        "--out", default="figures_out", metavar="DIR", help="output folder (default: %(default)s)"
    )
    ap.add_argument(
        "--coarse", action="store_true", help="coarser grids and fewer steps (the tests' setting)"
    )
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")
    args = ap.parse_args(argv)
    from .figures import paper_figures

    out = _outdir(args.out)
    result, report = paper_figures(out, coarse=args.coarse, progress=not args.no_progress)
    print(report)
    print("wrote", ", ".join(str(p) for p in result["files"].values()))
    return 0


# ------------------------------------------------------------------------------ FE host


def _oedometer(argv) -> int:
    try:
        from breakmat.app.oedometer_cli import main as fem_main
    except ImportError as exc:
        return _fail(f"the FE host (package fem, needs scikit-fem) cannot be imported: {exc}")
    return fem_main(argv, prog="breakmat oedometer")


def _sweep(argv) -> int:
    try:
        from . import sweep
    except ImportError as exc:
        return _fail(
            "`breakmat sweep` needs breakmat.app.sweep and the FE host (package fem, needs "
            f"scikit-fem), which cannot be imported here ({exc})"
        )
    return sweep.main(argv)


# -------------------------------------------------------------------------------- plot


def _plot_parser() -> argparse.ArgumentParser:
    ap = _parser(
        "breakmat plot",
        "Re-draw the figures of a run from its results CSV: a point run's table (point.csv:\n"
        "compression, gradation state and energies) or an FE run's response (oedometer.csv:\n"
        "the figures of breakmat oedometer, without the measured data).",
    )
    ap.add_argument("csv", help="the results CSV of a point or FE run")
    ap.add_argument("--out", metavar="DIR", help="folder for the PNGs (default: the CSV's folder)")
    ap.add_argument(
        "--stress",
        choices=["sigma_v", "p"],
        default="sigma_v",
        help="point runs: the stress on the horizontal axes (default: %(default)s; p for an "
        "isotropic path)",
    )
    ap.add_argument(
        "--dpi",
        type=int,
        help="resolution (default: that of the run's own figures, 130 for a "
        "point run, 120 for an FE run)",
    )
    return ap


def _plot(argv) -> int:
    args = _plot_parser().parse_args(argv)
    path = Path(args.csv)
    if not path.is_file():
        raise UsageError(f"results file {str(path)!r} does not exist")
    out = _outdir(args.out) if args.out else path.parent
    if args.dpi is not None and not 20 <= args.dpi <= 1200:
        raise UsageError(f"--dpi must lie in [20, 1200]; got {args.dpi}")
    header = _csv_header(path)
    if "sigma_v_platen_Pa" in header:  # an FE response of a breakmat before units in the header
        raise UsageError(
            f"{str(path)!r} is an FE response written by an older breakmat (columns without "
            "units, e.g. 'sigma_v_platen_Pa'); rerun the test (breakmat oedometer) to get a CSV "
            "this version reads"
        )
    if "sigma_v_platen [Pa]" in header:
        from .oedometer_plots import response_figures

        pngs = response_figures(path, out, path.stem, dpi=args.dpi or 120)
    elif "sigma_v [Pa]" in header:
        from ..io.csvdata import read_columns
        from . import plots

        table = read_columns(path)
        figs = {"compression": plots.compression_figure(table, args.stress)}
        curve = _gradation_of(table)
        if curve is not None:
            figs["gradation_state"] = plots.gradation_state_figure(table, args.stress, curve)
        figs["energy"] = plots.energy_figure(table, args.stress)
        out.mkdir(parents=True, exist_ok=True)
        dpi = args.dpi or 130
        pngs = [plots.save(f, out / f"{path.stem}_{k}.png", dpi=dpi) for k, f in figs.items()]
    else:
        raise UsageError(
            f"{str(path)!r} is neither a point run's table (a 'sigma_v [Pa]' column) nor an FE "
            "run's response (a 'sigma_v_platen [Pa]' column)"
        )
    print(f"wrote {len(pngs)} figures: " + ", ".join(str(p) for p in pngs))
    return 0


def _gradation_of(table):
    """The grain-size capability (:class:`breakmat.registry.GradationCurve`) of the first
    registered model whose gradation fields are all columns of ``table``, or None."""
    from .. import registry

    for name in registry.names():
        curve = registry.get(name).gradation
        if curve is not None and all(k in table for k in curve.fields):
            return curve
    return None


def _csv_header(path: Path) -> list[str]:
    """The header cells of a results CSV: its first line that is neither blank nor a comment."""
    with open(path, encoding="utf-8", errors="replace") as fh:
        for line in fh:
            if line.strip() and not line.lstrip().startswith("#"):
                return [c.strip() for c in line.split(",")]
    return []


HANDLERS = {
    "fit": _fit,
    "calibrate": _calibrate,
    "point": _point,
    "oedometer": _oedometer,
    "sweep": _sweep,
    "figures": _figures,
    "plot": _plot,
}


def usage() -> str:
    lines = "\n".join(f"  {k:10s} {v}" for k, v in COMMANDS.items())
    return (
        "usage: breakmat [-q] COMMAND [options]    (breakmat --version)\n\n"
        "Shen & Liu (2019) elastic-breakage model of crushable granular materials.\n\n"
        f"commands:\n{lines}\n\n"
        "`breakmat COMMAND --help` lists the options of a command, with units. SI units in\n"
        "config files; every command runs without a config (embedded default). -q/--quiet\n"
        "keeps standard output quiet (errors still go to standard error).\n"
    )


def main(argv=None) -> int:
    """Run ``breakmat``; returns the exit status (0 ok, 1 failed run or environment error,
    2 bad input, 3 bug, 130 interrupted).

    Never raises: argparse's exits become return values; bad input is one ``error:`` line on
    stderr. An environment error (no permission, a full disk, a closed pipe) is one ``error:``
    line too, with status 1; what was already written stays. Set ``BREAKMAT_DEBUG=1`` to get
    the traceback of an unexpected error.
    """
    argv = sys.argv[1:] if argv is None else list(argv)
    quiet = bool(argv) and argv[0] in ("-q", "--quiet")
    if quiet:
        argv = argv[1:]
    if argv and argv[0] in ("-V", "--version"):
        from breakmat import __version__

        print(f"breakmat {__version__}")
        return 0
    if argv and argv[0] in ("-h", "--help"):
        print(usage())
        return 0
    if not argv:
        print(f"error: no command given\n\n{usage()}", file=sys.stderr)
        return 2
    cmd, rest = argv[0], argv[1:]
    if cmd not in HANDLERS:
        print(f"error: unknown command {cmd!r}\n\n{usage()}", file=sys.stderr)
        return 2
    try:
        with _quiet_stdout(quiet):
            return HANDLERS[cmd](rest)
    except SystemExit as exc:  # argparse: --help (0) or a usage error (2)
        code = exc.code
        return code if isinstance(code, int) else (0 if code is None else 2)
    except RunFailed as exc:
        return _fail(str(exc), 1)
    except FolderInUse as exc:
        return _fail(str(exc), 2)
    except ValueError as exc:
        return _fail(str(exc))
    except KeyboardInterrupt:
        return _fail("interrupted", 130)
    except OSError as exc:
        return _environment_error(cmd, exc)
    except Exception as exc:
        if os.environ.get("BREAKMAT_DEBUG"):
            raise
        return _fail(
            f"unexpected {type(exc).__name__}: {exc} (a bug: please report it; "
            "BREAKMAT_DEBUG=1 shows the traceback)",
            3,
        )


@contextlib.contextmanager
def _quiet_stdout(quiet: bool):
    if not quiet:
        yield
        return
    with open(os.devnull, "w") as devnull, contextlib.redirect_stdout(devnull):
        yield


def _environment_error(cmd: str, exc: OSError) -> int:
    """One ``error:`` line for an error of the machine, not of the input (status 1)."""
    if isinstance(exc, BrokenPipeError):
        # the reader of our output went away (`breakmat ... | head`): say so once, quietly
        with contextlib.suppress(OSError):
            sys.stdout = open(os.devnull, "w")  # noqa: SIM115 (no flush error at exit)
        return _fail("output pipe closed by the reader", 1)
    where = f" {exc.filename!r}" if exc.filename else ""
    kept = (
        "; the steps already finished are kept, and `breakmat oedometer CONFIG --out DIR "
        "--resume` continues the run"
        if cmd == "oedometer"
        else "; files already written are kept"
    )
    if exc.errno == errno.ENOSPC:
        return _fail(f"no space left on the device writing{where}{kept}", 1)
    if isinstance(exc, PermissionError):
        return _fail(f"permission denied:{where} ({exc.strerror}){kept}", 1)
    return _fail(f"{exc.strerror or exc} :{where}{kept}", 1)


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())

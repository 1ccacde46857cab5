"""``breakmat fit sieve.csv [--r-max MM] [--unit U] [--out DIR]``: the fractal gradation
eq. (2) fitted to sieve data (:mod:`breakmat.app.cli` hooks it in)."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from ..io.atomic import atomic_write_text
from ..io.textfile import check_file
from .cli_common import RunFailed, UsageError, _json_ready, _outdir, _parser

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
    try:
        check_file(path, "sieve file", "CSV file")
    except ValueError as exc:
        raise UsageError(str(exc)) from None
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

"""``breakmat plot RESULTS.csv [--out DIR]``: the figures of a point or FE run re-drawn from
its results CSV (:mod:`breakmat.app.cli` hooks it in)."""

from __future__ import annotations

import argparse
from pathlib import Path

from .cli_common import UsageError, _outdir, _parser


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

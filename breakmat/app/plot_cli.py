"""``breakmat plot RESULTS.csv [--out DIR]``: the figures of a point or FE run re-drawn from
its results CSV (:mod:`breakmat.app.cli` hooks it in).

The figures are those the run drew: for an FE response (``sigma_v_platen [Pa]``) those of
``breakmat oedometer`` without the measured data; for a point table (``sigma_v [Pa]``) the
compression, gradation-state and energy figures, or for a shear path (the columns ``eps_a``
and ``segment`` of ``triaxial``, ``undrained`` and ``constant_p``) the shear and energy
figures, with the cone q = M p when the run's merged config ``<stem>_config.toml`` lies
beside the CSV. The file is read by :func:`breakmat.io.textfile.read_text`, so an empty,
binary or UTF-16 file is named as what it is.

When the output folder is a run's folder (it has the manifest of :mod:`breakmat.io.runfolder`,
e.g. an FE run's), the PNGs are added to its manifest under its lock: ``--overwrite`` of a
new run into the folder then removes them with the run's other files.
"""

from __future__ import annotations

import argparse
import contextlib
from pathlib import Path

from .cli_common import UsageError, _outdir, _parser


def _plot_parser() -> argparse.ArgumentParser:
    ap = _parser(
        "breakmat plot",
        "Re-draw the figures of a run from its results CSV: a point run's table (point.csv:\n"
        "compression, gradation state and energies; for a shear path the shear and energy\n"
        "figures) or an FE run's response (oedometer.csv: the figures of breakmat oedometer,\n"
        "without the measured data). In a run's folder the PNGs join its manifest.",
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
    from ..io.textfile import check_file

    args = _plot_parser().parse_args(argv)
    try:
        path = check_file(args.csv, "results file", "CSV file")
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    out = _outdir(args.out) if args.out is not None else path.parent
    if args.dpi is not None and not 20 <= args.dpi <= 1200:
        raise UsageError(f"--dpi must lie in [20, 1200]; got {args.dpi}")
    header = _csv_header(path)
    if "sigma_v_platen_Pa" in header:  # an FE response of a breakmat before units in the header
        raise UsageError(
            f"{str(path)!r} is an FE response written by an older breakmat (columns without "
            "units, e.g. 'sigma_v_platen_Pa'); rerun the test (breakmat oedometer) to get a CSV "
            "this version reads"
        )
    if "sigma_v_platen [Pa]" not in header and "sigma_v [Pa]" not in header:
        raise UsageError(
            f"{str(path)!r} is a CSV file with the columns {header[:6]}, neither a point run's "
            "table (a 'sigma_v [Pa]' column) nor an FE run's response (a 'sigma_v_platen [Pa]' "
            "column)"
        )
    kind = "an FE run's response" if "sigma_v_platen [Pa]" in header else "a point run's table"
    with _run_folder(out) as folder:
        try:
            if "sigma_v_platen [Pa]" in header:
                from .oedometer_plots import response_figures

                pngs = response_figures(path, out, path.stem, dpi=args.dpi or 120)
            else:
                pngs = _point_pngs(path, out, args.stress, args.dpi or 130)
        except KeyError as exc:  # a column the figures need
            raise UsageError(
                f"{str(path)!r} is not the whole of {kind}: it has no column {exc.args[0]!r}"
            ) from None
        for p in pngs:
            if folder is not None:
                folder.add(p)
    print(f"wrote {len(pngs)} figures: " + ", ".join(str(p) for p in pngs))
    return 0


@contextlib.contextmanager
def _run_folder(out: Path):
    """The entered :class:`~breakmat.io.runfolder.RunFolder` of ``out`` when it is a run's
    folder (it has a manifest), else None."""
    from ..io.runfolder import MANIFEST_NAME, RunFolder

    if not (out / MANIFEST_NAME).is_file():
        yield None
        return
    with RunFolder(out, "breakmat plot", resume=True) as folder:
        yield folder


def _point_pngs(path: Path, out: Path, stress: str, dpi: int) -> list[Path]:
    """The PNGs of a point run's table, ``<stem>_<figure>.png`` in ``out``."""
    from ..io.csvdata import read_columns
    from . import plots

    table = read_columns(path)
    curve = _gradation_of(table)
    if "eps_a" in table and "segment" in table:  # a shear path
        from .point_cli import shear_figures

        M, title = _shear_of(path)
        figs = shear_figures(table, M, title, curve)
    else:
        figs = {"compression": plots.compression_figure(table, stress)}
        if curve is not None:
            figs["gradation_state"] = plots.gradation_state_figure(table, stress, curve)
        figs["energy"] = plots.energy_figure(table, stress)
    out.mkdir(parents=True, exist_ok=True)
    return [plots.save(f, out / f"{path.stem}_{k}.png", dpi=dpi) for k, f in figs.items()]


def _shear_of(path: Path) -> tuple[float | None, str]:
    """``(M, title)`` of a shear run from its merged config beside the CSV
    (``<stem>_config.toml``), or ``(None, a title naming the file)`` without one."""
    from ..io.pointconfig import load_point
    from .point_cli import shear_title

    config = path.with_name(f"{path.stem}_config.toml")
    try:
        cfg = load_point(config)
    except ValueError:
        print(f"note: no readable {config.name} beside the CSV: the cone q = M p is not drawn")
        return None, f"shear path of {path.name}"
    return cfg.spec.shear_strength(cfg.material), shear_title(cfg)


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
    """The header cells of a results CSV: its first line that is neither blank nor a comment;
    a UsageError says what the file is when it is empty, binary or not UTF-8 text."""
    from ..io.textfile import read_text

    try:
        text = read_text(path, "results file", "CSV file")
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    for line in text.splitlines():
        if line.strip() and not line.lstrip().startswith("#"):
            return [c.strip() for c in line.split(",")]
    what = "is empty" if not text.strip() else "holds only comment lines"
    raise UsageError(f"results file {str(path)!r} {what}: no header line, not a run's results")

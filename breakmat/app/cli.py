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
import os
import sys

from ..io.atomic import atomic_write_text
from ..io.runfolder import FolderInUse
from .cli_common import RunFailed, UsageError, _fail, _outdir, _parser
from .fit_cli import _fit, _fit_warnings  # noqa: F401 (the fit's checks, tested through here)
from .plot_cli import _plot
from .point_cli import _point

COMMANDS = {
    "fit": "fit the fractal gradation eq. (2) to a sieve CSV (r_max, Lam, D; PNG)",
    "calibrate": "E from a bulk modulus K_B, G_f from a breakage stress sigma_f (TOML block)",
    "point": "material-point path: oedometer, K0, isotropic, mixed or shear (CSV, PNGs, JSON)",
    "oedometer": "axisymmetric FE oedometer with scikit-fem (VTU/PVD, CSV)",
    "triaxial": "axisymmetric FE triaxial test: consolidation, then axial compression",
    "footing": "axisymmetric FE rigid footing (pile tip) on a layer: load-settlement, breakage",
    "solve": "any FE problem of a config, by its [problem] kind",
    "sweep": "parameter sweep of point or FE oedometer runs (breakmat.app.sweep)",
    "figures": "the paper's Figs. 2-7 recomputed (PNGs)",
    "plot": "re-draw the figures of a point or FE run from its CSV (PNGs)",
}


# ------------------------------------------------------------------------------ calibrate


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
    out = _outdir(args.out) if args.out is not None else None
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
        from . import plots

        extras = [
            plots.save(plots.data_figure(fig), out / f"{fig['name']}.png")
            for fig in cal.figures(cfg, result)
        ]
        lines.append("\nwrote " + ", ".join(str(p) for p in [path, *extras]))
    print("\n".join(lines))
    return 0


# -------------------------------------------------------------------------------- figures


def _figures(argv) -> int:
    ap = _parser(
        "breakmat figures",
        "Recompute the analogues of the paper's Figs. 2-7 (bulk modulus [Pa] against mean\n"
        "stress [Pa], eta map, size effect of sigma_f [Pa] against r_max [m], sigma_f against D,\n"
        "gradation under K0 compression to sigma_v = 690 MPa, compression curve to 5 GPa,\n"
        "and its knee with plastic compaction at several coupling angles) with\n"
        "breakmat.app.figures. About 17 s of CPU time (9 s coarse); the wall time grows with\n"
        "the machine's load.",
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


def _fe_command(kind: str | None):
    """The handler of an FE command (:func:`breakmat.app.oedometer_cli.main`)."""
    name = kind or "solve"

    def handler(argv) -> int:
        try:
            from breakmat.app.oedometer_cli import main as fem_main
        except ImportError as exc:
            return _fail(f"the FE host (package fem, needs scikit-fem) cannot be imported: {exc}")
        return fem_main(argv, prog=f"breakmat {name}", kind=kind)

    return handler


def _sweep(argv) -> int:
    try:
        from . import sweep
    except ImportError as exc:
        return _fail(
            "`breakmat sweep` needs breakmat.app.sweep and the FE host (package fem, needs "
            f"scikit-fem), which cannot be imported here ({exc})"
        )
    return sweep.main(argv)


HANDLERS = {
    "fit": _fit,
    "calibrate": _calibrate,
    "point": _point,
    "oedometer": _oedometer,
    "triaxial": _fe_command("triaxial"),
    "footing": _fe_command("footing"),
    "solve": _fe_command(None),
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
        "; any steps already finished are kept (`breakmat oedometer CONFIG --out DIR "
        "--resume` continues from the last)"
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
